"""Gameplay components: input actions, the character controller, the collision world it moves in, NPC wandering,
the spring-arm follow camera, and scenes read from scene files (TOML)."""

from engine.gameplay.collision import CollisionWorld, Shape, capsule_of
from engine.gameplay.controller import CharacterController
from engine.gameplay.follow_camera import FollowCamera
from engine.gameplay.input import ClickOrDrag, InputState, ScriptedInput, parse_script, read_script
from engine.gameplay.playable import Playable, attach_view, build_scene, frame_record
from engine.gameplay.scene_file import read_scene
from engine.gameplay.wander import WanderingController

__all__ = ["CharacterController", "CollisionWorld", "Shape", "capsule_of", "FollowCamera", "InputState",
           "ScriptedInput", "ClickOrDrag", "parse_script", "read_script", "WanderingController", "Playable",
           "build_scene", "attach_view", "frame_record", "read_scene"]
