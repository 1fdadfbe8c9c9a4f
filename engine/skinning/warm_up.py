"""The skinning kernels a key may ask for, compiled before it is pressed: in a background thread from the start.

The first time a machine skins with dual quaternions numba compiles their kernels, which took about 12 s on a
2-core machine: done in the frame loop, the window froze. So are the morph pass and a ragdoll's pose kernel (a
character's first morph weight, the first knock-down), a second or two each. :class:`KernelWarmUp` compiles them on a small tube
character (the same array layouts as any character's, so the same compiled signatures) while the window runs;
``ready`` tells when a switch can be made at once. (The compiler's heavy part runs in LLVM, outside Python's
lock, so the frames go on meanwhile.)
"""

from __future__ import annotations

import threading

METHODS = ("dq",)
PATHS = ("palette", "tree")


class KernelWarmUp:
    """Compiles the dual-quaternion kernels of the CPU paths in a daemon thread; ``ready`` is set when done (or
    failed: ``error`` says how, and the first use compiles as before)."""

    def __init__(self) -> None:
        self.ready = threading.Event()
        self.error: str | None = None
        self.thread = threading.Thread(target=self._run, name="kernel warm-up", daemon=True)

    def start(self) -> KernelWarmUp:
        self.thread.start()
        return self

    def _run(self) -> None:
        try:
            from engine.authoring.twist import tube
            character, _ = tube([0.0, 90.0, 0.0])
            for method in METHODS:
                for path in PATHS:
                    character.skinning_method, character.skinning_path = method, path
                    character.draw()
            _other_kernels()
        except Exception as exc:  # noqa: BLE001 - a warm-up that fails leaves the first use to compile
            self.error = f"{type(exc).__name__}: {exc}"
        finally:
            self.ready.set()


def _other_kernels() -> None:
    """The kernels a game may first need mid-play: the morph passes and the weight tracks' sampling (a character's
    first morph weight) and a ragdoll's pose from its bodies (the first knock-down), each called once on arrays of
    their real layouts."""
    import numpy as np

    from engine.animation.pose_kernels import sample_tracks
    from engine.physics.ragdoll import pose_from_bodies, world_to_local
    from engine.skinning.kernels import blend_runs, morphed_blend_serial
    from engine.skinning.morphs import add_morphs
    columns = np.zeros((6, 4), np.float32)
    one = np.ones(1, np.uint32)  # one shape of one run of one vertex
    add_morphs(columns, np.array([0, 1], np.int64), 0 * one, one, 0 * one, np.zeros((6, 1), np.float32),
               np.array([0], np.int64), np.ones(1, np.float32), np.empty_like(columns))
    layout, palette = blend_runs(np.zeros((4, 1), np.int64), np.ones((4, 1), np.float32)), np.zeros((1, 12), np.float32)
    morphed_blend_serial(palette, palette, layout.runs, layout.joints, layout.weights, columns,
                         np.array([0, 1], np.int64), np.zeros((1, 4), np.int64), np.zeros((6, 1), np.float32),
                         np.ones(1, np.float32), np.zeros((4, 8), np.float32))
    sample_tracks(np.zeros((2, 1)), 2, 0.5, True, np.zeros(1, np.float32))  # (weights: float32, as a pose holds them)
    world_to_local(np.tile(np.eye(4), (2, 1, 1)), np.array([-1, 0], np.int64), np.eye(4), np.empty((2, 7)))
    pose_from_bodies(np.eye(4)[None], np.array([0, -1], np.int64), np.ones((2, 3)), np.array([1], np.int64),
                     np.tile(np.eye(4), (2, 1, 1)), np.tile(np.eye(4), (2, 1, 1)), np.array([-1, 0], np.int64), np.eye(4),
                     np.empty((2, 7)))


class PendingSwitch:
    """A key's change held until the kernels are ready: ``ask(change)`` does it now when they are, else keeps it for
    :meth:`poll` (called each frame), which does it once they are; returns what to say on the HUD."""

    def __init__(self, warm_up: KernelWarmUp) -> None:
        self.warm_up, self.waiting = warm_up, None

    def ask(self, change) -> str | None:
        if self.warm_up.ready.is_set():
            self.waiting = None
            change()
            return None
        self.waiting = change
        return "compiling dual-quaternion skinning (once per install): it comes on when it is ready"

    def poll(self) -> str | None:
        if self.waiting is not None and self.warm_up.ready.is_set():
            change, self.waiting = self.waiting, None
            change()
            return "dual-quaternion skinning is ready"
        return None
