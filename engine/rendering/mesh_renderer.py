"""Draws a skinned ``OBJMesh``: a vertex buffer allocated once, rewritten in place once per frame."""

from __future__ import annotations

import ctypes
import warnings
from pathlib import Path

import numpy as np
from PIL import Image
from pyglet import gl

from engine.rendering.gl_utils import attribute, buffer, check_gl, load_program, update_buffer, upload_matrix, vertex_array

LAYOUT = (3, 3, 2)  # position, normal, uv floats per vertex


class MeshRenderer:
    """Receives the interleaved vertex array the root hands over (``upload``) and draws it lit and textured."""

    def __init__(self, vertices: np.ndarray, indices: np.ndarray, texture: Path | None = None,
                 base_colour=(0.62, 0.62, 0.64)):
        self._setup(load_program("mesh"), vertices, LAYOUT, indices, texture, base_colour, gl.GL_DYNAMIC_DRAW)

    def _setup(self, program, vertices: np.ndarray, layout: tuple[int, ...], indices: np.ndarray,
               texture: Path | None, base_colour, usage: int) -> None:
        """Vertex array, buffers (``vertices`` interleaved by ``layout``), index buffer and texture, once."""
        self.program = program
        self.count = len(indices)
        self.vao = vertex_array()
        gl.glBindVertexArray(self.vao)
        self.vbo = buffer(gl.GL_ARRAY_BUFFER, vertices, usage)
        self.ibo = buffer(gl.GL_ELEMENT_ARRAY_BUFFER, indices.astype(np.uint32), gl.GL_STATIC_DRAW)
        stride, offset = sum(layout) * 4, 0
        for location, size in enumerate(layout):
            attribute(location, size, stride, offset)
            offset += size * 4
        gl.glBindVertexArray(0)
        self.uploads = 0
        self.base_colour = base_colour
        self.texture = self._load_texture(texture) if texture is not None else None
        self.use_texture = self.texture is not None
        check_gl(f"{type(self).__name__} init")

    @staticmethod
    def _load_texture(path: Path) -> int | None:
        try:
            image = Image.open(path).convert("RGBA").transpose(Image.Transpose.FLIP_TOP_BOTTOM)
        except (OSError, ValueError) as exc:
            warnings.warn(f"texture {path} could not be read ({exc}); drawing untextured", stacklevel=3)
            return None
        data = np.asarray(image, dtype=np.uint8)
        name = gl.GLuint()
        gl.glGenTextures(1, ctypes.byref(name))
        gl.glBindTexture(gl.GL_TEXTURE_2D, name)
        gl.glTexImage2D(gl.GL_TEXTURE_2D, 0, gl.GL_RGBA8, image.width, image.height, 0, gl.GL_RGBA,
                        gl.GL_UNSIGNED_BYTE, data.ctypes.data_as(ctypes.c_void_p))
        gl.glGenerateMipmap(gl.GL_TEXTURE_2D)
        gl.glTexParameteri(gl.GL_TEXTURE_2D, gl.GL_TEXTURE_MIN_FILTER, gl.GL_LINEAR_MIPMAP_LINEAR)
        gl.glTexParameteri(gl.GL_TEXTURE_2D, gl.GL_TEXTURE_MAG_FILTER, gl.GL_LINEAR)
        return name.value

    def upload(self, vertices: np.ndarray) -> None:
        """Once per frame: overwrite the vertex buffer with the newly skinned (G,8) float32 vertices."""
        update_buffer(gl.GL_ARRAY_BUFFER, self.vbo, vertices)
        self.uploads += 1
        check_gl("MeshRenderer upload")

    def draw(self, view_projection: np.ndarray, eye: np.ndarray, light=(0.4, 0.9, 0.6), opacity: float = 1.0) -> None:
        """Draw lit; with ``opacity`` below 1 the mesh is blended over what is behind it and writes no depth."""
        p = self.program
        p.use()
        p["opacity"] = float(opacity)
        if opacity < 1.0:
            gl.glEnable(gl.GL_BLEND)
            gl.glBlendFunc(gl.GL_SRC_ALPHA, gl.GL_ONE_MINUS_SRC_ALPHA)
            gl.glDepthMask(gl.GL_FALSE)
        upload_matrix(p, "view_projection", view_projection)
        p["eye"] = tuple(float(x) for x in eye)
        p["light_direction"] = tuple(light)
        p["base_colour"] = self.base_colour
        textured = self.use_texture and self.texture is not None
        p["use_texture"] = 1 if textured else 0
        if textured:
            gl.glActiveTexture(gl.GL_TEXTURE0)
            gl.glBindTexture(gl.GL_TEXTURE_2D, self.texture)
            p["diffuse_map"] = 0
        gl.glBindVertexArray(self.vao)
        gl.glDrawElements(gl.GL_TRIANGLES, self.count, gl.GL_UNSIGNED_INT, ctypes.c_void_p(0))
        gl.glBindVertexArray(0)
        p.stop()
        if opacity < 1.0:
            gl.glDepthMask(gl.GL_TRUE)
            gl.glDisable(gl.GL_BLEND)
        check_gl("MeshRenderer draw")
