"""raylib's per-frame skinning on a glTF file, run as a child process: ``python -m engine.cli.raylib_peer``.

It opens a hidden raylib window (raylib needs a GL context), loads the model and its animations, and
times ``UpdateModelAnimation`` (bone matrices, CPU skinning of positions and normals, vertex-buffer
update) once per keyframe. It prints one JSON object. ``--dump FRAME OUT.npy`` also saves the skinned
positions of one keyframe (metres, raylib's vertex order) so that tests can check what raylib shows.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m engine.cli.raylib_peer")
    p.add_argument("model")
    p.add_argument("--clip", type=int, default=0, help="animation index")
    p.add_argument("--frames", type=int, default=300, help="timed calls per round")
    p.add_argument("--rounds", type=int, default=1, help="rounds of --frames calls; the best median is reported")
    p.add_argument("--dump", nargs=2, metavar=("FRAME", "OUT"))
    p.add_argument("--crowd-max", action="store_true", help="the largest N models, each UpdateModelAnimation at its "
                   "own keyframe, whose frame fits in 16.7 ms")
    p.add_argument("--limit", type=int, default=4096, help="the largest crowd --crowd-max tries")
    args = p.parse_args(argv)
    os.environ.setdefault("XDG_RUNTIME_DIR", "/tmp")
    import numpy as np
    import pyray as rl

    rl.set_trace_log_level(rl.LOG_ERROR)
    rl.set_config_flags(rl.FLAG_WINDOW_HIDDEN)
    rl.init_window(64, 64, "raylib peer")
    model = rl.load_model(args.model)
    count = rl.ffi.new("int *")
    anims = rl.load_model_animations(args.model.encode(), count)
    if count[0] == 0 or not 0 <= args.clip < count[0]:
        print(json.dumps({"error": f"{args.model}: raylib found {count[0]} animations, not clip {args.clip}"}))
        return 1
    anim = anims[args.clip]
    frames = anim.keyframeCount
    if args.crowd_max:
        print(json.dumps(crowd_max(rl, np, args.model, anim, frames, min(args.frames, 30), args.limit)))
        sys.stdout.flush()
        os._exit(0)
    vertices = sum(model.meshes[i].vertexCount for i in range(model.meshCount))
    for f in range(min(args.frames, 100)):  # warm up, as the engine's rows are (caches, clock)
        rl.update_model_animation(model, anim, f % frames)
    medians, best = [], float("inf")
    for _ in range(max(1, args.rounds)):
        times = []
        for f in range(args.frames):
            start = time.perf_counter()
            rl.update_model_animation(model, anim, f % frames)
            times.append(time.perf_counter() - start)
        medians.append(float(np.median(times)))
        best = min(best, min(times))
    result = {"model": args.model, "vertices": vertices, "bones": model.skeleton.boneCount, "keyframes": frames,
              "median_ms": min(medians) * 1000, "best_ms": best * 1000}
    if args.dump:
        rl.update_model_animation(model, anim, int(args.dump[0]))
        mesh = model.meshes[0]
        buf = rl.ffi.buffer(mesh.animVertices, mesh.vertexCount * 3 * 4)
        np.save(args.dump[1], np.frombuffer(buf, np.float32).reshape(-1, 3).copy())
    print(json.dumps(result))
    sys.stdout.flush()
    os._exit(0)  # raylib's window teardown is not needed and can be slow under Xvfb


def crowd_max(rl, np, path: str, anim, keyframes: int, frames: int, limit: int = 4096) -> dict:
    """raylib's own crowd: N models of the file, each ``UpdateModelAnimation`` at its own keyframe per frame; the
    largest N within 16.7 ms (doubling, then bisecting), with its median frame."""
    models = []

    def frame_ms(n: int) -> float:
        while len(models) < n:
            models.append(rl.load_model(path))
        times = []
        for f in range(frames + 3):
            start = time.perf_counter()
            for k in range(n):
                rl.update_model_animation(models[k], anim, (f + 7 * k) % keyframes)
            times.append(time.perf_counter() - start)
        return float(np.median(times[3:]) * 1000)
    from engine.cli.crowd_search import largest_within
    low, low_ms = largest_within(frame_ms, limit=limit)
    return {"crowd_max": low, "ms": low_ms}


if __name__ == "__main__":
    sys.exit(main())
