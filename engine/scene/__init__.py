"""The scene graph: GameObject nodes carrying components."""

from engine.scene.component import Component
from engine.scene.game_object import GameObject, SceneGraphError
from engine.scene.scene import Scene

__all__ = ["Component", "GameObject", "SceneGraphError", "Scene"]
