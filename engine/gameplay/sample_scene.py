"""The sample's playable scene: the sample character as the player, NPC instances, ground, props, follow camera.

:func:`build` makes the scene without any GL (so tests and the benchmark can drive it with scripted
input); :func:`attach_view` adds the renderer; :func:`frame_record` is one line of the game's ``--log``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from engine.animation.animator import Animator
from engine.animation.stride import stride_speed
from engine.gameplay.controller import CharacterController
from engine.gameplay.follow_camera import FollowCamera
from engine.gameplay.input import Command, InputState, ScriptedInput
from engine.gameplay.wander import WanderingController
from engine.rendering.camera import OrbitCamera
from engine.scene.component import Component
from engine.scene.scene import Scene
from engine.skinning import SkinnedGameObject
from engine.skinning.sample import load_sample

PROPS = [((300, 40, -200), (80, 80, 80)), ((-350, 60, -120), (60, 120, 60)), ((150, 25, 350), (120, 50, 50)),
         ((-200, 90, 400), (40, 180, 40)), ((500, 30, 150), (60, 60, 140))]


class PlayerActions(Component):
    """Presses of jab and wave start the upper-body layer (so they work while walking)."""

    def __init__(self, state: InputState, animator: Animator):
        self.state, self.animator = state, animator

    def update(self, dt: float) -> None:
        for action in ("jab", "wave"):
            if self.state.consume(action):
                self.animator.trigger("upper", action)


@dataclass
class Playable:
    scene: Scene
    player: SkinnedGameObject
    npcs: list[SkinnedGameObject]
    input: InputState
    camera: OrbitCamera
    follow: FollowCamera
    walk_speed: float
    run_speed: float
    script: ScriptedInput | None = None
    view: object = None
    feet: tuple[int, int] = field(default=(0, 0))


def character_animator(character: SkinnedGameObject, walk: float, run: float) -> Animator:
    """Idle/walk/run by speed, an upper-body layer from Spine1 up (jab, wave), the jab's hit event."""
    clips = {c.name.split("_", 1)[-1]: c for c in character.clips}
    animator = character.animator
    character.remove_component(animator)  # added again last: it poses after the controllers set its speed
    animator.set_clips(clips)
    character.add_component(animator)
    animator.set_locomotion([("idle", 0.0), ("walk", walk), ("run", run)])
    animator.add_layer("upper", "Spine1", ramp=1, fade=0.15)
    animator.add_event("upper", "jab", 0.4, "jab_hit")
    return animator


def build(npcs: int = 8, script: list[Command] | None = None, seed: int = 7, path: str = "palette") -> Playable:
    """The scene, with ``npcs`` NPCs on a ring around the player; ``script`` drives the player's input."""
    sample = load_sample()
    data = sample.data
    clips = {c.name.split("_", 1)[-1]: c for c in data.clips}
    walk = stride_speed(clips["walk"], data.skeleton).speed
    run = stride_speed(clips["run"], data.skeleton).speed
    scene, state, camera = Scene(), InputState(), OrbitCamera(yaw=180.0, pitch=18.0, distance=520.0)  # behind the player
    scripted = scene.root.add_component(ScriptedInput(state, script)) if script is not None else None
    player = SkinnedGameObject.instance(data, "player")
    player.skinning_path = path
    actions = PlayerActions(state, None)  # type: ignore[arg-type]
    player.add_component(actions)
    player.add_component(CharacterController(state, lambda: camera.yaw, walk, run))
    actions.animator = character_animator(player, walk, run)
    scene.add(player)
    rng = np.random.default_rng(seed)
    crowd = []
    for k in range(npcs):
        angle = 2 * np.pi * k / max(npcs, 1) + 0.3
        home = np.array([np.cos(angle), 0.0, np.sin(angle)]) * (450.0 + 150.0 * (k % 2))
        npc = SkinnedGameObject.instance(data, f"npc{k}")
        npc.skinning_path = path
        npc.position = home
        npc.add_component(WanderingController(home, np.random.default_rng(rng.integers(1 << 31)), walk, run))
        character_animator(npc, walk, run)
        scene.add(npc)
        crowd.append(npc)
    follow = scene.root.add_component(FollowCamera(camera, player, height=90.0, smoothing=0.2))
    feet = (data.skeleton.index("LeftFoot"), data.skeleton.index("RightFoot"))
    return Playable(scene, player, crowd, state, camera, follow, walk, run, scripted, feet=feet)


def attach_view(game: Playable, texture=None):
    """The renderer (needs a GL context): grid, props, every character with its blob shadow."""
    from engine.rendering.scene_view import SceneView
    from engine.rendering.shapes import box

    view = SceneView(game.camera)
    for character in [game.player, *game.npcs]:
        view.add_character(character, texture)
    view.set_ground(*box((0.0, -1.0, 0.0), (3200.0, 2.0, 3200.0)))
    for centre, size in PROPS:
        view.add_prop(*box(centre, size))
    game.view = view
    return view


def frame_record(game: Playable) -> dict:
    """One ``--log`` line: time, and the player's position, speed, blend weights and foot positions (cm)."""
    player, animator = game.player, game.player.get_component(Animator)
    speed = animator.parameters["speed"]
    world = player.joint_world_matrices()
    left, right = (world[j, :3, 3] for j in game.feet)
    weights = animator.locomotion.weights(speed)
    return {"t": round(game.scene.time, 6),
            "player": {"position": [round(float(x), 3) for x in player.world_position], "speed": round(speed, 3),
                       "blend": {k: round(v, 4) for k, v in weights.items()},
                       "layer": round(animator.layer("upper").weight, 4),
                       "feet": {"left": [round(float(x), 3) for x in left], "right": [round(float(x), 3) for x in right]}},
            "events": [name for t, name in animator.fired if t > game.scene.time - game.scene.step * 0.5 - 1e-9]}
