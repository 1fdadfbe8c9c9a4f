"""The scene graph: GameObject nodes carrying components."""

from engine.scene.component import Component
from engine.scene.game_object import GameObject, SceneGraphError

__all__ = ["Component", "GameObject", "SceneGraphError"]
