"""GPU skinning beside the CPU path: the bind mesh stays on the GPU, the joint palette is uploaded per frame."""

from __future__ import annotations

import ctypes
from pathlib import Path

import numpy as np
from pyglet import gl

from engine.rendering.gl_utils import load_program
from engine.rendering.mesh_renderer import LAYOUT, MeshRenderer
from engine.skinning import SkinnedGameObject

MAX_JOINTS = 128  # as in shaders/mesh_gpu.vert
INFLUENCES = 4  # per vertex on the GPU path: the heaviest, renormalised


class GpuMeshRenderer(MeshRenderer):
    """Draws the character skinned in the vertex shader from ``character.gpu_palette``."""

    def __init__(self, character: SkinnedGameObject, texture: Path | None = None, base_colour=(0.62, 0.62, 0.64)):
        if len(character.joints) + 1 > MAX_JOINTS:
            raise ValueError(f"the GPU path holds {MAX_JOINTS - 1} joints; this character has {len(character.joints)}")
        self.character = character
        bind = character.bind_mesh.update()  # the bind pose's GPU arrays, uploaded once
        joints, weights = character.binding.top_influences(INFLUENCES, character.bind_mesh.corner_v,
                                                           rest_slot=len(character.joints))
        vertices = np.hstack([bind["position"], character.bind_normals, bind["uv"], joints, weights]).astype(np.float32)
        # same lighting as the CPU path
        self._setup(load_program("mesh_gpu", "mesh"), vertices, LAYOUT + (INFLUENCES, INFLUENCES), bind["indices"],
                    texture, base_colour, gl.GL_STATIC_DRAW)
        self.palette_location = gl.glGetUniformLocation(self.program.id, b"palette")
        self.normal_location = gl.glGetUniformLocation(self.program.id, b"normal_palette")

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


