"""Linear blend skinning, the lab's way (per joint, over the scene graph) and the fast palette way."""

from engine.skinning.binding import SkinBinding
from engine.skinning.equation import joint_term, normal_matrix, skinning_matrices
from engine.skinning.skin_data import SkinData
from engine.skinning.skinned_game_object import SkinnedGameObject

__all__ = ["SkinBinding", "SkinData", "joint_term", "normal_matrix", "skinning_matrices", "SkinnedGameObject",
]
