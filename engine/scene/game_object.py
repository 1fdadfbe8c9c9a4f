"""``GameObject``: a named node with a local TRS transform, a cached world matrix, children and components."""

from __future__ import annotations

import weakref
from collections.abc import Iterator
from typing import TypeVar

import numpy as np

from engine.errors import EngineError
from engine.maths import compose, decompose, invert_affine
from engine.scene.component import STRUCTURE, Component, run_update, structure_changed

C = TypeVar("C", bound=Component)


class SceneGraphError(EngineError):
    """An operation that would break the tree (a cycle, an unknown child)."""


def world_matrices(objects: list) -> np.ndarray:
    """(N,4,4) each object's :attr:`~GameObject.world_matrix`: those not cached composed in one numpy call, each
    under its parent's world matrix (each distinct parent asked once) in one more, and cached, as their own
    ``world_matrix`` would cache them."""
    if len(objects) >= PLACE_FROM:  # (the objects a Placer has just placed, unmoved since: its matrices as they stand)
        for placer in PLACERS:
            if placer.generation == MOVES[0] and (objects is placer.objects or objects == placer.objects):
                return placer.world.copy()
    stale = [o for o in objects if o._world is None]
    if stale:
        local = compose(_stacked([o._position for o in stale], 3), _stacked([o._rotation for o in stale], 4),
                        _stacked([o._scale for o in stale], 3))
        above: dict[int, np.ndarray] = {}
        roots = 0
        for o in stale:
            parent = o.parent
            if parent is None:
                roots += 1
            elif id(parent) not in above:
                above[id(parent)] = parent.world_matrix
        if not above:
            world = local
        elif len(above) == 1 and not roots:  # (one parent, as a scene's characters have: one product)
            world = next(iter(above.values())) @ local
        else:
            eye = np.eye(4)
            world = np.array([eye if o.parent is None else above[id(o.parent)] for o in stale]) @ local
        for o, matrix, placed in zip(stale, local, world, strict=True):
            o._local, o._world = matrix, placed
        if len(stale) == len(objects):  # (every one moved, as a scene's walking characters all have)
            return world.copy()
    return _stacked([o._world for o in objects], 4).reshape(len(objects), 4, 4)


PLACE_FROM = 8  # objects from which a Placer composes their matrices at once (fewer: each when it is asked)
MOVES = [0]  # counts every world matrix dropped anywhere (a Placer's matrices hold while it has not moved)
PLACERS: weakref.WeakSet = weakref.WeakSet()  # the live Placers, whose objects world_matrices may read at once


class Placer:
    """Sets the local positions and rotations of a fixed list of objects at once, each step (a system's members'
    owners), each object told as its setters tell it. Under their parent, their local and world matrices are
    composed in one batch and cached, as :func:`world_matrices` caches them, in the same single pass over the objects
    (a thousand characters' attributes are far apart in memory: each pass over them costs more than the numpy). An
    object whose scale or parent is not the one the batch assumed keeps no matrices: they are made when asked."""

    def __init__(self, objects: list):
        self.objects = objects
        self._ids = {id(o) for o in objects}
        count = len(objects)
        # the objects' positions, rotations, local and world matrices as last placed: each object's own are views of
        # its rows (bound once), so that a step in which nothing else moved them writes the arrays alone
        self._positions, self._rotations = np.zeros((count, 3)), np.zeros((count, 4))
        self._local, self.world = np.zeros((count, 4, 4)), np.zeros((count, 4, 4))
        self._views = list(zip(self._positions, self._rotations, self._local, self.world, strict=True))
        self.generation = -1  # MOVES when they were placed (all of them), -1 when some keep none
        self._bound_at = -1  # STRUCTURE when every object was last bound to its rows (a simple move each)
        PLACERS.add(self)
        self._scales: list | None = None  # each object's scale array as last gathered, and (N,3) of them
        self._scale_rows = np.zeros((0, 3))
        self._simple_list: list[bool] = []
        self._simple_at = -1

    def _simple(self) -> list[bool]:
        """Whether each object is moved by setting its parts, its matrices and its moved flag alone
        (:meth:`GameObject._simple_move`), as the scene's structure last had it."""
        if self._simple_at != STRUCTURE[0]:
            self._simple_list, self._simple_at = [o._simple_move() for o in self.objects], STRUCTURE[0]
        return self._simple_list

    def place(self, positions: np.ndarray, rotations: np.ndarray) -> None:
        """``positions`` (N,3) and ``rotations`` (N,4), copied. When nothing else moved any of the objects since the
        last step (``MOVES`` as this Placer left it) and every one is still bound to its rows, the arrays are
        written and each object's moved flag set: no other pass over the objects."""
        objects = self.objects
        if self._scales is None:
            self._scales = [o._scale for o in objects]
            self._scale_rows = _stacked(self._scales, 3)
        parent = objects[0].parent if objects else None
        if not (len(objects) >= PLACE_FROM and parent is not None and id(parent) not in self._ids):
            for k, o in enumerate(objects):
                o._position, o._rotation = positions[k].copy(), rotations[k].copy()
                o._invalidate()
            self.generation = self._bound_at = -1
            return
        self._positions[:] = positions
        self._rotations[:] = rotations
        self._local[:] = compose(positions, rotations, self._scale_rows)
        np.matmul(parent.world_matrix, self._local, out=self.world)
        if self.generation == MOVES[0] and self._bound_at == STRUCTURE[0]:  # (each object's parts are its rows)
            for o in objects:
                o._root_moved = True
            MOVES[0] += 1
            self.generation = MOVES[0]
            return
        scales = self._scales
        every = bound = True
        for o, (p, r, m, w), scale, simple in zip(objects, self._views, scales, self._simple(), strict=True):
            if simple and o.parent is parent and o._scale is scale:  # (all its setters would do)
                o._position, o._rotation, o._local, o._world, o._root_moved = p, r, m, w, True
                continue
            bound = False
            o._position, o._rotation = p.copy(), r.copy()
            o._invalidate()
            if o.parent is not parent:
                every = False
            elif o._scale is scale:
                o._local, o._world = m.copy(), w.copy()
            else:  # (its scale was set anew: gathered again next step)
                self._scales, every = None, False
        MOVES[0] += 1  # (their matrices changed)
        self.generation = MOVES[0] if every else -1
        self._bound_at = STRUCTURE[0] if every and bound else -1


def _stacked(rows: list, width: int) -> np.ndarray:
    """(N, width) of N arrays of ``width`` numbers (or (4N, 4) of N 4x4 ones): one copy, quicker than ``np.array``'s."""
    return np.concatenate(rows).reshape(-1, width) if rows else np.zeros((0, width))


class PlacedRows:
    """Where a fixed list of objects stands among a Placer's objects, found once (again after the scene's structure
    changed), so that their world positions are read from its matrices at once while they hold."""

    def __init__(self, objects: list):
        self.objects = objects
        self.placer: Placer | None = None
        self.rows = np.zeros(0, np.int64)
        self._found_at = -1

    def _find(self) -> None:
        self.placer, self._found_at = None, STRUCTURE[0]
        for placer in PLACERS:
            if placer.generation != MOVES[0]:
                continue
            index = {id(o): k for k, o in enumerate(placer.objects)}
            rows = [index.get(id(o), -1) for o in self.objects]
            if -1 not in rows:
                self.placer, self.rows = placer, np.array(rows, np.int64)
                return

    def world_positions(self) -> np.ndarray:
        """(N,3) the objects' world positions (as :func:`world_positions` gives them)."""
        if len(self.objects) < PLACE_FROM:  # (a few: asked each, no Placer composes so few)
            return world_positions(self.objects)
        placer = self.placer
        if placer is None or placer.generation != MOVES[0]:
            if self._found_at != STRUCTURE[0]:
                self._find()
                placer = self.placer
        if placer is not None and placer.generation == MOVES[0]:
            return placer.world[self.rows, :3, 3]
        return world_positions(self.objects)


def world_positions(objects: list) -> np.ndarray:
    """(N,3) each object's world position: one object asked once however often it is listed (a thousand NPCs
    greeting or looking at one player), and many through :func:`world_matrices` (cached matrices read at once)."""
    if not objects:
        return np.zeros((0, 3))
    first = objects[0]
    if len(objects) == 1:
        return first.world_matrix[None, :3, 3].copy()
    if objects.count(first) == len(objects):
        return np.tile(first.world_matrix[:3, 3], (len(objects), 1))
    return world_matrices(objects)[:, :3, 3].copy()


class GameObject:
    """A node of the scene graph.

    ``position`` (3,), ``rotation`` (quaternion x, y, z, w) and ``scale`` (3,) make the local matrix
    ``T @ R @ S``; the world matrix is ``parent.world @ local``, cached until this node or an
    ancestor changes. ``update(dt)`` and ``draw()`` run this node's components, then recurse.
    """

    _drawn: tuple | None = None  # (the structure count, the component count, the components that draw)

    def __init__(self, name: str = "GameObject", position=(0.0, 0.0, 0.0), rotation=(0.0, 0.0, 0.0, 1.0),
                 scale=(1.0, 1.0, 1.0)):
        self.name = name
        self.parent: GameObject | None = None
        self.children: list[GameObject] = []
        self.components: list[Component] = []
        self._position = np.array(position, dtype=np.float64)
        self._rotation = np.array(rotation, dtype=np.float64)
        self._scale = np.broadcast_to(np.asarray(scale, dtype=np.float64), (3,)).copy()
        self._local: np.ndarray | None = None
        self._world: np.ndarray | None = None

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name!r}, children={len(self.children)})"

    # -- local transform -------------------------------------------------------------------------
    @property
    def position(self) -> np.ndarray:
        return self._position.copy()

    @position.setter
    def position(self, value) -> None:
        self._position = np.array(value, dtype=np.float64).reshape(3)
        self._invalidate()

    @property
    def rotation(self) -> np.ndarray:
        return self._rotation.copy()

    @rotation.setter
    def rotation(self, value) -> None:
        q = np.array(value, dtype=np.float64).reshape(4)
        self._rotation = q / np.linalg.norm(q)
        self._invalidate()

    @property
    def scale(self) -> np.ndarray:
        return self._scale.copy()

    @scale.setter
    def scale(self, value) -> None:
        self._scale = np.broadcast_to(np.asarray(value, dtype=np.float64), (3,)).copy()
        self._invalidate()

    def set_local(self, position, rotation, scale) -> None:
        """Set all three parts of the local transform at once (one invalidation)."""
        self._position = np.array(position, dtype=np.float64).reshape(3)
        self._rotation = np.array(rotation, dtype=np.float64).reshape(4)
        scale = np.array(scale, dtype=np.float64)
        self._scale = scale if scale.shape == (3,) else np.broadcast_to(scale, (3,)).copy()
        self._invalidate()

    def set_local_matrix(self, matrix) -> None:
        """Set the local transform from a 4x4 ``T @ R @ S`` matrix."""
        t, q, s = decompose(matrix)
        self.set_local(t, q, s)

    @property
    def local_matrix(self) -> np.ndarray:
        if self._local is None:
            self._local = compose(self._position, self._rotation, self._scale)
        return self._local

    @property
    def world_matrix(self) -> np.ndarray:
        """The cached world matrix itself: copy it to keep it past a move (a Placer writes its objects' in place)."""
        if self._world is None:
            local = self.local_matrix
            self._world = local if self.parent is None else self.parent.world_matrix @ local
        return self._world

    @property
    def world_position(self) -> np.ndarray:
        return self.world_matrix[:3, 3].copy()

    def _invalidate(self) -> None:
        self._local = None
        self._invalidate_world()

    def _simple_move(self) -> bool:
        """Whether a move of this object needs nothing but its local parts and matrices set, and its ``_root_moved``
        flag (a character's: nothing hangs from it to be told): a Placer then sets just those. Asked again when the
        scene's structure changes."""
        return False

    def _invalidate_world(self) -> None:
        if self._world is None and all(c._world is None for c in self.children):
            return
        self._world = None
        MOVES[0] += 1
        for child in self.children:
            child._invalidate_world()

    # -- hierarchy -------------------------------------------------------------------------------
    def add_child(self, child: GameObject, keep_world: bool = False) -> GameObject:
        """Make ``child`` a child of this object; with ``keep_world`` its world transform stays put."""
        if child is self or child.is_ancestor_of(self):
            raise SceneGraphError(
                f"cannot add {child.name!r} under {self.name!r}: {self.name!r} is {child.name!r} or one of "
                "its descendants, which would make a cycle")
        child.check_move(self)
        world = child.world_matrix.copy() if keep_world else None
        if child.parent is not None:
            child.parent._forget_child(child)
        child.parent = self
        self.children.append(child)
        structure_changed()
        if world is not None:
            child.set_local_matrix(invert_affine(self.world_matrix) @ world)
        else:
            child._invalidate_world()
        return child

    def remove_child(self, child: GameObject, keep_world: bool = False) -> GameObject:
        """Detach ``child``, which becomes a root; with ``keep_world`` its world transform stays put."""
        if child.parent is not self:
            raise SceneGraphError(f"{child.name!r} is not a child of {self.name!r}")
        child.check_move(None)
        world = child.world_matrix.copy() if keep_world else None
        self._forget_child(child)
        child.parent = None
        structure_changed()
        if world is not None:
            child.set_local_matrix(world)
        else:
            child._invalidate_world()
        return child

    def _forget_child(self, child: GameObject) -> None:
        """Take ``child`` off this object's children (it is removed, or moves under another parent); a subclass also
        drops what it keeps of its children."""
        self.children.remove(child)

    def check_move(self, parent: GameObject | None) -> None:
        """Raise :class:`SceneGraphError` if this object may not hang from ``parent`` (None: become a root). Any
        object may move; a skeleton's joints may not leave it."""

    def is_ancestor_of(self, other: GameObject) -> bool:
        node = other.parent
        while node is not None:
            if node is self:
                return True
            node = node.parent
        return False

    def traverse(self) -> Iterator[GameObject]:
        """This object and all its descendants, depth first, parents before children, in child order."""
        stack = [self]
        while stack:
            node = stack.pop()
            yield node
            stack.extend(reversed(node.children))

    def find(self, name: str) -> GameObject | None:
        """The first object named ``name`` in :meth:`traverse` order, or, for a path ``"a/b/c"``, the child ``c`` of
        the child ``b`` of the first ``a`` (each step the first child of that name); None if there is none."""
        first, _, rest = name.partition("/")
        node = next((node for node in self.traverse() if node.name == first), None)
        for step in rest.split("/") if rest else []:
            node = next((c for c in node.children if c.name == step), None) if node is not None else None
        return node

    @property
    def root(self) -> GameObject:
        node = self
        while node.parent is not None:
            node = node.parent
        return node

    # -- components ------------------------------------------------------------------------------
    def add_component(self, component: C) -> C:
        component.owner = self
        self.components.append(component)
        structure_changed()
        component.on_attach(self)
        return component

    def remove_component(self, component: Component) -> None:
        self.components.remove(component)
        structure_changed()
        component.on_detach()
        component.owner = None

    def get_component(self, kind: type[C]) -> C | None:
        return next((c for c in self.components if isinstance(c, kind)), None)

    # -- per-frame -------------------------------------------------------------------------------
    def update(self, dt: float) -> None:
        """Update this object's components (those no system steps), then its children."""
        for component in list(self.components):
            if component.enabled and component.system is None:
                run_update(component, dt)
        for child in list(self.children):
            child.update(dt)

    update.runs_components_only = True  # (a subclass's own update may do more: the scene never skips that one)

    def draw_components(self) -> None:
        """Draw this object's enabled components (those whose class draws anything: the list is made again when the
        scene's structure changes)."""
        drawn = self._drawn
        if drawn is None or drawn[0] != STRUCTURE[0] or drawn[1] != len(self.components):
            drawn = self._drawn = (STRUCTURE[0], len(self.components),
                                   [c for c in self.components if type(c).draw is not Component.draw or "draw" in vars(c)])
        for component in drawn[2]:
            if component.enabled:
                component.draw()

    def draw(self) -> None:
        """Draw this object's components, then recurse into the children."""
        self.draw_components()
        for child in self.children:
            child.draw()
