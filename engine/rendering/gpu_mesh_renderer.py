"""GPU skinning beside the CPU path: the bind mesh stays on the GPU, the joint palette is uploaded per frame."""

from __future__ import annotations

import ctypes
import warnings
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
MAX_MORPHS = 64  # morph shapes applied at once, as in shaders/mesh_gpu.vert (more: the heaviest, with a warning)
MORPH_UNIT = 3  # the texture unit of the morph deltas' texture buffer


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
        self.joint_rows = len(character.pose.skin)
        self.morph_texture = self.morph_buffer = None
        if data.morphs is not None and data.morphs.shape_count:
            self.morph_buffer, self.morph_texture = _texture_buffer(data.morphs.texture)
        self._warned_morphs = False
        self._morph_uniforms = (np.zeros(MAX_MORPHS, np.int32), np.zeros(MAX_MORPHS, np.float32))
        self._morph_pointers = (self._morph_uniforms[0].ctypes.data_as(ctypes.POINTER(gl.GLint)),
                                self._morph_uniforms[1].ctypes.data_as(ctypes.POINTER(gl.GLfloat)))
        # (shape k is channel k and they fit: the pose's weights, which follow its palette, go in the palette's upload)
        self._weights_in_palette = self.morph_texture is not None and data.morphs.targets.one_to_one and \
            data.morphs.shape_count <= MAX_MORPHS
        self.program.use()
        self.locate(self.program.id)

    def locate(self, program: int) -> None:
        """The uniforms' places in ``program`` (this renderer's, or a read-back's of the same vertex shader), and the
        ones set once."""
        def where(name: bytes) -> int:
            return gl.glGetUniformLocation(program, name)
        self.palette_location, self.method_location, self.dq_location = where(b"palette"), where(b"method"), \
            where(b"dq_palette")
        self.morph_locations = (where(b"morph_count"), where(b"morph_shape"), where(b"morph_weight"),
                                where(b"morph_in_palette"))
        gl.glUniform1i(where(b"joint_rows"), self.joint_rows)
        gl.glUniform1i(where(b"morph_deltas"), MORPH_UNIT)
        gl.glUniform1i(where(b"morph_vertices"), self.character.data.vertex_count)
        gl.glUniform1i(self.morph_locations[0], 0)
        self._method = -1  # the shader's ``method`` as last set (a uniform keeps its value between frames)
        self._morph_count = 0  # shapes the uniforms hold (0: none sent yet); -1 where the weights follow the palette

    def release(self) -> None:
        super().release()
        if self.morph_texture is not None:
            if getattr(gl.current_context, "morph_unit_holds", None) == self.morph_texture:
                gl.current_context.morph_unit_holds = None
            gl.glDeleteTextures(1, (gl.GLuint * 1)(self.morph_texture))
            gl.glDeleteBuffers(1, (gl.GLuint * 1)(self.morph_buffer))

    def upload(self, vertices) -> None:  # the CPU-skinned arrays are not used on this path
        return

    def upload_palette(self, character: SkinnedGameObject | None = None) -> None:
        """The pose's palette in one call: (J+1) 3x4 skinning matrices, then their normal rotations, each three vec4
        rows (the shader applies them as dot products with the vertex). ``character``: another instance on the
        same bind data (a crowd drawn with one renderer)."""
        character = character or self.character
        pose = character.computed_pose()
        palette, dq = pose.pointers()
        in_palette = self._weights_in_palette and pose.morph_rows > 0  # (then one upload sends the weights too)
        gl.glUniform4fv(self.palette_location, 6 * self.joint_rows + (pose.morph_rows if in_palette else 0), palette)
        method = METHODS[character.skinning_method]
        if method != self._method:
            gl.glUniform1i(self.method_location, method)
            self._method = method
        if method:  # the dual quaternions and their scale rows (computed by the character's draw), in one call
            gl.glUniform4fv(self.dq_location, 5 * self.joint_rows, dq)
        if self.morph_texture is not None:
            self.upload_morphs(character, in_palette)
        self.uploads += 1

    def upload_morphs(self, character: SkinnedGameObject, in_palette: bool = False) -> None:
        """The morph shapes' weights, the deltas' texture bound on its unit. ``in_palette``: the pose's weights
        followed its palette in the palette's upload (shape k is channel k), so only the shader's mode is set, once.
        Otherwise, up to :data:`MAX_MORPHS` shapes the shader reads every shape's weight (skipping the zero ones);
        a mesh with more sends its active shapes, the heaviest :data:`MAX_MORPHS` of them, with a warning if more are
        active."""
        count_at, shape_at, weight_at, in_palette_at = self.morph_locations
        shapes, values = self._morph_uniforms
        shape_pointer, weight_pointer = self._morph_pointers
        if in_palette:  # (the usual frame: nothing more to send)
            if self._morph_count != -1:
                gl.glUniform1i(count_at, len(character.pose.morph_weights))
                gl.glUniform1i(in_palette_at, 1)
                self._morph_count = -1
            self._bind_deltas()
            return
        if self._morph_count == -1:  # (this pose's weights are elsewhere: the uniforms' arrays again)
            gl.glUniform1i(in_palette_at, 0)
            self._morph_count = 0
        weights = character.shape_weights()
        if len(weights) <= MAX_MORPHS:
            if not self._morph_count:  # (shape k is shape k, once)
                shapes[:] = np.arange(MAX_MORPHS)
                gl.glUniform1iv(shape_at, MAX_MORPHS, shape_pointer)
                gl.glUniform1i(count_at, len(weights))
                self._morph_count = len(weights)
            values[: len(weights)] = weights
            gl.glUniform1fv(weight_at, len(weights), weight_pointer)
        else:
            active = np.flatnonzero(weights)
            if len(active) > MAX_MORPHS:
                if not self._warned_morphs:
                    warnings.warn(f"{character.name}: {len(active)} morph shapes are applied at once; the GPU path "
                                  f"applies the {MAX_MORPHS} heaviest (the CPU paths apply all)", stacklevel=3)
                    self._warned_morphs = True
                active = np.sort(active[np.argsort(-np.abs(weights[active]), kind="stable")[:MAX_MORPHS]])
            count = len(active)
            gl.glUniform1i(count_at, count)
            if count:
                shapes[:count], values[:count] = active, weights[active]
                gl.glUniform1iv(shape_at, count, shape_pointer)
                gl.glUniform1fv(weight_at, count, weight_pointer)
        self._bind_deltas()

    def _bind_deltas(self) -> None:
        """The deltas' texture on :data:`MORPH_UNIT` (a unit keeps its texture between draws; only this binds it)."""
        context = gl.current_context
        if getattr(context, "morph_unit_holds", None) != self.morph_texture:
            gl.glActiveTexture(gl.GL_TEXTURE0 + MORPH_UNIT)
            gl.glBindTexture(gl.GL_TEXTURE_BUFFER, self.morph_texture)
            gl.glActiveTexture(gl.GL_TEXTURE0)
            context.morph_unit_holds = self.morph_texture

    def draw(self, view_projection: np.ndarray, eye: np.ndarray, light=(0.4, 0.9, 0.6), opacity: float = 1.0) -> None:
        self.program.use()
        self.upload_palette()
        super().draw(view_projection, eye, light, opacity)


def _texture_buffer(texels: np.ndarray) -> tuple[int, int]:
    """A buffer of (N,4) float32 texels and the RGBA32F buffer texture over it, or a MismatchError when the GL's
    limit is smaller."""
    limit = gl.GLint()
    gl.glGetIntegerv(gl.GL_MAX_TEXTURE_BUFFER_SIZE, ctypes.byref(limit))
    if len(texels) > limit.value:
        raise MismatchError(f"the morph targets need {len(texels):,} texels on the GPU path, more than this GL's "
                            f"{limit.value:,} (use the CPU paths)")
    name, texture = gl.GLuint(), gl.GLuint()
    gl.glGenBuffers(1, ctypes.byref(name))
    gl.glBindBuffer(gl.GL_TEXTURE_BUFFER, name)
    data = np.ascontiguousarray(texels, np.float32)
    gl.glBufferData(gl.GL_TEXTURE_BUFFER, max(data.nbytes, 16), data.ctypes.data_as(ctypes.c_void_p), gl.GL_STATIC_DRAW)
    gl.glGenTextures(1, ctypes.byref(texture))
    gl.glBindTexture(gl.GL_TEXTURE_BUFFER, texture)
    gl.glTexBuffer(gl.GL_TEXTURE_BUFFER, gl.GL_RGBA32F, name)
    gl.glBindTexture(gl.GL_TEXTURE_BUFFER, 0)
    return name.value, texture.value
