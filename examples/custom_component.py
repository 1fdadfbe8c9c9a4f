"""A component of your own: a box carried in the character's right hand. It hangs from the hand joint, so the
scene graph carries it; its component makes it swing a little, as a lantern would.

    python examples/custom_component.py
    python examples/custom_component.py --headless --frames 30 --screenshot carried.png
"""

import numpy as np

from engine.app import app_arguments, gl_context, run
from engine.maths.rotation import axis_quat
from engine.rendering import OrbitCamera, box
from engine.rendering.scene_view import SceneView
from engine.scene import Component, GameObject, Scene
from engine.skinning.sample import load_sample


class Swing(Component):
    """Swings its object about x, ``amplitude`` degrees each way, ``period`` seconds a swing."""

    def __init__(self, amplitude: float = 25.0, period: float = 1.2):
        self.amplitude, self.period, self.time = amplitude, period, 0.0

    def update(self, dt: float) -> None:
        self.time += dt
        angle = np.radians(self.amplitude) * np.sin(2 * np.pi * self.time / self.period)
        self.owner.rotation = axis_quat(0, angle)


args = app_arguments(__doc__.splitlines()[0]).parse_args()
window = gl_context(args)
guy = load_sample()
guy.skinning_path = "palette"
guy.animator.set_clip("guy_walk")
lantern = GameObject("lantern")
lantern.position = (14.0, 0.0, 0.0)  # past the hand, along the hand joint's x axis (the arm, in bind pose)
lantern.add_component(Swing())
guy.find("RightHand").add_child(lantern)  # attached: it follows the hand every frame
scene = Scene()
scene.add(guy)

camera = OrbitCamera(yaw=-60.0, pitch=10.0, distance=330.0)  # from the right-hand side
camera.aspect = args.size[0] / args.size[1]
view = SceneView(camera)
view.add_character(guy)
view.set_ground(*box((0.0, -1.0, 0.0), (1000.0, 2.0, 1000.0)))
carried = view.add_prop(*box((0.0, 0.0, 0.0), (10.0, 14.0, 10.0)), colour=(0.95, 0.75, 0.2))


def render():
    scene.draw()
    vertices, _ = box((0.0, 0.0, 0.0), (10.0, 14.0, 10.0))
    world = lantern.world_matrix  # where the scene graph put it this frame
    vertices[:, :3] = vertices[:, :3] @ world[:3, :3].T + world[:3, 3]
    vertices[:, 3:6] = vertices[:, 3:6] @ world[:3, :3].T
    carried.upload(vertices)
    view.render()


run(window, args, scene.advance, render)
