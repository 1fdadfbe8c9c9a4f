"""Readers and writers for the lab's three files: OBJ (+MTL), HTR and Maya deformerWeights XML."""

from engine.formats.htr import HTRFile, read_htr, write_htr
from engine.formats.obj import Material, OBJMesh, read_obj, write_obj
from engine.formats.weights import JointWeights, SkinWeights, read_weights, write_weights

__all__ = [
    "HTRFile", "read_htr", "write_htr", "Material", "OBJMesh", "read_obj", "write_obj",
    "JointWeights", "SkinWeights", "read_weights", "write_weights",
]
