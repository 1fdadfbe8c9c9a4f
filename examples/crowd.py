"""A crowd: N characters on one SkinData (bind mesh, weights, skeleton and clips shared), each its own instance
with its own Animator playing its own clip from its own time, posed and skinned together as one Crowd batch.

    python examples/crowd.py [--count 400] [--gpu]
    python examples/crowd.py --headless --frames 30 --screenshot crowd.png
"""

import numpy as np

from engine.app import app_arguments, gl_context, run
from engine.rendering import OrbitCamera, box
from engine.rendering.scene_view import SceneView
from engine.scene import Scene
from engine.skinning import SkinnedGameObject
from engine.skinning.crowd import Crowd
from engine.skinning.sample import load_sample

args = app_arguments(__doc__.splitlines()[0])
args.add_argument("--count", type=int, default=25, help="how many characters")
args.add_argument("--gpu", action="store_true", help="skin in the shader, all drawn in one instanced call")
args = args.parse_args()
window = gl_context(args)

data = load_sample().data  # loaded once; every instance shares it
scene, rng = Scene(), np.random.default_rng(1)
crowd = scene.add(Crowd(data))  # its update and draw pose and skin every member in one call each
side = int(np.ceil(np.sqrt(args.count)))
for k in range(args.count):
    guy = SkinnedGameObject.instance(data, f"guy{k}")  # its own joints, pose, vertex array and Animator
    guy.skinning_path = "gpu" if args.gpu else "palette"
    guy.position = ((k % side - side / 2) * 120.0, 0.0, (k // side) * 120.0)
    guy.animator.set_clip(int(rng.integers(len(data.clips))))  # its own clip...
    guy.animator.seek(seconds=float(rng.uniform(0, guy.animator.current.duration)))  # ...from its own time
    crowd.add(guy)

camera = OrbitCamera(target=np.array([0.0, 80.0, side * 50.0]), yaw=200.0, pitch=25.0, distance=side * 200.0)
camera.aspect = args.size[0] / args.size[1]
view = SceneView(camera, capacity=max(args.count, 1))
view.add_crowd(crowd)  # every member in one draw call, from the batch's buffer
view.set_ground(*box((0.0, -1.0, 0.0), (side * 300.0, 2.0, side * 300.0)))


def render():
    scene.draw()  # the crowd skins every member at once, straight into the buffer the view draws
    view.render()


run(window, args, scene.advance, render)
