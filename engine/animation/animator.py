"""``Animator``: the one player of clips of a character, a component on its root that decides its pose.

As three.js's ``AnimationMixer`` is for a mesh, it owns everything that plays: the base is either a clip
(switched with a crossfade; the viewer steps, seeks, pauses and speeds it through :attr:`playback`) or a 1D
blend space driven by the ``speed`` parameter (idle ↔ walk ↔ run); masked layers (an upper body playing jab
or wave) blend over it. Events of the layers' clips reach ``listeners`` and are kept in ``fired``.
:meth:`SkinnedGameObject.load <engine.skinning.skinned_game_object.SkinnedGameObject.load>` gives every
character one, playing its first clip; the character itself only holds its joints and pose.
"""

from __future__ import annotations

import weakref
from collections.abc import Callable, MutableMapping

from engine.animation.blend import Crossfade
from engine.animation.blend_space import BlendPoint, BlendSpace1D
from engine.animation.clip import AnimationClip
from engine.animation.layers import Event, Layer, joint_mask, playing_changed
from engine.animation.playback import Playback
from engine.animation.playback_batch import PlaybackBatch
from engine.animation.pose import Pose
from engine.errors import EngineError
from engine.scene.component import ENABLED, Component
from engine.scene.told import told_property


def unique_name(name: str, taken) -> str:
    """``name``, or ``name_2``, ``name_3``… if it is taken: two files may share a stem."""
    out, k = name, 1
    while out in taken:
        k += 1
        out = f"{name}_{k}"
    return out


def unique_names(clips: list[AnimationClip]) -> dict[str, AnimationClip]:
    """Clips by their names, a repeated name made unique."""
    out: dict[str, AnimationClip] = {}
    for clip in clips:
        out[unique_name(clip.name, out)] = clip
    return out


class Parameters(MutableMapping):
    """An Animator's parameters by name (``speed``, cm/s, drives its blend space). While an animation batch holds
    the Animator, ``speed`` is kept in the batch's row, where a system writes all of them at once."""

    def __init__(self, values: dict[str, float]):
        self._values = dict(values)
        self._kept: tuple | None = None  # (array, row) that holds the speed, or None

    def __getitem__(self, name: str) -> float:
        kept = self._kept
        if kept is not None and name == "speed":
            return float(kept[0][kept[1]])
        return self._values[name]

    def __setitem__(self, name: str, value: float) -> None:
        kept = self._kept
        if kept is not None and name == "speed":
            kept[0][kept[1]] = value
        else:
            self._values[name] = value

    def __delitem__(self, name: str) -> None:
        if name == "speed":
            raise KeyError("an Animator's speed cannot be removed (set it to 0)")
        del self._values[name]

    def __iter__(self):
        return iter(self._values)

    def __len__(self) -> int:
        return len(self._values)

    def __repr__(self) -> str:
        return repr(dict(self.items()))

    @property
    def kept(self) -> tuple | None:
        """(array, row) where the speed is kept, or None."""
        return self._kept

    def keep_speed_in(self, array, row: int) -> None:
        """Keep the speed in ``array[row]`` (a batch's), from now on."""
        speed = self["speed"]
        self._kept = (array, row)
        array[row] = speed

    def keep_speed_here(self) -> None:
        """The speed back in this object, as the batch's row has it."""
        if self._kept is not None:
            self._values["speed"], self._kept = self["speed"], None


def _counted(name: str, doc: str) -> property:
    """What an Animator plays (its clip, blend space, crossfade, batch or listener): setting it is told
    (:func:`~engine.animation.layers.playing_changed`)."""
    return told_property(name, doc, playing_changed)


class Animator(Component):
    """Clips by name, a locomotion blend space, layers and events for one :class:`SkinnedGameObject`.

    ``clips``: a dict of names to clips, or a list (named by their own names), in the order ``set_clip`` counts
    them."""

    state = _counted("state", "The base clip's name, or None for the blend space.")
    locomotion = _counted("locomotion", "The locomotion blend space, or None.")
    fade = _counted("fade", "The crossfade from what played before, while it lasts.")
    on_change = _counted("on_change", "Told when what plays changes (a Crowd listens), or None.")
    _batch = _counted("playback_batch", "Where the clock and playback live while a Crowd advances them, or None.")

    def __init__(self, clips: dict[str, AnimationClip] | list[AnimationClip]):
        self.clips = dict(clips) if isinstance(clips, dict) else unique_names(clips)
        self.parameters = Parameters({"speed": 0.0})
        self.locomotion: BlendSpace1D | None = None
        self.state: str | None = None  # the base clip's name, or None for the blend space
        self.playback: Playback | None = None
        self.fade: Crossfade | None = None
        self.layers: list[Layer] = []
        self.listeners: list[Callable[[str], None]] = []
        self.fired: list[tuple[float, str]] = []
        self._time = 0.0
        self._kept_time: tuple | None = None  # (array, row) where the animation batch keeps the clock, or None
        self._batch: PlaybackBatch | None = None  # where the clock and playback live while a Crowd advances them
        self._row = -1
        self.on_change: Callable[[], None] | None = None  # told when what plays changes (a Crowd listens)
        self._enabled = True
        self.batched = False  # a Crowd samples this character with the others (engine/skinning/crowd.py)
        self.deferred: tuple | None = None  # what the Crowd is to sample this frame, left to it by update()

    # -- the clock, kept here or in a batch's row --------------------------------------------------
    @property
    def time(self) -> float:
        """Seconds this Animator has been updated for (the time of the events it fires)."""
        if self._batch is not None:
            return float(self._batch.clock[self._row])
        kept = self._kept_time
        return self._time if kept is None else float(kept[0][kept[1]])

    @time.setter
    def time(self, value: float) -> None:
        if self._batch is not None:
            self._batch.clock[self._row] = value
        elif self._kept_time is not None:
            self._kept_time[0][self._kept_time[1]] = value
        else:
            self._time = value

    def keep_time_in(self, array, row: int) -> None:
        """Keep the clock in ``array[row]`` (the animation batch's, while it steps this Animator's blend space)."""
        time = self.time
        self._kept_time = (array, row)
        array[row] = time

    def keep_time_here(self) -> None:
        """The clock back in this object, as the batch's row has it."""
        if self._kept_time is not None:
            self._time, self._kept_time = float(self._kept_time[0][self._kept_time[1]]), None

    def _enabled_set(self) -> None:
        ENABLED[0] += 1
        playing_changed(self)
        self._changed()

    enabled = told_property("enabled", "Whether it updates (counted in ENABLED; what it plays changed).",
                            _enabled_set)

    def bind(self, batch: PlaybackBatch, row: int) -> None:
        """Keep the clock and the base clip's playback in ``batch``'s row ``row``: a Crowd advances them with the
        others', in one step (:meth:`PlaybackBatch.advance`), while nothing but the clip plays."""
        time = self.time
        self.unbind()
        self.playback.bind(batch, row)
        batch.clock[row] = time
        self._batch, self._row = batch, row

    def unbind(self) -> None:
        """The clock and playback back on this object, as the batch's row has them."""
        if self._batch is None:
            return
        time, self._batch, self._row = self.time, None, -1
        self.time = time
        if self.playback is not None:
            self.playback.unbind()

    def _changed(self) -> None:
        """What plays is about to change: leave the batch (a Crowd takes it back once only a clip plays)."""
        self.unbind()
        if self.on_change is not None:
            self.on_change()

    def clip(self, name: str) -> AnimationClip:
        if name not in self.clips:
            raise EngineError(f"no clip {name!r}; the animator has {', '.join(self.clips)}")
        return self.clips[name]

    @property
    def names(self) -> list[str]:
        return list(self.clips)

    @property
    def clip_index(self) -> int:
        """The base clip's place in :attr:`clips` (0 while the blend space plays)."""
        return self.names.index(self.state) if self.state in self.clips else 0

    @property
    def current(self) -> AnimationClip | None:
        """The base clip playing (None while the blend space plays)."""
        return self.clips.get(self.state) if self.state is not None else None

    def add_clip(self, clip: AnimationClip) -> str:
        """One more clip (a retargeted or edited one beside the character's own); returns the name it goes by."""
        name = unique_name(clip.name, self.clips)
        self.clips[name] = clip
        return name

    def set_clips(self, clips: dict[str, AnimationClip]) -> None:
        """Another set of named clips (nothing plays until :meth:`play` or :meth:`set_locomotion`)."""
        self._changed()
        self.clips, self.state, self.playback, self.fade = dict(clips), None, None, None

    # -- configuration ---------------------------------------------------------------------------
    def set_locomotion(self, points: list[tuple[str, float]]) -> BlendSpace1D:
        """A blend space of named clips at parameter values (e.g. ``[("idle", 0), ("walk", 75), ("run", 190)]``)."""
        self._changed()
        self.locomotion = BlendSpace1D([BlendPoint(name, self.clip(name), value) for name, value in points])
        self.state = None
        return self.locomotion

    def add_layer(self, name: str, top_joint: str, ramp: int = 1, fade: float = 0.2) -> Layer:
        """A layer over ``top_joint`` and everything below it (``ramp`` joints above it blend halfway)."""
        self._changed()
        layer = Layer(name, joint_mask(self.owner.skeleton, top_joint, ramp), fade)
        layer._animator = weakref.ref(self)  # (its clip's changes told to this Animator's batch)
        self.layers.append(layer)
        playing_changed(self)
        return layer

    def add_event(self, layer: str, clip: str, at: float, name: str) -> None:
        self.layer(layer).events.setdefault(self.clip(clip).name, []).append(Event(at, name))

    def layer(self, name: str) -> Layer:
        return next(layer for layer in self.layers if layer.name == name)

    def find_layer(self, name: str) -> Layer | None:
        """The layer ``name``, or None if there is none."""
        return next((layer for layer in self.layers if layer.name == name), None)

    # -- control ---------------------------------------------------------------------------------
    def play(self, name: str | None, fade: float = 0.25) -> None:
        """Play clip ``name`` looping as the base (None: back to the blend space), crossfading ``fade`` s. The
        playback's settings (speed, pause, loop, lab mode) carry over to the new clip."""
        if name == self.state and (name is not None or self.locomotion is not None):
            return
        self._changed()
        if name is not None:
            clip = self.clip(name)
        old = self._base_sampler()
        kept = self.playback
        self.state = name
        self.playback = None
        if name is not None:
            self.playback = Playback(clip.num_frames, clip.fps) if kept is None else \
                Playback(clip.num_frames, clip.fps, speed=kept.speed, loop=kept.loop, playing=kept.playing,
                         mode=kept.mode)
        self.fade = Crossfade(*old, fade, Pose.like(self.owner.pose)) if fade > 0 and old is not None else None

    def set_clip(self, index: int | str, fade: float = 0.0) -> None:
        """Play the clip at ``index`` of :attr:`clips` (wrapping), or by name, from its start; with ``fade`` s, crossfade
        from what plays now. Posed at once."""
        name = index if isinstance(index, str) else self.names[index % len(self.clips)]
        if name == self.state:  # from its start again
            self.state = None if self.locomotion is None else self.state
        self.play(name, fade)
        self.apply_pose()

    def seek(self, frame: int | None = None, seconds: float | None = None) -> None:
        """The base clip at a whole frame (0 is the file's first) or a time, posed at once, without a crossfade."""
        if self.playback is None:
            raise EngineError("seek needs a clip playing as the base (set_clip first); the blend space has no frames")
        if frame is not None:
            self.playback.seek_frame(frame)
        elif seconds is not None:
            self.playback.seek_time(seconds)
        self.fade = None
        self.apply_pose()

    def trigger(self, layer: str, clip: str) -> None:
        """Play ``clip`` once on ``layer`` (ignored while the layer is still playing)."""
        self._changed()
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
        """Advance everything that plays by ``dt`` seconds, then pose the character."""
        self.advance(dt)
        if self.batched and self._batchable():
            self.deferred = self._sample_request()  # the Crowd's batch poses it, with the others
        else:
            self.deferred = None
            self.apply_pose()
        self.finish_fade()

    def finish_fade(self) -> None:
        """A crossfade that has run its time is over (after the pose it ended in)."""
        if self.fade is not None and self.fade.done:
            self.fade = None

    def advance(self, dt: float) -> None:
        """Every clock by ``dt`` seconds (the base clip or the blend space, the crossfade, the layers and their
        events), without posing."""
        self.time += dt
        speed = self.parameters["speed"]
        if self.state is not None:
            self.playback.advance(dt)
        elif self.locomotion is not None:
            self.locomotion.advance(dt, speed)
        if self.fade is not None:
            playing = self.playback is None or self.playback.playing
            self.fade.advance(dt * (self.playback.speed if self.playback is not None else 1.0) if playing else 0.0)
        for layer in self.layers:
            layer.advance(dt, self.emit)

    def _batchable(self) -> bool:
        """Whether the pose is a clip (crossfaded or not) alone: what a Crowd's batch samples."""
        fade = self.fade
        return self.state is not None and self.playback is not None and not any(layer.playing for layer in self.layers) \
            and (fade is None or fade.clip is not None)

    def _sample_request(self) -> tuple:
        """(clip, frame position, loop, fade clip or None, its frame position, its loop, the fade's weight) now."""
        fade = self.fade
        base = (self.clips[self.state], self.playback.frame_position, self.playback.loop)
        if fade is None:
            return (*base, None, 0.0, True, 1.0)
        return (*base, fade.clip, fade.playback.frame_position, fade.playback.loop, fade.weight)

    def pose_steps(self, clip_index: dict[int, int]) -> tuple | None:
        """What :meth:`apply_pose` samples now, as numbers for the animation system's batch (clips by their index in
        ``clip_index``, keyed by ``id``): ``(base, second, fade, layers)`` with ``base`` (clip, frame position,
        loop) or None, ``second`` (clip, frame position, weight kept of the base) or None (a blend space's second
        point), ``fade`` (clip, frame position, loop, weight) or None, and ``layers`` [(clip, frame, mask × weight)].
        None where a clip is not one of ``clip_index``'s (then :meth:`apply_pose` poses it)."""
        def index(clip) -> int:
            return clip_index.get(id(clip), -1)
        base = second = fade = None
        speed = self.parameters["speed"]
        if self.state is not None:
            base = (index(self.clips[self.state]), self.playback.frame_position, self.playback.loop)
        elif self.locomotion is not None:
            a, b, t = self.locomotion.neighbours(speed)
            first, phase = self.locomotion.points[a].clip, self.locomotion.phase
            base = (index(first), phase * first.num_frames, True)
            if t > 0:
                other = self.locomotion.points[b].clip
                second = (index(other), phase * other.num_frames, 1.0 - t)
        if self.fade is not None:
            fade = (index(self.fade.clip), self.fade.playback.frame_position, self.fade.playback.loop, self.fade.weight)
        layers = []
        for layer in self.layers:
            weight = layer.weight
            if layer.clip is None or weight <= 0:
                continue
            frame = min(layer.time * layer.clip.fps, layer.clip.num_frames - 1)
            layers.append((index(layer.clip), frame, layer.mask * weight))
        clips = [x[0] for x in (base, second, fade) if x is not None] + [x[0] for x in layers]
        return None if any(c < 0 for c in clips) else (base, second, fade, layers)

    def apply_pose(self) -> None:
        """Pose the character where everything stands now (no time passes): the base, its crossfade, the layers."""
        self._changed()
        pose = self.owner.pose
        if self.state is not None:
            pose.sample(self.clips[self.state], self.playback.frame_position, self.playback.loop)
        elif self.locomotion is not None:
            self.locomotion.sample(pose, self.parameters["speed"])
        if self.fade is not None:
            loop = self.fade.playback.loop
            self.fade.pose.sample(self.fade.clip, self.fade.playback.frame_position, loop)
            pose.blend_from(self.fade.pose, self.fade.weight)
        for layer in self.layers:
            layer.apply(pose)
        pose.dirty = True
        self.owner._invalidate_attachments()

    def apply_morphs(self) -> None:
        """The morph target weights alone where everything stands now (what :meth:`apply_pose` sets with the joints;
        the animation system's batch poses the joints): the base clip's tracks, its crossfade, the layers'."""
        pose = self.owner.pose
        if not len(pose.morph_weights):
            return
        if self.state is not None:
            self.clips[self.state].sample_morphs(self.playback.frame_position, self.playback.loop, pose.morph_weights)
        if self.fade is not None:
            faded = self.fade.pose
            self.fade.clip.sample_morphs(self.fade.playback.frame_position, self.fade.playback.loop, faded.morph_weights)
            pose.blend_morphs_from(faded, self.fade.weight)
        for layer in self.layers:
            layer.apply_morphs(pose)
