"""Physics on MuJoCo: rigid bodies and colliders as components, one system that steps them all."""

from engine.physics.bodies import Collider, RigidBody
from engine.physics.physics_system import PhysicsSystem

__all__ = ["Collider", "PhysicsSystem", "RigidBody"]
