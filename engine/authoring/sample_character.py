"""The project's sample character, written in exactly the lab's formats.

``python -m engine.authoring.sample_character --out assets/`` writes ``guy.obj`` + ``.mtl`` + ``.png``,
``guy_weights.xml`` (Maya deformerWeights) and the clips ``guy_idle.htr``, ``guy_walk.htr``,
``guy_jab.htr``, ``guy_wave.htr`` (ZYX, mm, Degrees, 30 fps), bound in the T-pose that every clip's
``[BasePosition]`` holds. Deterministic: the same bytes on every run.

The body is made of closed tubes swept along the bones (torso and head, two arms, two legs), each a
smooth generalised cylinder with rounded caps; weights blend neighbouring bones along each tube.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from engine.authoring.body import build_mesh, export_weights
from engine.authoring.clips import CLIPS, build_htr
from engine.authoring.texture import draw_texture
from engine.formats.htr import write_htr
from engine.formats.obj import write_obj
from engine.formats.weights import write_weights

NAME = "guy"
FPS = 30


def write_character(out: Path) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    mesh, per_joint = build_mesh(NAME)
    weights = export_weights(per_joint, mesh.positions, NAME)
    obj = out / f"{NAME}.obj"
    write_obj(mesh, obj, header=f"{NAME}: the skinning engine's sample character (units: centimeter)")
    write_weights(weights, out / f"{NAME}_weights.xml")
    draw_texture().save(out / f"{NAME}.png", optimize=False)
    written = [obj, obj.with_suffix(".mtl"), out / f"{NAME}.png", out / f"{NAME}_weights.xml"]
    for clip, (frames, pose) in CLIPS.items():
        path = out / f"{NAME}_{clip}.htr"
        write_htr(build_htr(frames, pose, FPS), path)
        written.append(path)
    return written


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("assets"))
    args = parser.parse_args(argv)
    for path in write_character(args.out):
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
