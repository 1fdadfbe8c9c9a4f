"""What the GPU path's vertex shader computes, read back: ``shaders/mesh_gpu.vert`` run with transform feedback.

The tests hold the gpu path to the CPU paths with it, vertex by vertex (pixels only show that the two look alike).
"""

from __future__ import annotations

import ctypes

import numpy as np
from pyglet import gl
from pyglet.graphics.shader import Shader

from engine.rendering.gl_utils import SHADERS
from engine.rendering.gpu_mesh_renderer import GpuMeshRenderer

CAPTURED = (b"v_world", b"v_normal")


def _feedback_program() -> int:
    """``mesh_gpu.vert`` alone, linked to capture its world position and normal per vertex."""
    shader = Shader((SHADERS / "mesh_gpu.vert").read_text(), "vertex")
    program = gl.glCreateProgram()
    gl.glAttachShader(program, shader.id)
    names = (ctypes.c_char_p * len(CAPTURED))(*CAPTURED)
    gl.glTransformFeedbackVaryings(program, len(CAPTURED), ctypes.cast(names, ctypes.POINTER(ctypes.POINTER(gl.GLchar))),
                                   gl.GL_INTERLEAVED_ATTRIBS)
    gl.glLinkProgram(program)
    status = gl.GLint()
    gl.glGetProgramiv(program, gl.GL_LINK_STATUS, ctypes.byref(status))
    if not status.value:
        log = ctypes.create_string_buffer(4096)
        gl.glGetProgramInfoLog(program, 4096, None, log)
        raise RuntimeError(f"the read-back program did not link: {log.value.decode(errors='replace')}")
    gl.glDeleteShader(shader.id)
    return program


def read_back(renderer: GpuMeshRenderer) -> np.ndarray:
    """(G,6) float32: every GPU vertex's skinned position and normal as the vertex shader has them for the renderer's
    character now (its palette and morph weights uploaded as for a draw)."""
    count = renderer.character.data.vertex_count
    program = _feedback_program()
    gl.glUseProgram(program)
    renderer.locate(program)
    try:
        renderer.upload_palette()
        out = gl.GLuint()
        gl.glGenBuffers(1, ctypes.byref(out))
        gl.glBindBuffer(gl.GL_TRANSFORM_FEEDBACK_BUFFER, out)
        gl.glBufferData(gl.GL_TRANSFORM_FEEDBACK_BUFFER, count * 24, None, gl.GL_STATIC_READ)
        gl.glBindBufferBase(gl.GL_TRANSFORM_FEEDBACK_BUFFER, 0, out)
        gl.glBindVertexArray(renderer.vao)
        gl.glEnable(gl.GL_RASTERIZER_DISCARD)
        gl.glBeginTransformFeedback(gl.GL_POINTS)
        gl.glDrawArrays(gl.GL_POINTS, 0, count)
        gl.glEndTransformFeedback()
        gl.glDisable(gl.GL_RASTERIZER_DISCARD)
        gl.glBindVertexArray(0)
        result = np.zeros((count, 6), np.float32)
        gl.glGetBufferSubData(gl.GL_TRANSFORM_FEEDBACK_BUFFER, 0, result.nbytes, result.ctypes.data_as(ctypes.c_void_p))
        gl.glDeleteBuffers(1, ctypes.byref(out))
    finally:
        renderer.program.use()
        renderer.locate(renderer.program.id)
        gl.glDeleteProgram(program)
    return result
