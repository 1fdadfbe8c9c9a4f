"""An offscreen framebuffer (RGBA8 + 24-bit depth) to render at any size and read the pixels back."""

from __future__ import annotations

import ctypes

import numpy as np
from pyglet import gl


class Offscreen:
    def __init__(self, width: int, height: int):
        self.width, self.height = width, height
        self.fbo = gl.GLuint()
        gl.glGenFramebuffers(1, ctypes.byref(self.fbo))
        gl.glBindFramebuffer(gl.GL_FRAMEBUFFER, self.fbo)
        self.buffers = (gl.GLuint * 2)()
        gl.glGenRenderbuffers(2, self.buffers)
        for name, fmt, attach in ((self.buffers[0], gl.GL_RGBA8, gl.GL_COLOR_ATTACHMENT0),
                                  (self.buffers[1], gl.GL_DEPTH_COMPONENT24, gl.GL_DEPTH_ATTACHMENT)):
            gl.glBindRenderbuffer(gl.GL_RENDERBUFFER, name)
            gl.glRenderbufferStorage(gl.GL_RENDERBUFFER, fmt, width, height)
            gl.glFramebufferRenderbuffer(gl.GL_FRAMEBUFFER, attach, gl.GL_RENDERBUFFER, name)
        status = gl.glCheckFramebufferStatus(gl.GL_FRAMEBUFFER)
        if status != gl.GL_FRAMEBUFFER_COMPLETE:
            raise RuntimeError(f"offscreen framebuffer incomplete (0x{status:04x})")
        gl.glBindFramebuffer(gl.GL_FRAMEBUFFER, 0)

    def bind(self) -> None:
        gl.glBindFramebuffer(gl.GL_FRAMEBUFFER, self.fbo)
        gl.glViewport(0, 0, self.width, self.height)

    def read(self) -> np.ndarray:
        """(H, W, 3) uint8, top row first."""
        gl.glBindFramebuffer(gl.GL_FRAMEBUFFER, self.fbo)
        data = (ctypes.c_ubyte * (self.width * self.height * 4))()
        gl.glPixelStorei(gl.GL_PACK_ALIGNMENT, 1)
        gl.glReadPixels(0, 0, self.width, self.height, gl.GL_RGBA, gl.GL_UNSIGNED_BYTE, data)
        image = np.frombuffer(data, np.uint8).reshape(self.height, self.width, 4)[::-1, :, :3]
        return image.copy()
