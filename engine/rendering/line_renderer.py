"""Coloured lines and points: the skeleton (joint to parent), the ground grid."""

from __future__ import annotations

import numpy as np
from pyglet import gl

from engine.rendering.gl_utils import attribute, buffer, check_gl, load_program, update_buffer, upload_matrix, vertex_array


class LineRenderer:
    """A fixed-capacity buffer of (position, colour) vertices drawn as lines and/or points."""

    def __init__(self, capacity: int):
        self.program = load_program("lines")
        self.capacity = capacity
        self.vao = vertex_array()
        gl.glBindVertexArray(self.vao)
        self.vbo = buffer(gl.GL_ARRAY_BUFFER, np.zeros((capacity, 6), np.float32))
        attribute(0, 3, 24, 0)
        attribute(1, 3, 24, 12)
        gl.glBindVertexArray(0)
        self.count = 0

    def set(self, points: np.ndarray, colours: np.ndarray) -> None:
        data = np.hstack([points.reshape(-1, 3), colours.reshape(-1, 3)]).astype(np.float32)[: self.capacity]
        update_buffer(gl.GL_ARRAY_BUFFER, self.vbo, data)
        self.count = len(data)

    def draw(self, view_projection: np.ndarray, mode: int = gl.GL_LINES, point_size: float = 1.0,
             first: int = 0, count: int | None = None) -> None:
        p = self.program
        p.use()
        upload_matrix(p, "view_projection", view_projection)
        p["point_size"] = float(point_size)
        gl.glBindVertexArray(self.vao)
        gl.glDrawArrays(mode, first, self.count if count is None else count)
        gl.glBindVertexArray(0)
        p.stop()
        check_gl("LineRenderer draw")


def grid(half: float = 200.0, step: float = 20.0, colour=(0.42, 0.42, 0.42)) -> tuple[np.ndarray, np.ndarray]:
    ticks = np.arange(-half, half + step / 2, step)
    a = np.array([[[t, 0, -half], [t, 0, half]] for t in ticks] + [[[-half, 0, t], [half, 0, t]] for t in ticks])
    return a.reshape(-1, 3), np.tile(colour, (len(a) * 2, 1))

