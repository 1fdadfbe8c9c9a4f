"""GPU skinning beside the CPU path: the bind mesh stays on the GPU, the joint palette is uploaded per frame."""

from __future__ import annotations

import ctypes
from pathlib import Path

import numpy as np
from pyglet import gl

from engine.rendering.gl_utils import (
    attribute,
    buffer,
    check_gl,
    load_program,
    vertex_array,
)
from engine.rendering.mesh_renderer import MeshRenderer
from engine.skinning import SkinnedGameObject

MAX_JOINTS = 128  # as in shaders/mesh_gpu.vert
INFLUENCES = 4  # per vertex on the GPU path: the heaviest, renormalised
STRIDE = 16 * 4  # position 3, normal 3, uv 2, joints 4, weights 4


class GpuMeshRenderer(MeshRenderer):
    """Draws the character skinned in the vertex shader from ``character.gpu_palette``."""

    def __init__(self, character: SkinnedGameObject, texture: Path | None = None):
        if len(character.joints) + 1 > MAX_JOINTS:
            raise ValueError(f"the GPU path holds {MAX_JOINTS - 1} joints; this character has {len(character.joints)}")
        self.character = character
        mesh = character.bind_mesh
        c = mesh.corners
        joints, weights = character.binding.top_influences(INFLUENCES, character.bind_mesh.corner_v,
                                                           rest_slot=len(character.joints))
        uv = mesh.uvs[c[:, 1]] if len(mesh.uvs) else np.zeros((len(c), 2))
        data = np.hstack([mesh.positions[c[:, 0]], character.bind_normals, uv, joints, weights]).astype(np.float32)
        self.program = load_program("mesh_gpu", "mesh")  # same lighting as the CPU path
        self.count = len(mesh.triangles) * 3
        self.vao = vertex_array()
        gl.glBindVertexArray(self.vao)
        self.vbo = buffer(gl.GL_ARRAY_BUFFER, data, gl.GL_STATIC_DRAW)
        self.ibo = buffer(gl.GL_ELEMENT_ARRAY_BUFFER, mesh.triangles.astype(np.uint32).ravel(), gl.GL_STATIC_DRAW)
        for location, (size, offset) in enumerate(((3, 0), (3, 12), (2, 24), (4, 32), (4, 48))):
            attribute(location, size, STRIDE, offset)
        gl.glBindVertexArray(0)
        self.palette_location = gl.glGetUniformLocation(self.program.id, b"palette")
        self.normal_location = gl.glGetUniformLocation(self.program.id, b"normal_palette")
        self.uploads = 0
        self.base_colour = (0.62, 0.62, 0.64)
        self.texture = self._load_texture(texture) if texture is not None else None
        self.use_texture = self.texture is not None
        check_gl("GpuMeshRenderer init")

    def upload(self, arrays) -> None:  # the CPU-skinned arrays are not used on this path
        return

    def _set_uniforms(self) -> None:
        from engine.skinning.equation import normal_matrix

        palette = self.character.gpu_palette
        mats = np.ascontiguousarray(palette.astype(np.float32).transpose(0, 2, 1))  # column-major for GL
        normals = np.ascontiguousarray(normal_matrix(palette).astype(np.float32).transpose(0, 2, 1))
        gl.glUniformMatrix4fv(self.palette_location, len(palette), gl.GL_FALSE,
                              mats.ctypes.data_as(ctypes.POINTER(gl.GLfloat)))
        gl.glUniformMatrix3fv(self.normal_location, len(palette), gl.GL_FALSE,
                              normals.ctypes.data_as(ctypes.POINTER(gl.GLfloat)))
        self.uploads += 1

    def draw(self, view_projection: np.ndarray, eye: np.ndarray, light=(0.4, 0.9, 0.6)) -> None:
        self.program.use()
        self._set_uniforms()
        super().draw(view_projection, eye, light)


