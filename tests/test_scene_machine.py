"""The scene graph, tested as the library it is: a hypothesis state machine adds, removes and reparents
objects (keeping the world transform or not, under scaled and rotated parents), moves them, and adds, removes,
enables and disables components; after every step the world matrices, the traversal order, ``find`` by name and by
path, and every component's lifecycle calls are checked against a naive model written here. A skinned character
takes part: its joints refuse to leave its skeleton, and an object attached to a hand follows it."""

from __future__ import annotations

import numpy as np
from hypothesis import settings
from hypothesis import strategies as st
from hypothesis.stateful import Bundle, RuleBasedStateMachine, invariant, precondition, rule

from engine.maths import compose, euler_to_quat, invert_affine
from engine.scene import Component, GameObject, SceneGraphError
from tests.conftest import two_joint_rig

NAMES = st.sampled_from(["a", "b", "c", "hand", "lamp"])
POSITIONS = st.tuples(*[st.floats(-50, 50, allow_nan=False)] * 3)
ANGLES = st.tuples(*[st.floats(-180, 180, allow_nan=False)] * 3)
SCALES = st.floats(0.5, 2.0)


class Counting(Component):
    """A component that counts what the scene graph calls on it."""

    def __init__(self):
        self.calls = {"on_attach": 0, "on_detach": 0, "update": 0, "draw": 0}

    def on_attach(self, owner) -> None:
        self.calls["on_attach"] += 1

    def on_detach(self) -> None:
        self.calls["on_detach"] += 1

    def update(self, dt: float) -> None:
        self.calls["update"] += 1

    def draw(self) -> None:
        self.calls["draw"] += 1


class SceneGraph(RuleBasedStateMachine):
    """The engine's objects beside a model: parent, local matrix and children order of every object, and what every
    component should have been called."""

    objects = Bundle("objects")
    components = Bundle("components")

    def __init__(self):
        super().__init__()
        self.parent: dict[int, GameObject | None] = {}
        self.local: dict[int, np.ndarray] = {}
        self.children: dict[int, list[GameObject]] = {}
        self.roots: list[GameObject] = []
        self.expected: dict[int, dict[str, int]] = {}  # component → its calls
        self.where: dict[int, GameObject | None] = {}  # component → owner
        self.character = None

    # -- the model ----------------------------------------------------------------------------------------------------
    def model_world(self, node: GameObject) -> np.ndarray:
        parent = self.parent[id(node)]
        return self.local[id(node)] if parent is None else self.model_world(parent) @ self.local[id(node)]

    def model_order(self, node: GameObject) -> list[GameObject]:
        out = [node]
        for child in self.children.get(id(node), []):
            out += self.model_order(child)
        return out

    def track(self, node: GameObject, parent: GameObject | None) -> None:
        self.parent[id(node)] = parent
        self.local[id(node)] = node.local_matrix.copy()
        self.children.setdefault(id(node), [])
        (self.children[id(parent)] if parent is not None else self.roots).append(node)

    def untrack_from(self, node: GameObject) -> None:
        parent = self.parent[id(node)]
        (self.children[id(parent)] if parent is not None else self.roots).remove(node)

    # -- rules -----------------------------------------------------------------------------------------------------------
    @rule(target=objects, name=NAMES, position=POSITIONS, angles=ANGLES, scale=SCALES)
    def new_root(self, name, position, angles, scale):
        node = GameObject(name, position=position, rotation=euler_to_quat(angles, "ZYX"), scale=scale)
        self.track(node, None)
        return node

    @rule(target=objects, parent=objects, name=NAMES, position=POSITIONS)
    def new_child(self, parent, name, position):
        node = parent.add_child(GameObject(name, position=position))
        self.track(node, parent)
        return node

    @rule(child=objects, parent=objects, keep_world=st.booleans())
    def reparent(self, child, parent, keep_world):
        if child is parent or child in self.model_order(child)[1:] or parent in self.model_order(child):
            try:
                parent.add_child(child, keep_world)
            except SceneGraphError:
                return
            raise AssertionError("a cycle was allowed")
        world = self.model_world(child)
        parent.add_child(child, keep_world)
        self.untrack_from(child)
        self.parent[id(child)] = parent
        self.children[id(parent)].append(child)
        if keep_world:
            self.local[id(child)] = invert_affine(self.model_world(parent)) @ world

    @rule(child=objects, keep_world=st.booleans())
    def detach(self, child, keep_world):
        parent = self.parent[id(child)]
        if parent is None:
            return
        world = self.model_world(child)
        parent.remove_child(child, keep_world)
        self.untrack_from(child)
        self.parent[id(child)] = None
        self.roots.append(child)
        if keep_world:
            self.local[id(child)] = world

    @rule(node=objects, position=POSITIONS, angles=ANGLES, scale=SCALES)
    def move(self, node, position, angles, scale):
        node.set_local(position, euler_to_quat(angles, "ZYX"), scale)
        self.local[id(node)] = compose(np.array(position), euler_to_quat(angles, "ZYX"), scale)

    @rule(target=components, node=objects)
    def add_component(self, node):
        component = node.add_component(Counting())
        self.expected[id(component)] = {"on_attach": 1, "on_detach": 0, "update": 0, "draw": 0}
        self.where[id(component)] = node
        return component

    @rule(component=components)
    def remove_component(self, component):
        owner = self.where[id(component)]
        if owner is None:
            return
        owner.remove_component(component)
        self.expected[id(component)]["on_detach"] += 1
        self.where[id(component)] = None

    @rule(component=components, enabled=st.booleans())
    def enable(self, component, enabled):
        component.enabled = enabled

    def expect(self, root: GameObject, *calls: str) -> None:
        """Every enabled component on ``root`` or below it is called ``calls`` once more."""
        below = {id(n) for n in self.model_order(root)}
        for key, owner in self.where.items():
            if owner is not None and id(owner) in below:
                if next(c for c in owner.components if id(c) == key).enabled:
                    for call in calls:
                        self.expected[key][call] += 1

    @rule()
    def update_and_draw(self):
        for root in list(self.roots):
            root.update(1 / 60)
            root.draw()
            self.expect(root, "update", "draw")

    @precondition(lambda self: self.character is None)
    @rule(target=objects)
    def a_character(self):
        from engine.animation.clip import AnimationClip, Skeleton
        from engine.skinning import SkinnedGameObject
        mesh, weights, htr = two_joint_rig()
        self.character = SkinnedGameObject.from_data(mesh, weights, Skeleton.from_htr(htr), [AnimationClip.from_htr(htr)])
        self.hand = self.character.joints[-1]
        self.track(self.character, None)
        self.children[id(self.character)] = []  # its joints are the skeleton's, checked apart
        return self.character

    @precondition(lambda self: self.character is not None)
    @rule(other=objects, keep_world=st.booleans())
    def a_joint_stays_in_its_skeleton(self, other, keep_world):
        for attempt in (lambda: other.add_child(self.hand, keep_world), lambda: self.hand.parent.remove_child(self.hand)):
            try:
                attempt()
            except SceneGraphError:
                continue
            raise AssertionError("a joint left its skeleton")

    @precondition(lambda self: self.character is not None)
    @rule(position=POSITIONS, time=st.floats(0, 2))
    def carried_in_the_hand(self, position, time):
        lamp = self.hand.add_child(GameObject("carried", position=position))
        self.character.update(time)
        self.expect(self.character, "update")
        expected = self.character.joint_world_matrices()[self.hand.joint_index] @ compose(np.array(position),
                                                                                          np.array([0, 0, 0, 1.0]), 1.0)
        np.testing.assert_allclose(lamp.world_matrix, expected, atol=1e-9)
        self.hand.remove_child(lamp)

    # -- invariants ------------------------------------------------------------------------------------------------------
    @invariant()
    def world_matrices_match(self):
        for root in self.roots:
            for node in self.model_order(root):
                if node is self.character:
                    continue
                np.testing.assert_allclose(node.world_matrix, self.model_world(node), atol=1e-7)

    @invariant()
    def traversal_and_find_match(self):
        def joint(n) -> bool:  # the character's joints: the skeleton's, not the model's (their names are not NAMES)
            return getattr(n, "character", n) is not n
        for root in self.roots:
            assert [n for n in root.traverse() if not joint(n)] == self.model_order(root)
            for name in ("a", "b", "c", "hand", "lamp", "missing"):
                assert root.find(name) is next((n for n in self.model_order(root) if n.name == name), None)
            for child in self.children.get(id(root), []):
                first = next(c for c in self.children[id(root)] if c.name == child.name)
                assert root.find(f"{root.name}/{child.name}") is first

    @invariant()
    def lifecycle_calls_match(self):
        for key, owner in self.where.items():
            if owner is not None:
                component = next(c for c in owner.components if id(c) == key)
                assert component.calls == self.expected[key], (component.calls, self.expected[key])


SceneGraph.TestCase.settings = settings(max_examples=100, stateful_step_count=30, deadline=None)
TestSceneGraph = SceneGraph.TestCase


def test_an_object_moved_under_a_sibling_on_a_character_is_updated_once_a_frame():
    """The case the machine found: a character's own child moved under another of its children. The character's
    list of its children left behind would update it twice a frame (once itself, once from its new parent)."""
    from engine.animation.clip import AnimationClip, Skeleton
    from engine.skinning import SkinnedGameObject
    mesh, weights, htr = two_joint_rig()
    character = SkinnedGameObject.from_data(mesh, weights, Skeleton.from_htr(htr), [AnimationClip.from_htr(htr)])
    moved, other = character.add_child(GameObject("moved")), character.add_child(GameObject("other"))
    counting = Counting()
    moved.add_component(counting)
    character.update(1 / 60)
    other.add_child(moved)
    character.update(1 / 60)
    assert counting.calls["update"] == 2
    character.joints[-1].add_child(moved)  # (from under a plain object onto a joint, then off it again)
    character.update(1 / 60)
    character.add_child(moved)
    character.update(1 / 60)
    assert counting.calls["update"] == 4
