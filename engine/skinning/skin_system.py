"""``SkinSystem``: at draw time, every palette-path character of a scene skinned in one call, across the cores.

Characters that share a :class:`~engine.skinning.skin_data.SkinData` are blended together by
:func:`~engine.skinning.kernels.crowd_skin` (the very blend one character runs, one character per thread), into one
array whose rows are the characters' own vertex arrays; each then only hands its vertices to its renderer (where a
view keeps that array in a mapped GL buffer, :meth:`SkinSystem.use_storage`, its renderers draw from it and nothing
is copied). A character of a :class:`~engine.skinning.crowd.Crowd` is left to its crowd, and one on another path or method, or a
handout's (the lab's functions), skins itself as ever.
"""

from __future__ import annotations

import numpy as np

from engine.scene import component as components
from engine.scene.system import System
from engine.skinning import skinned_game_object
from engine.skinning.kernels import crowd_skin
from engine.skinning.skinned_game_object import SkinnedGameObject

BATCH_FROM = 4  # characters of one data from which one parallel call pays for its threads (fewer: each skins itself)


class SkinGroup:
    """The characters of one data, their vertices as rows of one array, and their palettes' rows."""

    def __init__(self, characters: list, storage=None):
        self.characters = characters
        self.data = characters[0].data
        joints = len(self.data.skeleton)
        shape = (len(characters), *characters[0].vertices.shape)
        self.storage = storage  # (where the array lives: a view's mapped GL buffer, see SkinSystem.use_storage)
        self.vertices = storage.allocate(shape) if storage is not None else np.empty(shape, np.float32)
        for k, character in enumerate(characters):
            self.vertices[k] = character.vertices
            character.vertices = self.vertices[k]
        if storage is not None:
            storage.adopt(characters)
        self.palettes = np.zeros((len(characters), 2, joints + 1, 12), np.float32)
        self.active = np.zeros(len(characters), np.bool_)
        self._linear: tuple[int, list[int]] = (-1, [])  # (SETTINGS when listed, the rows on the palette path, linear)

    def release(self) -> None:
        for character in self.characters:
            character.vertices = np.array(character.vertices)
        if self.storage is not None:  # (after the vertices are out of it)
            self.storage.disown()
            self.storage = None

    def skin(self) -> None:
        if self.storage is not None:  # (the GPU may still be drawing the last frame's vertices: before any write,
            self.storage.wait()       # this batch's or a character's own, that skins itself in its draw)
        if self._linear[0] != skinned_game_object.SETTINGS[0]:  # (a path or method was set since they were listed)
            self._linear = (skinned_game_object.SETTINGS[0], [
                k for k, c in enumerate(self.characters) if c.skinning_path == "palette" and c.skinning_method == "linear"])
        poses, rows = [], []
        self.active[:] = False
        for k in self._linear[1]:
            character = self.characters[k]
            ready = not character.lab_functions and not character.batch_skinned and not character.morphing
            self.active[k] = ready
            if ready:
                poses.append(character.computed_pose())
                rows.append(k)
        if not poses:
            return
        batch = poses[0].batch
        if batch is not None and all(pose.batch is batch for pose in poses):  # (the animation's rows: one gather)
            self.palettes[rows] = batch.palette[[pose.batch_row for pose in poses]]
        else:
            for k, pose in zip(rows, poses, strict=True):
                self.palettes[k] = pose.palette_rows.reshape(self.palettes.shape[1:])
        layout = self.data.blend_runs
        crowd_skin(self.palettes, layout, self.data.joints, self.data.weights, self.data.bind_columns, self.vertices,
                   self.active)
        for k in np.flatnonzero(self.active):
            self.characters[k].batch_skinned = True


class SkinSystem(System):
    name = "skinning"

    def __init__(self):
        super().__init__()
        self.groups: list[SkinGroup] = []
        self._structure = -1
        self.storage_for = None  # characters -> where their group's vertex array lives (None: an ordinary array)

    def use_storage(self, storage_for) -> None:
        """Keep each group's vertex array where ``storage_for(characters)`` puts it: an object with ``allocate(shape)``
        (the array), ``adopt(characters)`` (their vertices are its rows now), ``wait()`` (before the batch writes it)
        and ``disown()`` (they have left it), or None for an ordinary array. A scene's view gives its mapped GL
        buffers, so that the batch skins straight into what is drawn. The groups are made again."""
        for group in self.groups:
            group.release()
        self.groups, self.storage_for, self._structure = [], storage_for, -1

    def claims(self, component) -> bool:
        return False

    def _find(self, root) -> None:
        for group in self.groups:
            group.release()
        by_data: dict[int, list] = {}
        for node in root.traverse():
            if isinstance(node, SkinnedGameObject) and node.is_root and node.crowd is None:
                by_data.setdefault(id(node.data), []).append(node)
        self.groups = [SkinGroup(characters, self.storage_for(characters) if self.storage_for else None)
                       for characters in by_data.values() if len(characters) >= BATCH_FROM]
        self._structure = components.STRUCTURE[0]

    def before_draw(self, root, batched: bool = True) -> None:
        if not batched:  # (each character skins itself, into its row if a view's buffer holds it: drawn by now)
            for group in self.groups:
                if group.storage is not None:
                    group.storage.wait()
            return
        if self._structure != components.STRUCTURE[0]:
            self._find(root)
        for group in self.groups:
            group.skin()
