"""Walk your own character: a glTF or FBX file with an Animator (idle, walk, run by speed), a controller and a
follow camera on a ground. W A S D to move, Shift to run.

    python examples/walk_your_character.py MODEL.glb [--idle NAME --walk NAME --run NAME]
    python examples/walk_your_character.py --headless --frames 30 --screenshot walk.png   (the sample character)
"""

import numpy as np

from engine.animation.stride import stride_speed
from engine.app import app_arguments, gl_context, run
from engine.gameplay import CharacterController, FollowCamera, InputState, ScriptedInput, parse_script
from engine.gameplay.playable import configure_animator
from engine.rendering import OrbitCamera, box
from engine.rendering.scene_view import SceneView
from engine.scene import Scene

args = app_arguments(__doc__.splitlines()[0])
args.add_argument("model", nargs="?", help="a .glb/.gltf/.fbx character (default: the sample)")
for gait, default in (("idle", "idle"), ("walk", "walk"), ("run", "run")):
    args.add_argument(f"--{gait}", default=default, help=f"the {gait} clip's name (or the end of it)")
args = args.parse_args()
window = gl_context(args)

if args.model is None:
    from engine.skinning.sample import load_sample
    character = load_sample()
elif args.model.lower().endswith(".fbx"):
    from engine.convert.fbx import load_fbx_character
    character = load_fbx_character(args.model)
else:
    from engine.convert.gltf import load_gltf_character
    character = load_gltf_character(args.model)
named = {gait: [c for c in character.clips if c.name.endswith(getattr(args, gait))] for gait in ("idle", "walk", "run")}
clips = {gait: found[0] for gait, found in named.items() if found}  # idle and walk needed, run if there is one
feet = ("LeftFoot", "RightFoot")  # the stride's planted foot gives the speed at which the feet do not slide
measured = feet[0] in character.skeleton
walk = stride_speed(clips["walk"], character.skeleton, feet).speed if measured else 80.0
run_speed = stride_speed(clips["run"], character.skeleton, feet).speed if measured and "run" in clips else 2 * walk

scene, state, camera = Scene(), InputState(), OrbitCamera(yaw=180.0, pitch=15.0, distance=500.0)
if args.headless:  # no keyboard: walk forwards, as a player holding W would
    scene.root.add_component(ScriptedInput(state, parse_script("hold W 100")))
character.add_component(CharacterController(state, lambda: camera.yaw, walk, run_speed))
configure_animator(character, clips, walk, run_speed, upper=None)  # the one Animator, after the controller
scene.add(character)
scene.root.add_component(FollowCamera(camera, character, height=90.0, smoothing=0.2))
view = SceneView(camera)
view.add_character(character)
view.set_ground(*box((0.0, -1.0, 0.0), (3000.0, 2.0, 3000.0)))
camera.aspect = args.size[0] / args.size[1]


def render():
    scene.draw()  # the character skins itself and hands its vertices to its buffer
    view.render()


run(window, args, scene.advance, render, state)
print(f"walked {np.linalg.norm(character.world_position):.0f} cm at up to {walk:.0f} cm/s")
