"""Gameplay components: input actions, the character controller, NPC wandering, the follow camera, and scenes read
from scene files (TOML)."""

from engine.gameplay.controller import CharacterController
from engine.gameplay.follow_camera import FollowCamera
from engine.gameplay.input import InputState, ScriptedInput, parse_script, read_script
from engine.gameplay.playable import Playable, attach_view, build_scene, frame_record
from engine.gameplay.scene_file import read_scene
from engine.gameplay.wander import WanderingController

__all__ = ["CharacterController", "FollowCamera", "InputState", "ScriptedInput", "parse_script", "read_script",
           "WanderingController", "Playable", "build_scene", "attach_view", "frame_record", "read_scene"]
