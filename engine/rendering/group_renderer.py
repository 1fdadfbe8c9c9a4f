"""``CharacterGroupRenderer``: a scene's characters of one bind data on the gpu path, drawn in one instanced call.

Each character keeps its own pose, components and place in the scene graph; only its draw call is shared. Their
palettes go to one texture buffer in one ``glBufferSubData`` a frame, where a per-character renderer makes one
uniform upload and one draw call each. When the characters are the rows of one batch (the animation system's
:class:`~engine.animation.animation_system.PoseGroup`, whose poses are views into its arrays), in its order, the
batch's palette array is uploaded as it stands; otherwise their palettes are gathered first. The shader is
:class:`~engine.rendering.crowd_renderer.InstancedRenderer`'s: the linear blend, so a group takes only characters
skinned linearly with no morph targets (:func:`groupable`); the others keep renderers of their own.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from pyglet import gl

from engine.rendering.crowd_renderer import InstancedRenderer
from engine.rendering.gl_utils import BufferUpload, buffer, check_gl
from engine.scene.component import STRUCTURE


def groupable(character) -> bool:
    """Whether ``character`` can be drawn in a group: on the gpu path, skinned linearly, with no morph targets."""
    return character.skinning_path == "gpu" and character.skinning_method == "linear" and \
        (character.data.morphs is None or not character.data.morphs.shape_count)


class CharacterGroupRenderer(InstancedRenderer):
    """Draws ``characters`` (instances of one bind data, :func:`groupable`) in one instanced call per material part."""

    def __init__(self, characters: list, texture: Path | None = None, base_colour=(0.62, 0.62, 0.64),
                 textures: dict | None = None):
        self.characters = list(characters)
        self._poses = [c.pose for c in self.characters]  # (a character keeps its Pose object; its arrays may move)
        first = self.characters[0]
        joints = len(first.data.skeleton)
        self.palettes = np.zeros((len(self.characters), 2, joints + 1, 12), np.float32)
        self.palette_buffer = buffer(gl.GL_TEXTURE_BUFFER, self.palettes, gl.GL_STREAM_DRAW)
        self._setup_instanced(first.data, first.bind_mesh, texture, base_colour, textures, self.palette_buffer,
                              len(self.characters))
        self._send = BufferUpload(gl.GL_TEXTURE_BUFFER, self.palette_buffer)
        self._rows: tuple | None = None  # (the structure count, the batch whose rows they are, those rows or None)
        check_gl("CharacterGroupRenderer init")

    def instance_count(self) -> int:
        return len(self.characters)

    def set_tint(self, character, tint) -> None:
        """One character's colour."""
        k = next(k for k, c in enumerate(self.characters) if c is character)
        self.tints[k, :3] = np.asarray(tint, np.float32)
        self.set_tints(self.tints[:, :3])

    def _batch_rows(self) -> tuple:
        """The batch all the characters' poses are rows of, and those rows (None: they are not, or the batch's rows
        are them in order, so its array is theirs). Asked again only when the scene's structure changed (a batch is
        made again only then)."""
        if self._rows is None or self._rows[0] != STRUCTURE[0]:
            batches = {id(c.pose.batch) for c in self.characters}
            batch = self.characters[0].pose.batch
            if len(batches) != 1 or batch is None or not hasattr(batch, "palette"):
                self._rows = (STRUCTURE[0], None, None)
            else:
                rows = np.array([c.pose.batch_row for c in self.characters], np.int64)
                whole = len(rows) == len(batch.palette) and bool((rows == np.arange(len(rows))).all())
                self._rows = (STRUCTURE[0], batch, None if whole else rows)
        return self._rows[1:]

    def upload_palette(self) -> None:
        """Every character's pose brought up to date, and all their palettes sent in one call."""
        for character, pose in zip(self.characters, self._poses, strict=True):  # (drawn ones are up to date)
            if pose.dirty or character._root_moved:
                character.computed_pose()
        batch, rows = self._batch_rows()
        if batch is None:
            self.palettes[:] = np.array([c.pose.palette_rows for c in self.characters]).reshape(self.palettes.shape)
            source = self.palettes
        elif rows is None:
            source = batch.palette
        else:
            np.take(batch.palette, rows, axis=0, out=self.palettes)
            source = self.palettes
        self._send(source)
        self.uploads += 1

    upload_palettes = upload_palette

    def release(self) -> None:
        super().release()
        names = (gl.GLuint * 2)(self.palette_buffer, self.tint_buffer)
        gl.glDeleteBuffers(2, names)
        gl.glDeleteTextures(2, (gl.GLuint * 2)(self.palette_texture, self.tint_texture))
