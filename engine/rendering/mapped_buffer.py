"""``MappedStorage``: float32 arrays that live in a persistently mapped GL buffer, so skinning writes straight
into what the GPU draws (a crowd's vertices) or reads (its palettes, as a texture buffer) and no upload copies them.

A buffer made with ``glBufferStorage`` (``GL_ARB_buffer_storage``, core in OpenGL 4.4) can stay mapped while it is
drawn; with ``GL_MAP_COHERENT_BIT`` the GPU sees every write without a flush. Its memory is wrapped as a numpy array,
which a :class:`~engine.skinning.crowd.Crowd` takes as its vertex or palette array (it asks its storage for one).
Writing while the GPU still reads the last frame would tear it, so :meth:`wait` (the crowd calls it before it skins,
or before it poses for its palettes) waits on the fence :meth:`fence` placed after the last draw. Where the driver
has no ``glBufferStorage``, :attr:`mapped` is False, the arrays are ordinary ones and :meth:`upload` writes them with
one ``glBufferSubData``.
"""

from __future__ import annotations

import ctypes

import numpy as np
from pyglet import gl

from engine.rendering.gl_utils import BufferUpload, check_gl

# read as well as write: the CPU reads these arrays back (the pose kernel its skin rows, for the normal rows; the
# palette blend a gpu crowd's palettes; a member's own renderer), which a write-only mapping leaves undefined
FLAGS = gl.GL_MAP_READ_BIT | gl.GL_MAP_WRITE_BIT | gl.GL_MAP_PERSISTENT_BIT | gl.GL_MAP_COHERENT_BIT


def buffer_storage_available() -> bool:
    """Whether this context can map a buffer persistently."""
    return gl.gl_info.have_version(4, 4) or gl.gl_info.have_extension("GL_ARB_buffer_storage")


def crowd_storage(current, mapped: bool | None, use) -> MappedStorage:
    """``current`` (a crowd's storage) if it is already a :class:`MappedStorage` as ``mapped`` asks (None: either),
    so that a second renderer of one crowd shares its buffer; else a new one, handed to the crowd with ``use``."""
    if isinstance(current, MappedStorage) and current.array is not None and mapped in (None, current.mapped):
        return current
    storage = MappedStorage(mapped)
    use(storage)
    return storage


class MappedStorage:
    """Makes float32 arrays for a crowd, each the memory of one GL buffer (:attr:`name`)."""

    def __init__(self, mapped: bool | None = None):
        self.mapped = buffer_storage_available() if mapped is None else mapped
        self.name = 0
        self.array: np.ndarray | None = None
        self._retired: list[int] = []
        self._sync = None
        self._upload: BufferUpload | None = None

    def allocate(self, shape: tuple[int, ...]) -> np.ndarray:
        """A zeroed float32 array of ``shape`` in a new buffer (the previous buffer is deleted at the next
        :meth:`wait`, once the crowd has copied its members out of it)."""
        if self.name:
            self._retired.append(self.name)
        nbytes = max(int(np.prod(shape)) * 4, 4)
        name = gl.GLuint()
        gl.glGenBuffers(1, ctypes.byref(name))
        self.name = name.value
        gl.glBindBuffer(gl.GL_ARRAY_BUFFER, self.name)
        if self.mapped:
            gl.glBufferStorage(gl.GL_ARRAY_BUFFER, nbytes, None, FLAGS)
            pointer = gl.glMapBufferRange(gl.GL_ARRAY_BUFFER, 0, nbytes, FLAGS)
            if not pointer:
                raise RuntimeError("glMapBufferRange returned no memory for a persistent buffer")
            memory = (ctypes.c_float * (nbytes // 4)).from_address(pointer)
            self.array = np.frombuffer(memory, np.float32)[: int(np.prod(shape))].reshape(shape)
            self.array[...] = 0.0
        else:
            self.array = np.zeros(shape, np.float32)
            gl.glBufferData(gl.GL_ARRAY_BUFFER, nbytes, None, gl.GL_STREAM_DRAW)
            self._upload = BufferUpload(gl.GL_ARRAY_BUFFER, self.name)
        gl.glBindBuffer(gl.GL_ARRAY_BUFFER, 0)
        check_gl("MappedStorage allocate")
        return self.array

    def wait(self) -> None:
        """Block until the GPU has finished the draw that read the arrays (call before writing them)."""
        if self._sync is not None:
            gl.glClientWaitSync(self._sync, gl.GL_SYNC_FLUSH_COMMANDS_BIT, 1_000_000_000)
            gl.glDeleteSync(self._sync)
            self._sync = None
        for name in self._retired:
            gl.glDeleteBuffers(1, ctypes.byref(gl.GLuint(name)))
        self._retired.clear()

    def release(self) -> None:
        """Delete the buffers (the arrays made from them must not be used after)."""
        self.wait()
        if self.name:
            gl.glDeleteBuffers(1, ctypes.byref(gl.GLuint(self.name)))
        self.name, self.array = 0, None

    def upload(self) -> None:
        """Nothing when mapped (the GPU reads the writes); otherwise the whole array in one call."""
        if not self.mapped and self.array is not None:
            self._upload(self.array)

    def fence(self) -> None:
        """Mark the end of the commands that read the arrays (after the draw)."""
        if self.mapped:
            if self._sync is not None:  # (a second renderer's draw: the newer fence comes after both)
                gl.glDeleteSync(self._sync)
            self._sync = gl.glFenceSync(gl.GL_SYNC_GPU_COMMANDS_COMPLETE, 0)
