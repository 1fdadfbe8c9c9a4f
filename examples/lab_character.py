"""The lab's own three files (an OBJ bind mesh, an HTR skeleton and clip, Maya's weights XML) in a window, drawn by
the lab's recursion written out here: each joint adds its term of v'_i = sum_j w_ji T_j^W (T_j^Bind)^-1 v_i,
its children after it, and the root sums the terms and hands the mesh over once.

    python examples/lab_character.py [--obj guy.obj --weights guy_weights.xml --htr jab.htr]
    python examples/lab_character.py --headless --frames 30 --screenshot lab.png
"""

from engine.app import app_arguments, gl_context, run
from engine.rendering.character_view import CharacterView
from engine.skinning import SkinnedGameObject
from engine.skinning.sample import SAMPLE

args = app_arguments(__doc__.splitlines()[0])
args.add_argument("--obj", default=SAMPLE["obj"])
args.add_argument("--weights", default=SAMPLE["weights"])
args.add_argument("--htr", default=SAMPLE["htr"][3], help="the clip (default: the sample's jab)")
args = args.parse_args()
window = gl_context(args)
root = SkinnedGameObject.load(args.obj, args.weights, args.htr)  # the root: the whole character
root.lab_functions = True  # each joint calls the lab's skinning_matrix, normal_matrix and joint_term
view = CharacterView(root)  # draws after every draw(): the mesh, its joints, the grid
view.options.xray = view.options.bones = True
view.camera.aspect = args.size[0] / args.size[1]


def draw_joint(joint: SkinnedGameObject) -> None:
    """The lab's SkinnedGameObject::draw: this joint's term for the vertices it moves, then its children."""
    joint.add_skinning_terms()
    for child in joint.children:
        if isinstance(child, SkinnedGameObject):
            draw_joint(child)


def render() -> None:
    root.computed_pose()  # every joint's T_j^W for this frame
    root.accumulator.prepare(root.skinning_method)
    draw_joint(root)  # the root's own term (vertices no joint moves), then the whole tree
    root.finish_tree()  # sum_j, per vertex, into the intermediate mesh
    for upload in root.mesh_listeners:
        upload(root.vertices)  # one upload a frame
    view.draw()


run(window, args, root.update, render)
