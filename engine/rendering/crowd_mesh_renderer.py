"""Drawing a :class:`~engine.skinning.crowd.Crowd` on the palette path: every member's skinned vertices in one
buffer the batch skins straight into, drawn with one ``glMultiDrawElementsBaseVertex`` per material.

The crowd's vertex array (N, G, 8) is handed a :class:`~engine.rendering.mapped_buffer.MappedStorage`, so it
is the memory of one GL buffer: member ``i``'s vertices start at vertex ``i * G``, and the one index buffer is drawn
N times with that base vertex. Nothing is uploaded per member (where the driver cannot map a buffer persistently,
the whole array goes in one ``glBufferSubData``). Every member takes the renderer's one ``tint``.
"""

from __future__ import annotations

import ctypes
from pathlib import Path

from pyglet import gl

from engine.rendering.gl_utils import check_gl, load_program
from engine.rendering.mapped_buffer import crowd_storage
from engine.rendering.mesh_renderer import LAYOUT, MeshRenderer, Part, interleaved


class CrowdMeshRenderer(MeshRenderer):
    """Draws every member of ``crowd`` (skinned by its batch on the palette path) in one call per material."""

    def __init__(self, crowd, texture: Path | None = None, base_colour=(0.62, 0.62, 0.64), textures: dict | None = None,
                 mapped: bool | None = None):
        self.crowd = crowd
        data = crowd.data
        materials = crowd.members[0].bind_mesh if crowd.members else None
        self.storage = crowd_storage(crowd.storage, mapped, crowd.use_storage)
        self._setup(load_program("mesh"), self.storage.name, LAYOUT, data.indices, texture, base_colour,
                    gl.GL_STREAM_DRAW, materials, textures)
        self._bound, self._calls = self.storage.name, {}
        check_gl("CrowdMeshRenderer init")

    def upload(self, vertices=None) -> None:
        """The crowd's array to the GPU: nothing to do when the buffer is mapped."""
        self.storage.upload()
        self.uploads += 1

    def _bind_storage(self) -> None:
        """Point the vertex array at the storage's buffer (again after the crowd grew into a new one)."""
        if self._bound == self.storage.name:
            return
        gl.glBindVertexArray(self.vao)
        gl.glBindBuffer(gl.GL_ARRAY_BUFFER, self.storage.name)
        interleaved(LAYOUT)
        gl.glBindVertexArray(0)
        self._bound = self.storage.name

    def draw_part(self, part: Part) -> None:
        count, vertices = len(self.crowd.members), self.crowd.vertices.shape[1]
        key = (count, part.first, part.count)
        if key not in self._calls:  # the arguments, made once per crowd size and part
            counts = (gl.GLsizei * count)(*([part.count] * count))
            offsets = (ctypes.c_void_p * count)(*([4 * part.first] * count))
            bases = (gl.GLint * count)(*range(0, count * vertices, vertices))
            self._calls[key] = (counts, ctypes.cast(offsets, ctypes.c_void_p), bases, offsets)
        counts, offsets, bases, _ = self._calls[key]
        gl.glMultiDrawElementsBaseVertex(gl.GL_TRIANGLES, counts, gl.GL_UNSIGNED_INT, offsets, count, bases)

    def draw(self, view_projection, eye, light=(0.4, 0.9, 0.6), opacity: float = 1.0) -> None:
        if not self.crowd.members:
            return
        self.upload()
        self._bind_storage()
        super().draw(view_projection, eye, light, opacity)
        self.storage.fence()  # the crowd's next skinning waits for this draw
