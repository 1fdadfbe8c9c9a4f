"""Benchmark: headless frames per second of the sample character, split into skinning, upload and draw."""

from __future__ import annotations

import numpy as np


def run_render(frames: int) -> None:
    import pyglet

    pyglet.options["headless"] = True
    from game.headless import make_view, render_frames
    from game.options import parser

    args = parser().parse_args(["--headless", "--frames", str(max(frames, 10)), "--size", "640x480",
                                "--clip", "walk"])
    from game.app import load_character
    for path in ("tree", "palette", "gpu"):
        character = load_character(args)
        args.palette, args.gpu = path == "palette", path == "gpu"
        window, view = make_view(character, args)
        rows = np.array([[t["skin_ms"], t["upload_ms"], t["draw_ms"], t["total_ms"]]
                         for _, t in list(render_frames(character, args, view))[1:]])
        window.close()
        skin, upload, draw, total = rows.mean(axis=0)
        if path == "tree":
            print(f"headless rendering, sample character ({character.bind_mesh.vertex_count:,} vertices, "
                  f"{len(character.joints)} joints), 640x480, mean of {len(rows)} frames")
            print(f"{'skinning path':<14} | {'fps':>6} | {'skin ms':>8} | {'upload ms':>9} | {'draw ms':>8} | {'frame ms':>8}")
            print("-" * 68)
        print(f"{path:<14} | {1000 / total:>6.0f} | {skin:>8.2f} | {upload:>9.2f} | {draw:>8.2f} | {total:>8.2f}")
    print("(frame = skinning + upload + draw + reading the pixels back; draw includes glFinish; on the gpu path")
    print(" 'skin' is the joint palette alone and the skinning itself runs inside 'draw', here on llvmpipe's CPU)")


