"""The lab's ``w_ji`` made visible: one joint's skin weights as a heat map on the mesh (blue 0 … red 1).

:func:`joint_weights` is each GPU vertex's weight for a joint; :func:`gradient_texture` a 256×1 texture of the
colours. A renderer showing the map writes the weight into each vertex's texture coordinate and draws every
material with the gradient (``MeshRenderer.heat``).
"""

from __future__ import annotations

import ctypes

import numpy as np
from pyglet import gl

STOPS = np.array([[0.05, 0.1, 0.6], [0.0, 0.6, 1.0], [0.1, 0.85, 0.3], [1.0, 0.9, 0.1], [0.95, 0.1, 0.05]])


def joint_weights(data, joint: int) -> np.ndarray:
    """(G,) float32: each GPU vertex's weight for ``joint`` (0 where the joint does not move it)."""
    return np.where(data.joints == joint, data.weights, 0.0).sum(axis=1).astype(np.float32)


def gradient_colours(size: int = 256) -> np.ndarray:
    """(size, 3) float colours from no weight (blue) to a full one (red), through cyan, green and yellow."""
    x = np.linspace(0.0, len(STOPS) - 1, size)
    low = np.minimum(np.floor(x).astype(int), len(STOPS) - 2)
    t = (x - low)[:, None]
    return STOPS[low] * (1 - t) + STOPS[low + 1] * t


def gradient_texture() -> int:
    """The gradient as a GL texture (needs a current context); its name."""
    pixels = np.concatenate([(gradient_colours() * 255).astype(np.uint8), np.full((256, 1), 255, np.uint8)], axis=1)
    name = gl.GLuint()
    gl.glGenTextures(1, ctypes.byref(name))
    gl.glBindTexture(gl.GL_TEXTURE_2D, name)
    gl.glTexImage2D(gl.GL_TEXTURE_2D, 0, gl.GL_RGBA8, 256, 1, 0, gl.GL_RGBA, gl.GL_UNSIGNED_BYTE,
                    np.ascontiguousarray(pixels).ctypes.data_as(ctypes.c_void_p))
    for parameter, value in ((gl.GL_TEXTURE_MIN_FILTER, gl.GL_LINEAR), (gl.GL_TEXTURE_MAG_FILTER, gl.GL_LINEAR),
                             (gl.GL_TEXTURE_WRAP_S, gl.GL_CLAMP_TO_EDGE), (gl.GL_TEXTURE_WRAP_T, gl.GL_CLAMP_TO_EDGE)):
        gl.glTexParameteri(gl.GL_TEXTURE_2D, parameter, value)
    return name.value
