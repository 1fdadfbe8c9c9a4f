"""Instanced drawing of a :class:`~engine.skinning.crowd.Crowd` on the GPU path: one draw call for all of its members.

The bind mesh is on the GPU once (as :class:`~engine.rendering.gpu_mesh_renderer.GpuMeshRenderer` has it); every
member's palette, which the crowd's batch computes into one array, is read from one texture buffer, and each
member's tint from another; ``shaders/mesh_gpu_instanced.vert`` reads its own by ``gl_InstanceID``. The palette
array is the memory of that buffer, persistently mapped (:class:`~engine.rendering.mapped_buffer.MappedStorage`), so
the batch poses straight into what the shader reads and nothing is uploaded; where the driver cannot map a buffer
persistently, the array goes in one ``glBufferSubData`` a frame. The skinning matrices already hold each member's
root (world) matrix, so no model matrix is needed. The linear blend (dual quaternions stay with the per-character
renderer).
"""

from __future__ import annotations

import ctypes
from pathlib import Path

import numpy as np
from pyglet import gl

from engine.rendering.gl_utils import buffer, check_gl, load_program, update_buffer, upload_matrix
from engine.rendering.mapped_buffer import crowd_storage
from engine.rendering.mesh_renderer import LAYOUT, MeshRenderer

INFLUENCES = 4

# pyglet's shader introspection knows no samplerBuffer uniforms: they are set as any sampler is (an int unit)
from pyglet.graphics import shader as _pyglet_shader  # noqa: E402

_pyglet_shader._uniform_setters.setdefault(gl.GL_SAMPLER_BUFFER, _pyglet_shader._uniform_setters[gl.GL_SAMPLER_2D])


def _buffer_texture(name: int, texture: int = 0) -> int:
    """An RGBA32F buffer texture (``texture``, or a new one) reading buffer ``name``."""
    if not texture:
        made = gl.GLuint()
        gl.glGenTextures(1, ctypes.byref(made))
        texture = made.value
    gl.glBindTexture(gl.GL_TEXTURE_BUFFER, texture)
    gl.glTexBuffer(gl.GL_TEXTURE_BUFFER, gl.GL_RGBA32F, name)
    gl.glBindTexture(gl.GL_TEXTURE_BUFFER, 0)
    return texture


class InstancedRenderer(MeshRenderer):
    """Every instance of one bind mesh in one instanced draw: the palettes (per instance as (2, J+1, 12): skinning
    rows, then normal rows) read from the texture buffer :attr:`palette_texture`, a tint each from another. A
    subclass says how many instances there are (:meth:`instance_count`) and puts their palettes where the shader
    reads them (:meth:`upload_palettes`)."""

    def _setup_instanced(self, data, materials, texture, base_colour, textures, palette_buffer: int,
                         count: int) -> None:
        joints, weights = data.top_influences(INFLUENCES)
        vertices = np.hstack([data.vertices, joints, weights]).astype(np.float32)
        self._setup(load_program("mesh_gpu_instanced", "mesh"), vertices, LAYOUT + (INFLUENCES, INFLUENCES),
                    data.indices, texture, base_colour, gl.GL_STATIC_DRAW, materials, textures)
        self.joint_rows = len(data.skeleton) + 1
        self.palette_texture = _buffer_texture(palette_buffer)
        self.tints = np.ones((max(count, 1), 4), np.float32)
        self.tint_buffer = buffer(gl.GL_TEXTURE_BUFFER, self.tints, gl.GL_STREAM_DRAW)
        self.tint_texture = _buffer_texture(self.tint_buffer)
        self.program.use()
        gl.glUniform1i(gl.glGetUniformLocation(self.program.id, b"joint_rows"), self.joint_rows)
        gl.glUniform1i(gl.glGetUniformLocation(self.program.id, b"palettes"), 1)
        gl.glUniform1i(gl.glGetUniformLocation(self.program.id, b"tints"), 2)
        self.program.stop()

    def upload(self, vertices) -> None:  # the members' CPU arrays are not used on this path
        return

    def instance_count(self) -> int:
        raise NotImplementedError

    def upload_palettes(self) -> None:
        raise NotImplementedError

    def drawn(self) -> None:
        """After the draw (a mapped buffer is fenced here)."""

    def draw_part(self, part) -> None:
        """The part's triangles for every instance, in one call."""
        gl.glDrawElementsInstanced(gl.GL_TRIANGLES, part.count, gl.GL_UNSIGNED_INT, ctypes.c_void_p(4 * part.first),
                                   self._count)

    def set_tints(self, tints) -> None:
        """Each instance's colour (N,3), 1 1 1 for none."""
        self._grow_tints(len(tints))
        self.tints[: len(tints), :3] = np.asarray(tints, np.float32)
        update_buffer(gl.GL_TEXTURE_BUFFER, self.tint_buffer, self.tints)

    def _grow_tints(self, count: int) -> None:
        """Room for ``count`` tints (the new ones 1 1 1)."""
        if len(self.tints) >= count:
            return
        self.tints = np.vstack([self.tints, np.ones((count - len(self.tints), 4), np.float32)])
        gl.glBindBuffer(gl.GL_TEXTURE_BUFFER, self.tint_buffer)
        gl.glBufferData(gl.GL_TEXTURE_BUFFER, self.tints.nbytes, self.tints.ctypes.data_as(ctypes.c_void_p),
                        gl.GL_STREAM_DRAW)

    def draw(self, view_projection: np.ndarray, eye: np.ndarray, light=(0.4, 0.9, 0.6), opacity: float = 1.0) -> None:
        count = self.instance_count()
        if not count:
            return
        p = self.program
        p.use()
        self.upload_palettes()
        upload_matrix(p, "view_projection", view_projection)
        p["eye"] = tuple(float(x) for x in eye)
        p["light_direction"] = tuple(light)
        p["opacity"] = float(opacity)
        p["diffuse_map"] = 0
        gl.glActiveTexture(gl.GL_TEXTURE1)
        gl.glBindTexture(gl.GL_TEXTURE_BUFFER, self.palette_texture)
        gl.glActiveTexture(gl.GL_TEXTURE2)
        gl.glBindTexture(gl.GL_TEXTURE_BUFFER, self.tint_texture)
        gl.glActiveTexture(gl.GL_TEXTURE0)
        gl.glBindVertexArray(self.vao)
        self._count = count
        self.draw_parts(opacity)
        gl.glBindVertexArray(0)
        p.stop()
        self.drawn()
        check_gl(f"{type(self).__name__} draw")


class CrowdRenderer(InstancedRenderer):
    """Draws every member of ``crowd`` (their poses as the crowd's batch left them) in one instanced call.
    ``mapped``: keep the palettes in a persistently mapped buffer (None: where the driver can)."""

    def __init__(self, crowd, texture: Path | None = None, base_colour=(0.62, 0.62, 0.64), textures: dict | None = None,
                 mapped: bool | None = None):
        self.crowd = crowd
        self.storage = crowd_storage(crowd.palette_storage, mapped, crowd.use_palette_storage)
        materials = crowd.members[0].bind_mesh if crowd.members else None
        self._setup_instanced(crowd.data, materials, texture, base_colour, textures, self.storage.name,
                              len(crowd.members))
        self._bound = self.storage.name
        check_gl("CrowdRenderer init")

    def instance_count(self) -> int:
        return len(self.crowd.members)

    def upload_palettes(self) -> None:
        """Every member's palette where the shader reads it: nothing to copy when the buffer is mapped, else the
        crowd's array in one call (the texture re-pointed if the crowd grew into a new buffer)."""
        if self._bound != self.storage.name:
            _buffer_texture(self.storage.name, self.palette_texture)
            self._bound = self.storage.name
        self._grow_tints(len(self.crowd.members))
        self.storage.upload()
        self.uploads += 1

    def drawn(self) -> None:
        self.storage.fence()  # the crowd's next pose waits for this draw
