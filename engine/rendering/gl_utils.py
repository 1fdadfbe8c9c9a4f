"""Small helpers over pyglet's GL bindings: shader loading, buffers, error checks."""

from __future__ import annotations

import ctypes
from pathlib import Path

import numpy as np
from pyglet import gl
from pyglet.graphics import shader as pyglet_shader
from pyglet.graphics.shader import Shader, ShaderProgram

SHADERS = Path(__file__).resolve().parents[2] / "shaders"
DEBUG = False

# pyglet 2.x introspects every uniform and knows no ``samplerBuffer`` (the GPU path's morph deltas): it is set like
# any sampler, by its texture unit
pyglet_shader._uniform_setters.setdefault(gl.GL_SAMPLER_BUFFER, pyglet_shader._uniform_setters[gl.GL_SAMPLER_2D])


def load_program(name: str, fragment: str | None = None) -> ShaderProgram:
    """``shaders/<name>.vert`` + ``shaders/<fragment or name>.frag``, compiled at run time."""
    vert = (SHADERS / f"{name}.vert").read_text()
    frag = (SHADERS / f"{fragment or name}.frag").read_text()
    return ShaderProgram(Shader(vert, "vertex"), Shader(frag, "fragment"))


def check_gl(where: str) -> None:
    """In debug mode, raise on any pending GL error."""
    if not DEBUG:
        return
    err = gl.glGetError()
    if err != gl.GL_NO_ERROR:
        raise RuntimeError(f"OpenGL error 0x{err:04x} after {where}")


def buffer(target: int, data: np.ndarray, usage: int = gl.GL_DYNAMIC_DRAW) -> int:
    """A new buffer object filled with ``data`` (allocated once)."""
    name = gl.GLuint()
    gl.glGenBuffers(1, ctypes.byref(name))
    gl.glBindBuffer(target, name)
    data = np.ascontiguousarray(data)
    gl.glBufferData(target, data.nbytes, data.ctypes.data_as(ctypes.c_void_p), usage)
    return name.value


def update_buffer(target: int, name: int, data: np.ndarray) -> None:
    """Write ``data`` over the start of an existing buffer (``glBufferSubData``; no reallocation)."""
    data = np.ascontiguousarray(data)
    gl.glBindBuffer(target, name)
    gl.glBufferSubData(target, 0, data.nbytes, data.ctypes.data_as(ctypes.c_void_p))


class BufferUpload:
    """Writes an array over the start of a buffer, once per frame. A character's vertex array never moves, so its
    pointer and size are read once, while the same array keeps coming (this is most of an upload's cost)."""

    def __init__(self, target: int, name: int):
        self.target, self.name = target, name
        self._data: np.ndarray | None = None
        self._arguments: tuple = ()

    def __call__(self, data: np.ndarray) -> None:
        if data is not self._data:
            self._data = np.ascontiguousarray(data)
            self._arguments = (self.target, 0, self._data.nbytes, ctypes.c_void_p(self._data.ctypes.data))
        gl.glBindBuffer(self.target, self.name)
        gl.glBufferSubData(*self._arguments)


def vertex_array() -> int:
    name = gl.GLuint()
    gl.glGenVertexArrays(1, ctypes.byref(name))
    return name.value


def attribute(location: int, size: int, stride: int, offset: int) -> None:
    gl.glEnableVertexAttribArray(location)
    gl.glVertexAttribPointer(location, size, gl.GL_FLOAT, gl.GL_FALSE, stride, ctypes.c_void_p(offset))


def upload_matrix(program: ShaderProgram, name: str, m: np.ndarray) -> None:
    """A column-vector matrix into a GLSL ``mat4`` (GL wants column-major: the transpose's rows)."""
    program[name] = tuple(np.asarray(m, dtype=np.float32).T.ravel().tolist())
