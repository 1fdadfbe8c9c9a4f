"""GPU skinning beside the CPU path: the bind mesh stays on the GPU, the joint palette is uploaded per frame."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from pyglet import gl

from engine.errors import MismatchError
from engine.rendering.gl_utils import load_program
from engine.rendering.mesh_renderer import LAYOUT, MeshRenderer
from engine.skinning import SkinnedGameObject

MAX_JOINTS = 256  # as in shaders/mesh_gpu.vert, the root's slot included
INFLUENCES = 4  # per vertex on the GPU path: the heaviest, renormalised
METHODS = {"linear": 0, "dq": 1, "blend": 2}  # the shader's ``method``


class GpuMeshRenderer(MeshRenderer):
    """Draws the character skinned in the vertex shader from its pose's palette (one upload per frame)."""

    def __init__(self, character: SkinnedGameObject, texture: Path | None = None, base_colour=(0.62, 0.62, 0.64),
                 textures: dict | None = None):
        if len(character.joints) + 1 > MAX_JOINTS:
            raise MismatchError(f"the GPU path holds {MAX_JOINTS - 1} joints; this character has "
                                f"{len(character.joints)} (use the CPU paths)")
        self.character = character
        data = character.data
        joints, weights = data.top_influences(INFLUENCES)
        vertices = np.hstack([data.vertices, joints, weights, data.blend[:, None]]).astype(np.float32)  # bind, once
        # same lighting as the CPU path
        self._setup(load_program("mesh_gpu", "mesh"), vertices, LAYOUT + (INFLUENCES, INFLUENCES, 1), data.indices,
                    texture, base_colour, gl.GL_STATIC_DRAW, character.bind_mesh, textures)
        self.palette_location = gl.glGetUniformLocation(self.program.id, b"palette")
        self.method_location = gl.glGetUniformLocation(self.program.id, b"method")
        self.dq_location = gl.glGetUniformLocation(self.program.id, b"dq_palette")
        self.joint_rows = len(character.pose.skin)
        self.program.use()
        gl.glUniform1i(gl.glGetUniformLocation(self.program.id, b"joint_rows"), self.joint_rows)
        self._method = -1  # the shader's ``method`` as last set (a uniform keeps its value between frames)

    def upload(self, vertices) -> None:  # the CPU-skinned arrays are not used on this path
        return

    def upload_palette(self, character: SkinnedGameObject | None = None) -> None:
        """The pose's palette in one call: (J+1) 3x4 skinning matrices, then their normal rotations, each three vec4
        rows (the shader applies them as dot products with the vertex). ``character``: another instance on the
        same bind data (a crowd drawn with one renderer)."""
        character = character or self.character
        pose = character.computed_pose()
        palette, dq = pose.pointers()
        gl.glUniform4fv(self.palette_location, 6 * self.joint_rows, palette)
        method = METHODS[character.skinning_method]
        if method != self._method:
            gl.glUniform1i(self.method_location, method)
            self._method = method
        if method:  # the dual quaternions and their scale rows (computed by the character's draw), in one call
            gl.glUniform4fv(self.dq_location, 5 * self.joint_rows, dq)
        self.uploads += 1

    def draw(self, view_projection: np.ndarray, eye: np.ndarray, light=(0.4, 0.9, 0.6), opacity: float = 1.0) -> None:
        self.program.use()
        self.upload_palette()
        super().draw(view_projection, eye, light, opacity)
