"""A tube of two joints, twisted or bent: the classic picture of linear blend against dual quaternions.

``python -m engine.authoring.twist --out assets/screenshots/dq_twist.png`` renders it side by side, the
same 180° twist skinned with the lab's linear blend (the "candy wrapper") and with dual quaternions.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from engine.animation.clip import AnimationClip, Skeleton
from engine.formats.obj import OBJMesh
from engine.formats.weights import JointWeights, SkinWeights
from engine.maths import compose, euler_to_quat
from engine.skinning import SkinnedGameObject

LENGTH, RADIUS, RINGS, SIDES = 20.0, 2.0, 41, 24


def tube(rotation_xyz_degrees) -> tuple[SkinnedGameObject, np.ndarray]:
    """A closed cylinder along +y bound to ``Lower`` (origin) and ``Upper`` (half way), the weights ramping over
    the middle fifth; one frame with ``Upper`` rotated by the given Euler angles. Returns it and each vertex's ring."""
    ys = np.linspace(0, LENGTH, RINGS)
    angles = np.linspace(0, 2 * np.pi, SIDES, endpoint=False)
    ring = np.stack([np.cos(angles), np.zeros(SIDES), np.sin(angles)], 1)
    positions = np.concatenate([ring * RADIUS + [0, y, 0] for y in ys] + [[[0, 0, 0]], [[0, LENGTH, 0]]])
    rings = np.concatenate([np.full(SIDES, k) for k in range(RINGS)] + [[-1, -1]])
    normals = np.concatenate([ring] * RINGS + [[[0, -1, 0]], [[0, 1, 0]]])
    tris = []
    for r in range(RINGS - 1):
        for k in range(SIDES):
            a, b = r * SIDES + k, r * SIDES + (k + 1) % SIDES
            tris += [[a, b + SIDES, b], [a, a + SIDES, b + SIDES]]
    bottom, top = RINGS * SIDES, RINGS * SIDES + 1
    for k in range(SIDES):
        tris += [[bottom, k, (k + 1) % SIDES], [top, (RINGS - 1) * SIDES + (k + 1) % SIDES, (RINGS - 1) * SIDES + k]]
    v = np.arange(len(positions))
    mesh = OBJMesh(positions, np.zeros((0, 2)), normals, np.stack([v, -np.ones_like(v), v], 1), np.array(tris))
    x = np.clip((positions[:, 1] / LENGTH - 0.4) / 0.2, 0, 1)
    upper = x * x * (3 - 2 * x)
    weights = SkinWeights([JointWeights("Lower", v[upper < 1], 1 - upper[upper < 1]),
                           JointWeights("Upper", v[upper > 0], upper[upper > 0])], points=positions.copy())
    t = np.array([[0, 0, 0], [0, LENGTH / 2, 0]], float)
    q = np.array([[0, 0, 0, 1.0], euler_to_quat(np.array(rotation_xyz_degrees, float), "ZYX")])
    skeleton = Skeleton(["Lower", "Upper"], np.array([-1, 0]), compose(t, np.tile([0, 0, 0, 1.0], (2, 1)), 1.0))
    clip = AnimationClip("pose", 30.0, t[None], q[None], np.ones((1, 2)), ["Lower", "Upper"])
    return SkinnedGameObject.from_data(mesh, weights, skeleton, [clip], "tube"), rings


def render(out: Path, size: tuple[int, int] = (480, 300)) -> None:
    """The twisted tube, linear blend on the left, dual quaternion on the right, one PNG."""
    from PIL import Image

    from engine.rendering.context import headless_context
    window = headless_context()
    from engine.rendering.character_view import CharacterView
    from engine.rendering.offscreen import Offscreen

    halves = []
    for method in ("linear", "dq"):
        character, _ = tube([0, 180, 0])
        character.skinning_method = method
        view = CharacterView(character)
        view.camera.yaw, view.camera.pitch = 35.0, 15.0
        view.camera.aspect = size[0] / 2 / size[1]
        view.frame_clip()
        target = Offscreen(size[0] // 2, size[1])
        target.bind()
        character.draw()
        halves.append(target.read())
    window.close()
    Image.fromarray(np.hstack(halves)).save(out)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("assets/screenshots/dq_twist.png"))
    render(parser.parse_args(argv).out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
