"""Morph targets made in code: the sample with a bigger head and stronger arms, one at rest and one at full weight.

    python examples/morph_targets.py
    python examples/morph_targets.py --headless --frames 30 --screenshot morphs.png
"""

import numpy as np

from engine.app import app_arguments, gl_context, run
from engine.formats.morph_targets import MorphShape, MorphTargets
from engine.formats.weights import read_weights
from engine.rendering import OrbitCamera, box
from engine.rendering.scene_view import SceneView
from engine.scene import Scene
from engine.skinning import SkinData, SkinnedGameObject
from engine.skinning.sample import SAMPLE, load_sample


def grown(guy, joints: list[str], factor: float, channel: int) -> MorphShape:
    """A shape that scales the skin these joints move (by their weight) about each joint's bone."""
    mesh, skeleton, weights = guy.bind_mesh, guy.skeleton, guy.binding.matrix.tocsc()
    delta = np.zeros_like(mesh.positions)
    for joint in joints:
        j = skeleton.index(joint)
        w = weights[:, j].toarray().ravel()[:, None]
        start = skeleton.bind_world[j][:3, 3]
        end = skeleton.bind_world[np.flatnonzero(skeleton.parents == j)[0]][:3, 3]
        axis = (end - start) / np.linalg.norm(end - start)
        offset = mesh.positions - start
        across = offset - (offset @ axis)[:, None] * axis  # away from the bone, not along it
        delta += w * (factor - 1.0) * (offset if joint == "Head" else across)
    moved = np.flatnonzero(np.abs(delta).max(axis=1) > 1e-6)
    return MorphShape(channel, 1.0, moved, delta[moved])


guy = load_sample()
arms = ["LeftArm", "RightArm", "LeftForeArm", "RightForeArm"]
morphs = MorphTargets(["BigHead", "Strong"], [grown(guy, ["Head"], 1.4, 0), grown(guy, arms, 1.6, 1)])
data = SkinData.build(guy.bind_mesh, read_weights(SAMPLE["weights"]), guy.skeleton, guy.clips, morphs=morphs)
args = app_arguments(__doc__.splitlines()[0]).parse_args()
window = gl_context(args)
scene, view = Scene(), SceneView(OrbitCamera(yaw=0.0, pitch=5.0, distance=420.0, target=(0.0, 95.0, 0.0)))
view.camera.aspect = args.size[0] / args.size[1]
view.set_ground(*box((0.0, -1.0, 0.0), (1000.0, 2.0, 1000.0)))
for x, weight in ((-60.0, 0.0), (60.0, 1.0)):
    character = SkinnedGameObject.instance(data, f"guy at {weight:g}")
    character.position = (x, 0.0, 0.0)
    character.animator.set_clip("guy_idle")
    character.morphs["BigHead"] = character.morphs["Strong"] = weight  # (by name, as a script would)
    scene.add(character)
    view.add_character(character)
run(window, args, scene.advance, lambda: (scene.draw(), view.render()))
