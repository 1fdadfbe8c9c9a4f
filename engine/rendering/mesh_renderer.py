"""Draws a skinned ``OBJMesh``: a vertex buffer allocated once, rewritten in place once per frame.

Each material's triangles are drawn with its own colour and texture (one draw call per ``usemtl`` range,
still one upload per frame); a texture given explicitly (``--texture``) is laid over every material.
"""

from __future__ import annotations

import ctypes
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from PIL import Image
from pyglet import gl

from engine.rendering.gl_utils import BufferUpload, attribute, buffer, check_gl, load_program, upload_matrix, vertex_array

LAYOUT = (3, 3, 2)  # position, normal, uv floats per vertex


def interleaved(layout: tuple[int, ...]) -> None:
    """Point the bound vertex array's attributes 0, 1, ... at the bound buffer's interleaved floats, ``layout`` floats
    each (position, normal, uv: :data:`LAYOUT`)."""
    stride, offset = sum(layout) * 4, 0
    for location, size in enumerate(layout):
        attribute(location, size, stride, offset)
        offset += size * 4


@dataclass
class Part:
    """The triangles of one material: indices ``first`` to ``first + count``, drawn in ``colour``/``texture``."""

    first: int
    count: int
    colour: tuple[float, float, float]
    texture: int | None
    opacity: float = 1.0


class MeshRenderer:
    """Receives the interleaved vertex array the root hands over (``upload``) and draws it lit and textured.

    ``materials``: the mesh whose ``usemtl`` ranges and MTL materials give each part its colour and texture;
    ``textures``: a cache (path → GL texture) shared by renderers drawing the same files.
    """

    def __init__(self, vertices: np.ndarray, indices: np.ndarray, texture: Path | None = None,
                 base_colour=(0.62, 0.62, 0.64), materials=None, textures: dict | None = None):
        self._setup(load_program("mesh"), vertices, LAYOUT, indices, texture, base_colour, gl.GL_DYNAMIC_DRAW,
                    materials, textures)

    def _setup(self, program, vertices: np.ndarray | int, layout: tuple[int, ...], indices: np.ndarray,
               texture: Path | None, base_colour, usage: int, materials=None, textures: dict | None = None) -> None:
        """Vertex array, buffers (``vertices`` interleaved by ``layout``, or the name of a GL buffer that already
        holds them), index buffer and texture, once."""
        self.program = program
        self.count = len(indices)
        self.vao = vertex_array()
        gl.glBindVertexArray(self.vao)
        if isinstance(vertices, int):
            self.vbo = vertices
            gl.glBindBuffer(gl.GL_ARRAY_BUFFER, self.vbo)
        else:
            self.vbo = buffer(gl.GL_ARRAY_BUFFER, vertices, usage)
        self._upload = BufferUpload(gl.GL_ARRAY_BUFFER, self.vbo)
        self.ibo = buffer(gl.GL_ELEMENT_ARRAY_BUFFER, indices.astype(np.uint32), gl.GL_STATIC_DRAW)
        interleaved(layout)
        gl.glBindVertexArray(0)
        self.uploads = 0
        self.base_colour = base_colour
        self._textures = textures if textures is not None else {}
        self.texture = self._texture(texture) if texture is not None else None
        self.parts = self._parts(materials, base_colour)
        self.use_texture = any(part.texture is not None for part in self.parts)
        self.tint = (1.0, 1.0, 1.0)
        check_gl(f"{type(self).__name__} init")

    shared: tuple[int, int] | None = None  # (buffer, first vertex) another array's GL buffer holds this mesh in

    def draw_from(self, shared: tuple[int, int] | None) -> None:
        """Draw the vertices from ``shared`` = (a buffer, the first vertex: a row of a skin batch's mapped array, which
        the batch skins straight into, so :meth:`upload` has nothing to copy); None: from this renderer's own buffer
        again, uploaded each frame."""
        if shared == self.shared:
            return
        gl.glBindVertexArray(self.vao)
        gl.glBindBuffer(gl.GL_ARRAY_BUFFER, self.vbo if shared is None else shared[0])
        interleaved(LAYOUT)
        gl.glBindVertexArray(0)
        self.shared = shared

    def release(self) -> None:
        """Free this renderer's vertex array and buffers (its textures are shared with the view's others)."""
        names = (gl.GLuint * 2)(self.vbo, self.ibo)
        gl.glDeleteBuffers(2, names)
        gl.glDeleteVertexArrays(1, (gl.GLuint * 1)(self.vao))

    def _texture(self, path: Path) -> int | None:
        """The GL texture of an image file, loaded once per cache (None, with a warning, if unreadable)."""
        key = str(Path(path).resolve())
        if key not in self._textures:
            self._textures[key] = self._load_texture(Path(path))
        return self._textures[key]

    def _parts(self, mesh, colour) -> list[Part]:
        """One part per ``usemtl`` range of ``mesh`` (the whole mesh in ``colour`` without materials)."""
        ranges = [(name, first) for name, first in (mesh.material_ranges if mesh is not None else [])
                  if name in mesh.materials]
        if not ranges:
            return [Part(0, self.count, tuple(colour), self.texture)]
        parts = []
        ends = [first for _, first in ranges[1:]] + [self.count // 3]
        for (name, first), end in zip(ranges, ends, strict=True):
            material = mesh.materials[name]
            texture = self.texture
            if texture is None and material.texture is not None:
                if Path(material.texture).is_file():
                    texture = self._texture(material.texture)
                else:
                    warnings.warn(f"texture {material.texture} not found; drawing material {name!r} in its colour",
                                  stacklevel=4)
            if end > first:
                parts.append(Part(3 * first, 3 * (end - first), tuple(material.diffuse), texture, material.opacity))
        parts.sort(key=lambda part: part.opacity < 1.0)  # see-through parts last, over the opaque ones
        return parts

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

    heat: np.ndarray | None = None  # (G,) weights shown as a heat map instead of the materials (set to show one)
    _heat_texture: int | None = None

    def upload(self, vertices: np.ndarray) -> None:
        """Once per frame: overwrite the vertex buffer with the newly skinned (G,8) float32 vertices (with a heat
        map shown, each vertex's weight in its texture coordinate)."""
        if self.shared is not None:
            if self.heat is None:  # (skinned straight into the buffer drawn: nothing to copy)
                self.uploads += 1
                return
            self.draw_from(None)  # (a heat map is this mesh's own: its own buffer)
        if self.heat is not None:
            vertices = vertices.copy()
            vertices[:, 6], vertices[:, 7] = self.heat, 0.5
        self._upload(vertices)
        self.uploads += 1
        check_gl("MeshRenderer upload")

    def set_part(self, part: Part) -> None:
        """The program's colour and texture for one part (its texture bound on unit 0; the gradient for a heat map)."""
        if self.heat is not None:
            if self._heat_texture is None:
                from engine.rendering.heat_map import gradient_texture
                self._heat_texture = gradient_texture()
            self.program["base_colour"] = (1.0, 1.0, 1.0)
            self.program["use_texture"] = 1
            gl.glBindTexture(gl.GL_TEXTURE_2D, self._heat_texture)
            return
        textured = self.use_texture and part.texture is not None
        self.program["base_colour"] = part.colour
        self.program["use_texture"] = 1 if textured else 0
        if textured:
            gl.glBindTexture(gl.GL_TEXTURE_2D, part.texture)

    def draw_part(self, part: Part) -> None:
        """The draw call of one part's triangles (from the first vertex of a shared buffer's row, if drawn from one)."""
        if self.shared is not None:
            gl.glDrawElementsBaseVertex(gl.GL_TRIANGLES, part.count, gl.GL_UNSIGNED_INT, ctypes.c_void_p(4 * part.first),
                                        self.shared[1])
            return
        gl.glDrawElements(gl.GL_TRIANGLES, part.count, gl.GL_UNSIGNED_INT, ctypes.c_void_p(4 * part.first))

    def draw_parts(self, opacity: float) -> None:
        """Each part's colour and texture, then its draw call (:meth:`draw_part`); a see-through part blended over
        the opaque ones (the parts are in that order)."""
        p = self.program
        for part in self.parts:
            self.set_part(part)
            see_through = part.opacity < 1.0 and opacity >= 1.0
            if see_through:
                p["opacity"] = float(part.opacity)
                gl.glEnable(gl.GL_BLEND)
                gl.glBlendFunc(gl.GL_SRC_ALPHA, gl.GL_ONE_MINUS_SRC_ALPHA)
            self.draw_part(part)
            if see_through:
                gl.glDisable(gl.GL_BLEND)
                p["opacity"] = float(opacity)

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
        p["tint"] = self.tint
        p["diffuse_map"] = 0
        gl.glActiveTexture(gl.GL_TEXTURE0)
        gl.glBindVertexArray(self.vao)
        self.draw_parts(opacity)
        gl.glBindVertexArray(0)
        p.stop()
        if opacity < 1.0:
            gl.glDepthMask(gl.GL_TRUE)
            gl.glDisable(gl.GL_BLEND)
        check_gl("MeshRenderer draw")
