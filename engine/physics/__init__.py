"""Physics on MuJoCo: rigid bodies and colliders as components, ragdolls made from any rig, one system that steps
them all."""

from engine.physics.bodies import Collider, RigidBody
from engine.physics.physics_system import PhysicsSystem
from engine.physics.ragdoll import Ragdoll
from engine.physics.ragdoll_rig import RagdollRig

__all__ = ["Collider", "PhysicsSystem", "Ragdoll", "RagdollRig", "RigidBody"]
