"""Playback of a clip: a clock in seconds, frame-rate independent, or the lab's one-frame-per-update mode."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class Playback:
    """Where a clip is: ``time`` in seconds; ``frame_position`` the fractional frame to sample.

    ``mode="interpolated"`` advances by ``dt * speed`` and samples between frames;
    ``mode="lab"`` advances exactly one whole frame per update whatever ``dt`` is, as the lab's code did.
    """

    num_frames: int
    fps: float
    time: float = 0.0
    speed: float = 1.0
    loop: bool = True
    playing: bool = True
    mode: str = "interpolated"

    def __post_init__(self) -> None:
        if self.mode not in ("interpolated", "lab"):
            raise ValueError(f"unknown playback mode {self.mode!r}; expected 'interpolated' or 'lab'")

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
