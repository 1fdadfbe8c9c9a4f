import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from engine.maths import euler_to_quat
from engine.scene import Component, GameObject, SceneGraphError


def chain():
    a = GameObject("a", position=(1, 0, 0))
    b = a.add_child(GameObject("b", position=(0, 2, 0)))
    c = b.add_child(GameObject("c", position=(0, 0, 3)))
    return a, b, c


def test_world_transform_propagates_through_three_levels():
    a, b, c = chain()
    np.testing.assert_allclose(c.world_position, [1, 2, 3])
    a.rotation = euler_to_quat([0, 0, 90])  # turn the root: b's offset (0,2,0) becomes (-2,0,0)
    np.testing.assert_allclose(c.world_position, [1 - 2, 0, 3], atol=1e-12)
    b.scale = 2.0
    np.testing.assert_allclose(c.world_position, [1 - 2, 0, 6], atol=1e-12)


def test_world_cache_is_invalidated_by_any_ancestor():
    a, b, c = chain()
    first = c.world_matrix
    assert c.world_matrix is first  # cached
    a.position = (10, 0, 0)
    assert c.world_matrix is not first
    np.testing.assert_allclose(c.world_position, [10, 2, 3])


def test_reparent_keeping_world_transform():
    a, b, c = chain()
    other = GameObject("other", position=(5, 5, 5), rotation=euler_to_quat([30, 0, 0]), scale=2)
    before = c.world_matrix.copy()
    other.add_child(c, keep_world=True)
    assert c.parent is other and c not in b.children
    np.testing.assert_allclose(c.world_matrix, before, atol=1e-12)
    other.add_child(b)  # without keep_world the local transform stays
    np.testing.assert_allclose(b.local_matrix[:3, 3], [0, 2, 0])


def test_adding_under_own_descendant_is_refused():
    a, b, c = chain()
    with pytest.raises(SceneGraphError, match="cycle"):
        c.add_child(a)
    with pytest.raises(SceneGraphError):
        a.add_child(a)
    assert c.parent is b and a.parent is None


def test_removal_and_lookup_and_traversal_order():
    a, b, c = chain()
    d = a.add_child(GameObject("d"))
    assert [n.name for n in a.traverse()] == ["a", "b", "c", "d"]
    assert a.find("c") is c and a.find("zz") is None
    assert c.root is a
    before = c.world_matrix.copy()
    b.remove_child(c, keep_world=True)
    assert c.parent is None and c.root is c
    np.testing.assert_allclose(c.world_matrix, before)
    assert [n.name for n in a.traverse()] == ["a", "b", "d"]
    with pytest.raises(SceneGraphError):
        b.remove_child(d)


class Spin(Component):
    def __init__(self):
        self.updates = 0
        self.draws = 0

    def update(self, dt):
        self.updates += 1
        self.owner.position = self.owner.position + [dt, 0, 0]

    def draw(self):
        self.draws += 1


def test_components_update_and_draw_recursively():
    a, b, c = chain()
    spin = c.add_component(Spin())
    assert c.get_component(Spin) is spin and spin.owner is c
    a.update(0.5)
    a.update(0.5)
    a.draw()
    assert spin.updates == 2 and spin.draws == 1
    np.testing.assert_allclose(c.world_position, [2, 2, 3])
    spin.enabled = False
    a.update(1.0)
    assert spin.updates == 2
    c.remove_component(spin)
    assert spin.owner is None and c.get_component(Spin) is None


def fresh_world(o: GameObject) -> np.ndarray:
    """``o``'s world matrix made anew from its local parts and its ancestors' (no cache read)."""
    from engine.maths import compose
    local = compose(o._position, o._rotation, o._scale)
    return local if o.parent is None else fresh_world(o.parent) @ local


class Walker(GameObject):
    """A character-like object: a move of it is simple (nothing hangs from it), and it keeps a moved flag."""

    _root_moved = False

    def _simple_move(self) -> bool:
        return True

    def _invalidate_world(self) -> None:  # (as a character's root: moved)
        self._root_moved = True
        super()._invalidate_world()


def test_a_placer_writes_its_rows_alone_while_nothing_else_moves_and_binds_again_after_a_setter():
    """Objects bound to a Placer's rows: a step in which nothing else moved them writes the arrays alone (each
    object's moved flag set), and each object still reads as placed; a setter between two steps (a position, a
    rotation, a scale) is honoured, and the next step's placing takes over again."""
    from engine.scene.component import STRUCTURE
    from engine.scene.game_object import MOVES, Placer
    rng = np.random.default_rng(7)
    scene = GameObject("scene", position=(10.0, 0.0, -5.0), rotation=euler_to_quat((0.0, 30.0, 0.0)))
    objects = [scene.add_child(Walker(f"w{k}")) for k in range(12)]
    placer = Placer(objects)
    for step in range(8):
        outside = objects[step % len(objects)]
        if step in (3, 5, 6):  # a setter from outside between two steps
            if step == 3:
                outside.position = (1.0, 2.0, 3.0)
            elif step == 5:
                outside.rotation = euler_to_quat((10.0, 0.0, 0.0))
            else:
                outside.scale = 2.0
            np.testing.assert_allclose(outside.world_matrix, fresh_world(outside), atol=1e-9)
        fast = placer.generation == MOVES[0] and placer._bound_at == STRUCTURE[0]
        assert fast == (step not in (0, 3, 5, 6, 7))  # (the first step binds; a setter, or a scale changed, rebinds)
        for o in objects:
            o._root_moved = False
        positions = rng.normal(0, 100, (len(objects), 3))
        rotations = euler_to_quat(rng.uniform(-180, 180, (len(objects), 3)))
        rotations /= np.linalg.norm(rotations, axis=1, keepdims=True)
        placer.place(positions, rotations)
        positions[:] = 0.0  # (the Placer keeps its own copy)
        for k, o in enumerate(objects):
            assert o._root_moved
            np.testing.assert_allclose(o.world_matrix, fresh_world(o), atol=1e-9)
            np.testing.assert_allclose(o.position, placer._positions[k])
        assert (placer.generation == MOVES[0]) == (step != 6)  # (a new scale: gathered again, bound next step)


@given(st.integers(0, 2**32 - 1))
@settings(max_examples=25, deadline=None)
def test_a_placer_caches_what_each_object_would_compute(seed):
    """Characters under one parent placed at once: each one's cached matrices are its own, also where one's scale
    was set anew (it keeps no cache that step) or one moved under another parent; world_matrices reads the Placer's
    matrices while nothing moved, and each object's own once one of them or their parent moved."""
    from engine.scene.game_object import MOVES, PLACE_FROM, PlacedRows, Placer, world_matrices
    rng = np.random.default_rng(seed)
    scene = GameObject("scene", position=rng.normal(0, 50, 3), rotation=euler_to_quat(rng.uniform(-90, 90, 3)))
    objects = [scene.add_child(GameObject(f"c{k}", scale=rng.uniform(0.5, 2.0, 3))) for k in range(int(rng.integers(1, 17)))]
    for o in objects:
        o.add_child(GameObject("hat", position=(0, 10, 0)))
    placer = Placer(objects)
    other = GameObject("other", position=(3, 0, 0))
    for step in range(4):
        if step == 2:
            objects[0].scale = 3.0  # (a new scale array: no cache from the batch this step)
            other.add_child(objects[-1])
        positions = rng.normal(0, 100, (len(objects), 3))
        rotations = euler_to_quat(rng.uniform(-180, 180, (len(objects), 3)))
        rotations /= np.linalg.norm(rotations, axis=1, keepdims=True)
        placer.place(positions.copy(), rotations.copy())
        for k, o in enumerate(objects):
            np.testing.assert_array_equal(o._position, positions[k])
            np.testing.assert_allclose(o.world_matrix, fresh_world(o), atol=1e-9)
            np.testing.assert_allclose(o.children[0].world_matrix, fresh_world(o.children[0]), atol=1e-9)
        np.testing.assert_allclose(world_matrices(objects), [fresh_world(o) for o in objects], atol=1e-9)
        whole = len(objects) >= PLACE_FROM and step < 2  # (every one placed under the one parent: its matrices hold)
        assert (placer.generation == MOVES[0]) == whole
        some = PlacedRows(objects[::-2] + objects[:1])  # (some of them, in another order, one twice)
        np.testing.assert_allclose(some.world_positions(), [fresh_world(o)[:3, 3] for o in some.objects], atol=1e-9)
        assert (some.placer is placer) == (whole and len(some.objects) >= PLACE_FROM)  # (a few: each asked)
        mover = objects[int(rng.integers(len(objects)))] if step % 2 else scene  # one moved, or all with their parent
        mover.position = mover.position + rng.normal(0, 20, 3)
        assert placer.generation != MOVES[0]  # (read anew, not from the Placer)
        np.testing.assert_allclose(world_matrices(list(objects)), [fresh_world(o) for o in objects], atol=1e-9)
        np.testing.assert_allclose(some.world_positions(), [fresh_world(o)[:3, 3] for o in some.objects], atol=1e-9)
