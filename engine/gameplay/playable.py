"""A playable scene made from a scene file: characters with their roles and components, props, ground, camera.

:func:`build_scene` makes it without any GL (tests and the benchmark drive it with scripted input);
:func:`attach_view` adds the renderer; :func:`frame_record` is one line of the game's ``--log``. The scene's
content (which characters, which props) is data: ``game/scenes/sample.toml`` is the demo's.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from engine.animation.animation_system import AnimationSystem
from engine.animation.animator import Animator
from engine.animation.clip_roles import ROLE_WORDS, find_roles
from engine.animation.foot_ik import FootIK
from engine.animation.legs import Legs, find_legs
from engine.animation.look_at import LookAt, Nearby
from engine.animation.look_system import LookSystem
from engine.animation.stride import stride_speed
from engine.errors import EngineError
from engine.gameplay.collision import CollisionWorld, Shape, capsule_of
from engine.gameplay.controller import CharacterController
from engine.gameplay.crowd_layout import check_memory, crowd_homes
from engine.gameplay.follow_camera import FollowCamera
from engine.gameplay.foot_system import FootSystem
from engine.gameplay.input import Command, InputState, ScriptedInput
from engine.gameplay.movement import MovementSystem
from engine.gameplay.scene_file import SceneSpec, read_scene, scene_error
from engine.gameplay.scene_physics import Knockdowns, carry_capsule, carry_ragdoll, has_physics, physics_system, prop_bodies
from engine.gameplay.wander import WanderingController
from engine.physics import PhysicsSystem
from engine.physics.ragdoll import Ragdoll
from engine.rendering.camera import OrbitCamera
from engine.scene.component import Component
from engine.scene.game_object import GameObject, PlacedRows
from engine.scene.scene import Scene
from engine.skinning import SkinnedGameObject
from engine.skinning.skin_system import SkinSystem

GROUND = {"size": [3200.0, 3200.0], "colour": [0.46, 0.52, 0.42], "grid": True, "grid_step": 100.0,
          "grid_colour": [0.36, 0.42, 0.36]}
LIGHT = {"direction": [0.4, 0.9, 0.6], "sky": [0.55, 0.62, 0.70]}


NPC_TINTS = [(1.0, 0.62, 0.55), (0.55, 0.78, 1.0), (0.62, 1.0, 0.6), (1.0, 0.9, 0.45), (0.85, 0.6, 1.0),
             (0.5, 1.0, 0.95), (1.0, 0.65, 0.9), (0.75, 0.75, 0.75)]  # the player keeps its own colours
QUEUE = 3           # upper-body actions that wait their turn
ARM_PER_HEIGHT = 3.0   # the follow camera's arm, and ...
AIM_PER_HEIGHT = 0.52  # ... the height it aims at, per cm of the player's height (unless the scene sets them)
LOOK_RANGE = 350.0  # cm: NPCs look at the player, and the player at the nearest NPC, within this


class PlayerActions(Component):
    """Presses of jab and wave start the upper-body layer (so they work while walking). One pressed while another
    plays is queued (up to ``QUEUE``) and plays when it ends, so that no press is lost."""

    def __init__(self, state: InputState, animator: Animator):
        self.state, self.animator = state, animator
        self.queue: list[str] = []

    def update(self, dt: float) -> None:
        while self.state.morphs:  # the script's morph commands, on the player's mesh
            name, weight, where = self.state.morphs.pop(0)
            try:
                self.animator.owner.morphs[name] = weight
            except KeyError as exc:
                raise EngineError(f"{where}: {exc.args[0]}") from None
        for action in ("jab", "wave"):
            if self.state.consume(action) and action in self.animator.clips and len(self.queue) < QUEUE:
                self.queue.append(action)
        layer = self.animator.find_layer("upper")
        if self.queue and layer is not None and not layer.playing:
            self.animator.trigger("upper", self.queue.pop(0))


def upper_action(animator: Animator) -> str | None:
    """The role (``"jab"``, ``"wave"``) of the clip the upper-body layer plays, or None."""
    layer = animator.find_layer("upper")
    if layer is None or layer.clip is None:
        return None
    return next((role for role, clip in animator.clips.items() if clip is layer.clip), layer.clip.name)


@dataclass
class Playable:
    """A built scene: the scene graph, the player (None: none), NPCs and other characters, the input the player's
    controller reads, the camera, and what the renderer needs (props, ground, light, tints)."""

    scene: Scene
    player: SkinnedGameObject | None
    npcs: list[SkinnedGameObject]
    input: InputState
    camera: OrbitCamera
    follow: FollowCamera | None
    walk_speed: float
    run_speed: float
    script: ScriptedInput | None = None
    view: object = None
    feet: tuple[int, int] = field(default=(0, 0))
    others: list[SkinnedGameObject] = field(default_factory=list)  # idle and clip characters
    props: list[dict] = field(default_factory=list)
    ground: dict = field(default_factory=lambda: dict(GROUND))
    light: dict = field(default_factory=lambda: dict(LIGHT))
    tints: dict[int, tuple] = field(default_factory=dict)  # id(character) → colour
    world: CollisionWorld = field(default_factory=CollisionWorld)
    notes: list[str] = field(default_factory=list)  # what the scene found for itself (clips by role), to be said
    physics: PhysicsSystem | None = None  # the scene's physics, when it has any (engine/gameplay/scene_physics.py)
    bodies: list[GameObject] = field(default_factory=list)  # one per prop, with physics

    @property
    def characters(self) -> list[SkinnedGameObject]:
        return [c for c in [self.player, *self.npcs, *self.others] if c is not None]


def _model(spec: SceneSpec, entry: dict, cache: dict):
    """The shared data of an entry's model (loaded once per model for the whole scene)."""
    if "obj" in entry:
        htr = [entry["htr"]] if isinstance(entry["htr"], str) else entry["htr"]
        key = ("lab", entry["obj"], entry["weights"], tuple(htr))
    else:
        key = ("model", entry.get("model", "sample"))
    if key not in cache:
        if key[0] == "lab":
            character = SkinnedGameObject.load(spec.relative(entry["obj"]), spec.relative(entry["weights"]),
                                               [spec.relative(h) for h in htr])
        elif key[1] == "sample":
            from engine.skinning.sample import load_sample
            character = load_sample()
        elif key[1].lower().endswith((".glb", ".gltf")):
            from engine.convert.gltf import load_gltf_character
            character = load_gltf_character(spec.relative(key[1]))
        else:
            from engine.convert.fbx import load_fbx_character
            character = load_fbx_character(spec.relative(key[1]))
        cache[key] = character.data
    return cache[key]


def _name_rank(name: str, wanted: str) -> int | None:
    """How well a clip's name matches what the scene file says: 0 exactly, 1 in another case or as the converter
    sanitises it (``mixamo.com`` is ``mixamo_com``), 2 as the end of the name after ``_``; None not at all."""
    def plain(text: str) -> str:
        return "".join(ch if ch.isalnum() else "_" for ch in text).lower()
    if name == wanted:
        return 0
    if plain(name) == plain(wanted):
        return 1
    return 2 if plain(name).endswith("_" + plain(wanted)) else None


def _clip_names(spec: SceneSpec, table: str, index: int, entry: dict, data, notes: list[str] | None = None,
                said: set | None = None) -> dict[str, object]:
    """The entry's roles for clips (idle, walk, run, jab, wave, and its own ``clip``) → the model's clips: those the
    file names, the rest found by what the clips are called (:func:`engine.animation.clip_roles.find_roles`)."""
    names = [c.name for c in data.clips]
    model = entry.get("model", entry.get("obj", "sample"))

    def find(wanted: str, key: str):
        ranked = [(rank, k) for k, c in enumerate(data.clips) if (rank := _name_rank(c.name, wanted)) is not None]
        if not ranked:
            raise scene_error(spec, table, index, key, f"the model has no clip {wanted!r}; it has {', '.join(names)}")
        return data.clips[min(ranked)[1]]  # (the best match, then the first: ``jab`` before ``guy_jab``)
    given = {**entry.get("clips", {}), **entry.get("actions", {})}
    out = {role: find(str(name), "clips" if role in entry.get("clips", {}) else "actions")
           for role, name in given.items()}
    found = find_roles(data.clips, tuple(r for r in ROLE_WORDS if r not in out))
    out.update(found)
    if "clip" in entry:
        out["clip"] = find(entry["clip"], "clip")
    role = entry.get("role", "npc")
    if notes is not None and said is not None and model not in said and role in ("player", "npc"):
        said.add(model)
        if not data.clips:
            notes.append(f"{model}: no clips: it stands in its bind pose")
        elif found:
            notes.append(f"{model}: " + ", ".join(f"{r} = {c.name}" for r, c in out.items() if r in ROLE_WORDS))
    if role in ("player", "npc") and data.clips and ("idle" not in out or "walk" not in out):
        looked = "; ".join(f"{r}: {', '.join(ROLE_WORDS[r][:4])}…" for r in ("idle", "walk") if r not in out)
        raise scene_error(spec, table, index, "clips", f"no clip of the model is called as an idle or a walk is "
                          f"(looked for {looked}); it has {', '.join(names)}: give clips = "
                          "{ idle = \"...\", walk = \"...\" }")
    return out


def legs_of(data) -> Legs:
    """The legs of a character's rig: named, or found from the joints that move its skin (its bind mesh's floor and
    height give the scale)."""
    joints = len(data.skeleton)
    deforming = np.unique(data.joints[(data.weights > 0) & (data.joints >= 0) & (data.joints < joints)])
    y = np.asarray(data.vertices[:, 1], float)
    return find_legs(data.skeleton, deforming if len(deforming) else None, float(y.min()), float(np.ptp(y)))


def _speeds(spec: SceneSpec, table: str, index: int, entry: dict, data, clips: dict, scale: float,
            legs: Legs) -> tuple[float, float]:
    """Walk and run speeds (cm/s): from the file, or measured from the clips' strides (the planted foot of the
    model's legs, or of the file's ``feet``)."""
    given = entry.get("speeds", {})
    feet = tuple(entry["feet"]) if "feet" in entry else None
    if feet is None:
        feet = tuple(data.skeleton.names[j] for j in legs.feet[:2]) if len(legs.feet) >= 2 else None
    out = []
    for gait in ("walk", "run"):
        if gait in given:
            out.append(float(given[gait]))
        elif gait not in clips:
            out.append(out[-1] * 2.0 if out else 0.0)
        elif feet is None or any(f not in data.skeleton for f in feet):
            where = "names no joint of the model" if "feet" in entry else "are not found: no two joints that move " \
                "the skin stand low, apart from the body's middle"
            raise scene_error(spec, table, index, "feet", f"the model's feet {where}; give feet = [\"left ankle\", "
                              "\"right ankle\"] or speeds = { walk = CM_PER_S }")
        else:
            out.append(stride_speed(clips[gait], data.skeleton, feet).speed * scale)
    return out[0], out[1]


def configure_animator(character: SkinnedGameObject, clips: dict, walk: float, run: float, upper: str | None) -> Animator:
    """The character's one Animator, set up for its role and added last (it poses after the controllers)."""
    animator = character.animator
    character.remove_component(animator)
    animator.set_clips({role: clip for role, clip in clips.items()})
    if "walk" in clips and "idle" in clips and walk > 0:  # a player's or an NPC's (an idle one just idles)
        points = [("idle", 0.0), ("walk", walk)] + ([("run", run)] if "run" in clips else [])
        animator.set_locomotion(points)
    elif "clip" in clips:
        animator.play("clip", fade=0)
    elif "idle" in clips:
        animator.play("idle", fade=0)
    character.add_component(animator)
    if upper and upper in character.skeleton and ({"jab", "wave"} & set(clips)):
        animator.add_layer("upper", upper, ramp=1, fade=0.15)
        if "jab" in clips:
            animator.add_event("upper", "jab", 0.4, "jab_hit")
    return animator


def build_scene(spec: SceneSpec | str, npcs: int | None = None, script: list[Command] | None = None,
                path: str = "palette") -> Playable:
    """The scene of a scene file (``npcs``: the first crowd's count instead of the file's)."""
    spec = read_scene(spec) if not isinstance(spec, SceneSpec) else spec
    camera_spec = spec.tables.get("camera", {})
    scene, state = Scene(), InputState()
    camera = OrbitCamera(yaw=float(camera_spec.get("yaw", 180.0)), pitch=float(camera_spec.get("pitch", 18.0)),
                         distance=float(camera_spec.get("distance", 520.0)))
    scripted = scene.root.add_component(ScriptedInput(state, script)) if script is not None else None
    rng = np.random.default_rng(int(spec.get("scene", "seed", 7)))
    cache: dict = {}
    said: set = set()
    legs_found: dict[int, Legs] = {}
    game = Playable(scene, None, [], state, camera, None, 0.0, 0.0, scripted,
                    props=list(spec.tables.get("prop", [])), ground={**GROUND, **spec.tables.get("ground", {})},
                    light={**LIGHT, **spec.tables.get("light", {})})
    game.world = CollisionWorld([Shape.of(p.get("kind", "box"), p["center"], p["size"]) for p in game.props
                                 if p.get("kind", "box") != "dynamic"],  # (those move: physics pushes them)
                                half_size=(game.ground["size"][0] / 2, game.ground["size"][1] / 2))
    game.physics = physics_system(spec) if has_physics(spec) else None
    for system in (MovementSystem(game.world), game.physics, AnimationSystem(), FootSystem(game.world), LookSystem(),
                   SkinSystem()):
        if system is not None:
            scene.add_system(system)
    if game.physics is not None:
        game.bodies = prop_bodies(scene, game.props)
    entries = [("character", k, c) for k, c in enumerate(spec.tables.get("character", []))]
    for k, crowd in enumerate(spec.tables.get("crowd", [])):
        count = crowd.get("count", 8) if not (npcs is not None and k == 0) else npcs
        inner, outer = crowd.get("ring", [450.0, 600.0])
        data = _model(spec, crowd, cache)
        where = f"{spec.path}: [[crowd]] {k + 1}" if npcs is None or k else f"--npcs {count}"
        check_memory(where, count, len(data.vertices), len(data.skeleton))
        homes = crowd_homes(count, inner, outer, float(crowd.get("start", 0.3)), min(game.world.half_size))
        for i, home in enumerate(homes):
            entries.append(("crowd", k, {**crowd, "position": home.tolist(), "_name": f"npc{len(game.npcs) + i}"}))
    for table, index, entry in entries:
        data = _model(spec, entry, cache)
        role = entry.get("role", "npc")
        clips = _clip_names(spec, table, index, entry, data, game.notes, said)
        scale = float(entry.get("scale", 1.0))
        if id(data) not in legs_found:  # once per model: its instances share the rig
            legs_found[id(data)] = legs_of(data)
        legs = legs_found[id(data)]
        walk, run = _speeds(spec, table, index, entry, data, clips, scale, legs) if role in ("player", "npc") \
            else (0.0, 0.0)
        name = entry.get("_name") or ("player" if role == "player" else f"{role}{len(game.characters)}")
        character = SkinnedGameObject.instance(data, name)
        character.skinning_path = path
        if "position" in entry:
            character.position = np.asarray(entry["position"], float)
        if scale != 1.0:
            character.scale = np.full(3, scale)
        if role == "player":
            # on the scene's root, as the input: a jab or a wave reaches the Animator in the step it is pressed
            actions = scene.root.add_component(PlayerActions(state, None))  # type: ignore[arg-type]
            controller = character.add_component(CharacterController(state, lambda: camera.yaw, walk, run))
            actions.animator = configure_animator(character, clips, walk, run, entry.get("upper", "Spine1"))
            game.player, game.walk_speed, game.run_speed = character, walk, run
            game.feet = (legs.feet[0], legs.feet[1]) if len(legs.feet) >= 2 else (0, 0)
        elif role == "npc":
            controller = character.add_component(WanderingController(
                character.position, np.random.default_rng(rng.integers(1 << 31)), walk, run,
                radius=float(entry.get("radius", 250.0))))
            configure_animator(character, clips, walk, run, entry.get("upper", "Spine1"))
            game.npcs.append(character)
        else:
            controller = None
            configure_animator(character, clips, walk, run, None)
            game.others.append(character)
        capsule = capsule_of(data, scale)
        if controller is not None:
            controller.use_world(game.world, *capsule)
            character.position = game.world.move(controller.body, np.zeros(3), 0.0)  # out of what it starts in
            if len(legs.chains) == 2:
                character.add_component(FootIK(game.world.ground_height, legs.chains))
            if role == "npc" and entry.get("tint") is None:
                game.tints[id(character)] = NPC_TINTS[len(game.npcs) % len(NPC_TINTS)]
        else:  # idle and clip characters stand where they are: obstacles to the others and to the camera
            game.world.add_body(character, *capsule)
        if game.physics is not None:
            carry_capsule(character, *capsule)
            carry_ragdoll(character)
        if controller is not None and "heading" in entry:
            controller.heading = float(entry["heading"])
        if "heading" in entry:
            from engine.maths.rotation import axis_quat
            character.rotation = axis_quat(1, np.radians(float(entry["heading"])))
        if "tint" in entry:
            game.tints[id(character)] = tuple(float(c) for c in entry["tint"])
        scene.add(character)
    if game.player is not None:
        rig = scene.add(GameObject("camera"))  # after the characters: the arm is placed where they have moved to
        size = capsule_of(game.player.data, float(game.player.scale[0]))[1]  # the camera fits the player
        if "distance" not in camera_spec:
            camera.distance = ARM_PER_HEIGHT * size
        game.follow = rig.add_component(FollowCamera(camera, game.player, height=float(camera_spec.get(
            "height", AIM_PER_HEIGHT * size)), smoothing=float(camera_spec.get("smoothing", 0.2)), world=game.world))
        game.follow.update(0.0)  # the arm as it starts: already clear of what stands behind
        add_looks(game)
    if game.physics is not None:
        scene.root.add_component(Knockdowns(state, game))
    morph = next((c for c in script or [] if c.verb == "morph"), None)
    if morph is not None and game.player is None:
        raise EngineError(f"{morph.where}: morph sets the player's morph target weight; this scene has no player")
    if game.physics is None:
        knock = next((c for c in script or [] if c.verb == "ragdoll"), None)
        if knock is not None:
            raise EngineError(f"{knock.where}: knocking a character down needs a scene with physics (a [physics] "
                              "table or a kind = \"dynamic\" prop)")
    return game


def _head(character) -> np.ndarray:
    skeleton = character.skeleton
    name = next((n for n in ("Head", "head", "Neck") if n in skeleton), None)
    return character.joint_world_matrices()[skeleton.index(name), :3, 3] if name else character.world_position


def add_looks(game: Playable) -> None:
    """NPCs look at the player when it is near (and wave at it, see :class:`WanderingController`); the player
    looks at the nearest NPC in front of it."""
    player = game.player

    def player_head():
        return _head(player)

    for npc in game.npcs:
        if "Head" in npc.skeleton:
            npc.add_component(LookAt(Nearby(npc, player, player_head, LOOK_RANGE)))
            npc.get_component(WanderingController).greet = player
    if "Head" in player.skeleton:
        placed: list = [None, None]  # (the NPCs as last listed, where they stand among a Placer's rows)

        def nearest():
            npcs = game.npcs
            if not npcs:
                return None
            if placed[0] != npcs:
                listed = list(npcs)
                placed[:] = listed, PlacedRows(listed)
            ahead = player.world_matrix[:3, :3] @ np.array([0.0, 0.0, 1.0])
            offsets = (placed[1].world_positions() - player.world_position) * [1, 0, 1]  # (the Placer's rows: one read)
            gaps = np.linalg.norm(offsets, axis=1)
            gaps[~(offsets @ ahead > 0)] = np.inf
            best = int(np.argmin(gaps))
            return _head(game.npcs[best]) if gaps[best] < LOOK_RANGE else None
        player.add_component(LookAt(nearest))


def attach_view(game: Playable, texture=None):
    """The renderer (needs a GL context): ground, grid, props, every character with its tint and blob shadow."""
    from engine.rendering.scene_view import SceneView
    from engine.rendering.shapes import box, ramp

    view = SceneView(game.camera, sky=tuple(game.light["sky"]), light=tuple(game.light["direction"]))
    view.add_characters(game.characters, texture, [game.tints.get(id(c), (1.0, 1.0, 1.0)) for c in game.characters])
    if game.player is not None and game.npcs:
        view.mark(game.player)  # the player among look-alikes: a gold disc under it
    width, depth = game.ground["size"]
    view.set_ground(*box((0.0, -1.0, 0.0), (width, 2.0, depth)), colour=tuple(game.ground["colour"]))
    view.set_grid(game.ground["grid"], min(width, depth) / 2 - 100.0, game.ground["grid_step"],
                  tuple(game.ground["grid_colour"]))
    for k, prop in enumerate(game.props):
        kind = prop.get("kind", "box")
        colour = tuple(prop.get("colour", (0.55, 0.45, 0.35) if kind != "dynamic" else (0.75, 0.55, 0.3)))
        if kind == "dynamic":  # drawn where the physics has it, each frame
            view.add_moving_prop(*box((0.0, 0.0, 0.0), prop["size"]), game.bodies[k], colour=colour)
            continue
        shape = ramp if kind == "ramp" else box
        view.add_prop(*shape(prop["center"], prop["size"]), colour=colour)
    skin = next((s for s in game.scene.systems if isinstance(s, SkinSystem)), None)
    if skin is not None:  # (the palette path's batches skin straight into the buffers drawn)
        view.skin_into(skin)
    game.view = view
    return view


def _xyz(v) -> list[float]:
    return [round(float(x), 3) for x in v]


def physics_record(game: Playable, record: dict) -> None:
    """A physics scene's log, every frame: each prop's kind (a dynamic one's centre and rotation, x y z w), and each
    character's name and physics state."""
    props = []
    for prop, body in zip(game.props, game.bodies, strict=True):
        kind = prop.get("kind", "box")
        if kind == "dynamic":
            props.append({"kind": kind, "position": _xyz(body.world_position),
                          "rotation": [round(float(x), 5) for x in body.rotation]})
        else:
            props.append({"kind": kind})
    record["props"] = props
    record["others"] = [{"position": _xyz(c.world_position)} for c in game.others]
    for entry, character in ((record["player"], game.player), *zip(record["npcs"], game.npcs, strict=True),
                             *zip(record["others"], game.others, strict=True)):
        doll = character.get_component(Ragdoll)
        entry["name"], entry["physics"] = character.name, doll.state if doll is not None else "animated"
        if doll is not None and doll.state != "animated":  # the joints' world positions while the physics has it
            entry["joints"] = [_xyz(p) for p in character.joint_world_matrices()[:, :3, 3]]


def frame_record(game: Playable, first: bool = False) -> dict:
    """One ``--log`` line: time; the player's position, speed, blend weights, foot positions, capsule, the ground
    under each ankle and its upper-body action; the NPCs' capsules; the camera's eye; events. ``first``: also the
    props (boxes) and the ground's ramps and steps. World cm, Y up."""
    player, animator = game.player, game.player.get_component(Animator)
    speed = animator.parameters["speed"]
    world = player.joint_world_matrices()
    left, right = (world[j, :3, 3] for j in game.feet)
    weights = animator.locomotion.weights(speed)
    upper = animator.find_layer("upper")
    controller = player.get_component(CharacterController)
    body = controller.body if controller is not None else None
    floor = float(player.world_position[1])
    now = game.scene.time - game.scene.step * 0.5 - 1e-9
    record = {"t": round(game.scene.time, 6),
              "player": {"position": _xyz(player.world_position), "speed": round(speed, 3),
                         "blend": {k: round(v, 4) for k, v in weights.items()},
                         "layer": round(upper.weight, 4) if upper is not None else 0.0,
                         "feet": {"left": _xyz(left), "right": _xyz(right)},
                         "radius": round(body.radius, 3) if body else 0.0, "height": round(body.height, 3) if body else 0.0,
                         "feet_ground": {side: round(game.world.ground_height(p[0], p[2], floor), 3)
                                         for side, p in (("left", left), ("right", right))},
                         "upper": upper_action(animator)},
              "npcs": [{"position": _xyz(n.world_position), "radius": round(b.radius, 3), "height": round(b.height, 3)}
                       for n, b in ((n, n.get_component(CharacterController).body) for n in game.npcs)],
              "camera": {"eye": _xyz(game.camera.eye)},
              "events": [name for t, name in animator.fired if t > now] + list(game.input.events)}
    game.input.events.clear()
    if game.physics is not None:
        physics_record(game, record)
    if first:
        if game.physics is None:
            record["props"] = [{"min": s["min"], "max": s["max"]} for s in (x.record() for x in game.world.props())]
        else:  # (the static ones' boxes beside their kinds, the steps' and ramps' too)
            for entry, prop in zip(record["props"], game.props, strict=True):
                if entry["kind"] != "dynamic":
                    box = Shape.of(entry["kind"], prop["center"], prop["size"]).record()
                    entry.update({"min": box["min"], "max": box["max"]})
        record["ground"] = [x.record() for x in game.world.ground_shapes()]
    return record
