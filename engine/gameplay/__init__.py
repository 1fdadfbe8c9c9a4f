"""Gameplay components: input actions, the character controller, the follow camera."""
