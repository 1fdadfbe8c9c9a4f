"""Playback of a clip: a clock in seconds, frame-rate independent, or the lab's one-frame-per-update mode.

A playback may be *bound* to a row of a :class:`~engine.animation.playback_batch.PlaybackBatch`: its time, speed,
loop and pause then live in the batch's arrays (a crowd advances thousands in one numpy step), and reading or
setting them on the object reads or sets that row, so nothing that holds the object sees a difference.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from engine.animation.playback_batch import PlaybackBatch

MODES = ("interpolated", "lab")


class Playback:
    """Where a clip is: ``time`` in seconds; ``frame_position`` the fractional frame to sample.

    ``mode="interpolated"`` advances by ``dt * speed`` and samples between frames;
    ``mode="lab"`` advances exactly one whole frame per update whatever ``dt`` is, as the lab's code did.
    """

    def __init__(self, num_frames: int, fps: float, time: float = 0.0, speed: float = 1.0, loop: bool = True,
                 playing: bool = True, mode: str = "interpolated"):
        if mode not in MODES:
            raise ValueError(f"unknown playback mode {mode!r}; expected 'interpolated' or 'lab'")
        self.num_frames, self.fps = num_frames, fps
        self.time, self.speed, self.loop, self.playing, self.mode = time, speed, loop, playing, mode

    def __repr__(self) -> str:
        return (f"Playback(num_frames={self.num_frames}, fps={self.fps}, time={self.time}, speed={self.speed}, "
                f"loop={self.loop}, playing={self.playing}, mode={self.mode!r})")

    # -- a row of a batch ---------------------------------------------------------------------------
    bound = False

    def bind(self, batch: PlaybackBatch, row: int) -> None:
        """Keep time, speed, loop and pause in ``batch``'s row ``row`` (the values carry over). The object becomes a
        :class:`BoundPlayback`, whose fields read and write the row (an unbound playback keeps plain attributes, as
        fast as ever)."""
        self.unbind()
        batch.time[row], batch.speed[row], batch.loop[row], batch.playing[row] = \
            self.time, self.speed, self.loop, self.playing
        batch.fps[row], batch.frames[row] = self.fps, self.num_frames
        for name in ("time", "speed", "loop", "playing"):  # (the row has them now)
            del self.__dict__[name]
        self._batch, self._row = batch, row
        self.__class__ = BoundPlayback

    def unbind(self) -> None:
        """Keep the fields on the object again, as the batch's row has them (nothing if it is not bound)."""

    # -- the clock ----------------------------------------------------------------------------------
    @property
    def duration(self) -> float:
        return self.num_frames / self.fps

    @property
    def frame_position(self) -> float:
        """The fractional frame at the current time (whole frames in lab mode)."""
        position = self.time * self.fps
        return float(round(position)) % self.num_frames if self.mode == "lab" else position

    @property
    def frame(self) -> int:
        """The whole frame being shown (0 is the file's first frame)."""
        return int(self.frame_position + 1e-9) % self.num_frames

    def advance(self, dt: float) -> None:
        """Move by ``dt`` seconds (lab mode: one frame). :meth:`PlaybackBatch.advance` is the same step for many."""
        if not self.playing:
            return
        if self.mode == "lab":
            self.seek_frame(self.frame + (1 if self.speed >= 0 else -1))
            return
        self.time += dt * self.speed
        self._wrap()

    def _wrap(self) -> None:
        if self.loop:
            self.time %= self.duration
        else:
            self.time = min(max(self.time, 0.0), (self.num_frames - 1) / self.fps)

    def seek_time(self, seconds: float) -> None:
        self.time = seconds
        self._wrap()

    def seek_frame(self, frame: int) -> None:
        if self.loop:
            frame %= self.num_frames
        self.time = min(max(frame, 0), self.num_frames - 1) / self.fps
        self._wrap()

    def step(self, frames: int = 1) -> None:
        """Move by whole frames (used when paused)."""
        self.seek_frame(self.frame + frames)

    def toggle(self) -> None:
        self.playing = not self.playing


def _row_field(name: str, kind: type) -> property:
    """A bound playback's field: its batch's array ``name`` at its row (read back as ``kind``)."""

    def get(self):
        return kind(getattr(self._batch, name)[self._row])

    def set_(self, value) -> None:
        getattr(self._batch, name)[self._row] = value

    return property(get, set_)


class BoundPlayback(Playback):
    """A :class:`Playback` bound to a row of a :class:`~engine.animation.playback_batch.PlaybackBatch`."""

    bound = True
    time = _row_field("time", float)
    speed = _row_field("speed", float)
    loop = _row_field("loop", bool)
    playing = _row_field("playing", bool)

    @property
    def mode(self) -> str:
        return self.__dict__["mode"]

    @mode.setter
    def mode(self, value: str) -> None:
        if value not in MODES:
            raise ValueError(f"unknown playback mode {value!r}; expected 'interpolated' or 'lab'")
        self.__dict__["mode"] = value
        self._batch.changed(self._row)  # the batch advances interpolated playbacks only

    def unbind(self) -> None:
        values = self.time, self.speed, self.loop, self.playing
        self.__class__ = Playback
        del self._batch, self._row
        self.time, self.speed, self.loop, self.playing = values
