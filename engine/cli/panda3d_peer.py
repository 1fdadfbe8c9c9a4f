"""Panda3D's crowd for ``bench --crowd-max --peer panda3d``, run as a child process: N copies of a glTF model
(panda3d-gltf), each posed at its own frame and CPU-skinned with ``GeomVertexData.animate_vertices`` per frame.

Each copy is loaded on its own (``noCache``): a copy from Panda3D's model pool keeps its mesh bound to the pooled
``Character``'s joints when the mesh sits beside the skeleton's root, as glTF allows, so posing the copy would
skin nothing. Before timing, it checks that posing moves the skinned vertices at all, and says so if not, rather
than timing work that is not done. Prints one JSON object.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m engine.cli.panda3d_peer")
    p.add_argument("model")
    p.add_argument("--crowd-max", action="store_true")
    p.add_argument("--limit", type=int, default=4096, help="the largest crowd tried")
    p.add_argument("--frames", type=int, default=30)
    args = p.parse_args(argv)
    import numpy as np
    from panda3d.core import AnimControlCollection, PartGroup, Thread, autoBind, loadPrcFileData
    loadPrcFileData("", "window-type none\naudio-library-name null\nhardware-animated-vertices false\n"
                        "notify-level error")
    from direct.showbase.ShowBase import ShowBase
    base = ShowBase(windowType="none")
    thread = Thread.getCurrentThread()
    flags = PartGroup.HMF_ok_part_extra | PartGroup.HMF_ok_anim_extra | PartGroup.HMF_ok_wrong_root_name

    def copy():
        model = base.loader.loadModel(args.model, noCache=True)
        controls = AnimControlCollection()
        autoBind(model.node(), controls, flags)
        character = model.find("**/+Character").node()
        data = [g.node().getGeom(i).getVertexData() for g in model.findAllMatches("**/+GeomNode")
                for i in range(g.node().getNumGeoms())]
        return controls.getAnim(0), character, data

    def skinned(instance, frame: int) -> bytes:
        control, character, data = instance
        control.pose(frame)
        character.forceUpdate()
        return bytes(memoryview(data[0].animateVertices(True, thread).getArray(0)))

    first = copy()
    if skinned(first, 0) == skinned(first, first[0].getNumFrames() // 2):
        print(json.dumps({"error": "Panda3D's animate_vertices returned the bind pose at every frame of this file: "
                                   "not measured"}))
        sys.stdout.flush()
        os._exit(0)
    crowd = [first]

    def frame_ms(n: int) -> float:
        while len(crowd) < n:
            crowd.append(copy())
        times = []
        for f in range(args.frames + 3):
            start = time.perf_counter()
            for k in range(n):
                control, character, data = crowd[k]
                control.pose((f + 7 * k) % control.getNumFrames())
                character.forceUpdate()
                for vertex_data in data:
                    vertex_data.animateVertices(True, thread)
            times.append(time.perf_counter() - start)
        return float(np.median(times[3:]) * 1000)
    from engine.cli.crowd_search import largest_within
    low, low_ms = largest_within(frame_ms, limit=args.limit)
    print(json.dumps({"crowd_max": low, "ms": low_ms}))
    sys.stdout.flush()
    os._exit(0)


if __name__ == "__main__":
    sys.exit(main())
