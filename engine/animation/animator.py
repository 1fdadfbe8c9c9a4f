"""``Animator``: the component on a character's root that decides its pose every update.

Its base is either a named clip (switched with a crossfade) or a 1D blend space driven by the ``speed``
parameter (idle ↔ walk ↔ run); masked layers (an upper body playing jab or wave) blend over it. Events of
the layers' clips reach ``listeners`` and are kept in ``fired``. The character's own lab playback is
switched off while an Animator is attached.
"""

from __future__ import annotations

from collections.abc import Callable

from engine.animation.blend import Crossfade
from engine.animation.blend_space import BlendPoint, BlendSpace1D
from engine.animation.clip import AnimationClip
from engine.animation.layers import Event, Layer, joint_mask
from engine.animation.playback import Playback
from engine.animation.pose import Pose
from engine.errors import EngineError
from engine.scene.component import Component


class Animator(Component):
    """Clips by name, a locomotion blend space, layers and events for one :class:`SkinnedGameObject`."""

    def __init__(self, clips: dict[str, AnimationClip]):
        self.clips = dict(clips)
        self.parameters: dict[str, float] = {"speed": 0.0}
        self.locomotion: BlendSpace1D | None = None
        self.state: str | None = None  # the base clip's name, or None for the blend space
        self.playback: Playback | None = None
        self.fade: Crossfade | None = None
        self.layers: list[Layer] = []
        self.listeners: list[Callable[[str], None]] = []
        self.fired: list[tuple[float, str]] = []
        self.time = 0.0

    def clip(self, name: str) -> AnimationClip:
        if name not in self.clips:
            raise EngineError(f"no clip {name!r}; the animator has {', '.join(self.clips)}")
        return self.clips[name]

    def on_attach(self, owner) -> None:
        owner.playback_enabled = False

    def on_detach(self) -> None:
        if self.owner is not None:
            self.owner.playback_enabled = True

    # -- configuration ---------------------------------------------------------------------------
    def set_locomotion(self, points: list[tuple[str, float]]) -> BlendSpace1D:
        """A blend space of named clips at parameter values (e.g. ``[("idle", 0), ("walk", 75), ("run", 190)]``)."""
        self.locomotion = BlendSpace1D([BlendPoint(name, self.clip(name), value) for name, value in points])
        self.state = None
        return self.locomotion

    def add_layer(self, name: str, top_joint: str, ramp: int = 1, fade: float = 0.2) -> Layer:
        """A layer over ``top_joint`` and everything below it (``ramp`` joints above it blend halfway)."""
        layer = Layer(name, joint_mask(self.owner.skeleton, top_joint, ramp), fade)
        self.layers.append(layer)
        return layer

    def add_event(self, layer: str, clip: str, at: float, name: str) -> None:
        self.layer(layer).events.setdefault(self.clip(clip).name, []).append(Event(at, name))

    def layer(self, name: str) -> Layer:
        return next(layer for layer in self.layers if layer.name == name)

    # -- control ---------------------------------------------------------------------------------
    def play(self, name: str | None, fade: float = 0.25) -> None:
        """Play clip ``name`` looping as the base (None: back to the blend space), crossfading ``fade`` s."""
        if name == self.state and (name is not None or self.locomotion is not None):
            return
        if name is not None:
            clip = self.clip(name)
        old = self._base_sampler()
        self.state = name
        self.playback = Playback(clip.num_frames, clip.fps) if name is not None else None
        if fade > 0 and old is not None:
            self.fade = Crossfade(*old, fade, Pose.like(self.owner.pose))

    def trigger(self, layer: str, clip: str) -> None:
        """Play ``clip`` once on ``layer`` (ignored while the layer is still playing)."""
        self.layer(layer).play(self.clip(clip))

    def _base_sampler(self) -> tuple[AnimationClip, Playback] | None:
        """The base clip and its playback, to keep playing while it fades out (the blend space: its walk)."""
        if self.state is not None and self.playback is not None:
            return self.clips[self.state], self.playback
        if self.locomotion is not None:
            a, b, t = self.locomotion.neighbours(self.parameters["speed"])
            point = self.locomotion.points[b if t >= 0.5 else a]
            playback = Playback(point.clip.num_frames, point.clip.fps)
            playback.seek_time(self.locomotion.phase * point.duration)
            return point.clip, playback
        return None

    def emit(self, name: str) -> None:
        self.fired.append((self.time, name))
        for listener in self.listeners:
            listener(name)

    # -- every update ----------------------------------------------------------------------------
    def update(self, dt: float) -> None:
        self.time += dt
        pose = self.owner.pose
        speed = self.parameters["speed"]
        if self.state is not None:
            self.playback.advance(dt)
            pose.sample(self.clips[self.state], self.playback.frame_position)
        elif self.locomotion is not None:
            self.locomotion.advance(dt, speed)
            self.locomotion.sample(pose, speed)
        if self.fade is not None:
            self.fade.advance(dt)
            self.fade.pose.sample(self.fade.clip, self.fade.playback.frame_position)
            pose.blend_from(self.fade.pose, self.fade.weight)
            if self.fade.done:
                self.fade = None
        for layer in self.layers:
            layer.advance(dt, self.emit)
            layer.apply(pose)
        pose.dirty = True
        self.owner._invalidate_attachments()
