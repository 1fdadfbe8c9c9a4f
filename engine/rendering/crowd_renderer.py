"""Instanced drawing of a :class:`~engine.skinning.crowd.Crowd` on the GPU path: one draw call for all of its members.

The bind mesh is on the GPU once (as :class:`~engine.rendering.gpu_mesh_renderer.GpuMeshRenderer` has it); every
member's palette, which the crowd's batch computes into one array, goes into one texture buffer in one upload per
frame, and each member's tint into another; ``shaders/mesh_gpu_instanced.vert`` reads its own by
``gl_InstanceID``. The skinning matrices already hold each member's root (world) matrix, so no model matrix is
needed. The linear blend (dual quaternions stay with the per-character renderer).
"""

from __future__ import annotations

import ctypes
from pathlib import Path

import numpy as np
from pyglet import gl

from engine.rendering.gl_utils import buffer, check_gl, load_program, update_buffer, upload_matrix
from engine.rendering.mesh_renderer import LAYOUT, MeshRenderer

INFLUENCES = 4

# pyglet's shader introspection knows no samplerBuffer uniforms: they are set as any sampler is (an int unit)
from pyglet.graphics import shader as _pyglet_shader  # noqa: E402

_pyglet_shader._uniform_setters.setdefault(gl.GL_SAMPLER_BUFFER, _pyglet_shader._uniform_setters[gl.GL_SAMPLER_2D])


def _texture_buffer(data: np.ndarray) -> tuple[int, int]:
    """A buffer and the RGBA32F buffer texture that reads it."""
    name = buffer(gl.GL_TEXTURE_BUFFER, data, gl.GL_STREAM_DRAW)
    texture = gl.GLuint()
    gl.glGenTextures(1, ctypes.byref(texture))
    gl.glBindTexture(gl.GL_TEXTURE_BUFFER, texture)
    gl.glTexBuffer(gl.GL_TEXTURE_BUFFER, gl.GL_RGBA32F, name)
    gl.glBindTexture(gl.GL_TEXTURE_BUFFER, 0)
    return name, texture.value


class CrowdRenderer(MeshRenderer):
    """Draws every member of ``crowd`` (their poses as the crowd's batch left them) in one instanced call."""

    def __init__(self, crowd, texture: Path | None = None, base_colour=(0.62, 0.62, 0.64), textures: dict | None = None):
        self.crowd = crowd
        data = crowd.data
        joints, weights = data.top_influences(INFLUENCES)
        vertices = np.hstack([data.vertices, joints, weights]).astype(np.float32)
        materials = crowd.members[0].bind_mesh if crowd.members else None
        self._setup(load_program("mesh_gpu_instanced", "mesh"), vertices, LAYOUT + (INFLUENCES, INFLUENCES),
                    data.indices, texture, base_colour, gl.GL_STATIC_DRAW, materials, textures)
        self.joint_rows = len(data.skeleton) + 1
        self.palette_buffer, self.palette_texture = _texture_buffer(crowd.palette)
        self._palette_bytes = crowd.palette.nbytes
        self.tints = np.ones((max(len(crowd.members), 1), 4), np.float32)
        self.tint_buffer, self.tint_texture = _texture_buffer(self.tints)
        self.program.use()
        gl.glUniform1i(gl.glGetUniformLocation(self.program.id, b"joint_rows"), self.joint_rows)
        gl.glUniform1i(gl.glGetUniformLocation(self.program.id, b"palettes"), 1)
        gl.glUniform1i(gl.glGetUniformLocation(self.program.id, b"tints"), 2)
        self.program.stop()
        check_gl("CrowdRenderer init")

    def upload(self, vertices) -> None:  # the members' CPU arrays are not used on this path
        return

    def set_tints(self, tints) -> None:
        """Each member's colour (N,3), 1 1 1 for none."""
        self.tints[: len(tints), :3] = np.asarray(tints, np.float32)
        update_buffer(gl.GL_TEXTURE_BUFFER, self.tint_buffer, self.tints)

    def upload_palettes(self) -> None:
        """Every member's palette in one call (the crowd's batch array, as it is; regrown if members joined)."""
        palette = self.crowd.palette
        if palette.nbytes != self._palette_bytes:
            gl.glBindBuffer(gl.GL_TEXTURE_BUFFER, self.palette_buffer)
            gl.glBufferData(gl.GL_TEXTURE_BUFFER, palette.nbytes, palette.ctypes.data_as(ctypes.c_void_p),
                            gl.GL_STREAM_DRAW)
            self._palette_bytes = palette.nbytes
            if len(self.tints) < len(self.crowd.members):
                self.tints = np.vstack([self.tints, np.ones((len(self.crowd.members) - len(self.tints), 4), np.float32)])
                gl.glBindBuffer(gl.GL_TEXTURE_BUFFER, self.tint_buffer)
                gl.glBufferData(gl.GL_TEXTURE_BUFFER, self.tints.nbytes, self.tints.ctypes.data_as(ctypes.c_void_p),
                                gl.GL_STREAM_DRAW)
        else:
            update_buffer(gl.GL_TEXTURE_BUFFER, self.palette_buffer, palette)
        self.uploads += 1

    def draw(self, view_projection: np.ndarray, eye: np.ndarray, light=(0.4, 0.9, 0.6), opacity: float = 1.0) -> None:
        count = len(self.crowd.members)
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
        for part in self.parts:
            self.set_part(part)
            gl.glDrawElementsInstanced(gl.GL_TRIANGLES, part.count, gl.GL_UNSIGNED_INT, ctypes.c_void_p(4 * part.first),
                                       count)
        gl.glBindVertexArray(0)
        p.stop()
        check_gl("CrowdRenderer draw")
