"""The bind skeleton of a rig from any file that has one: an HTR's base pose, or an FBX's or glTF's bind pose."""

from __future__ import annotations

from pathlib import Path

from engine.animation.clip import Skeleton


def is_fbx(path: Path) -> bool:
    """An FBX by its name or, whatever the name, by its first bytes."""
    from engine.convert.fbx_scene import fbx_header, file_head
    from engine.errors import EngineError
    if path.suffix.lower() == ".fbx":
        return True
    try:
        return fbx_header(file_head(path))
    except EngineError:
        return False  # an unreadable file: the reader that gets it names it


def load_bind_skeleton(path: str | Path) -> Skeleton:
    """The skeleton (joints, hierarchy, bind pose) of ``path``: HTR, FBX (namespaces stripped) or glTF/GLB."""
    path = Path(path)
    if path.suffix.lower() in (".glb", ".gltf"):
        from engine.convert.gltf import convert
        return convert(path).skeleton
    if is_fbx(path):
        from engine.convert.fbx import convert_fbx
        return convert_fbx(path, strip_namespace=True).skeleton
    from engine.animation.clip import AnimationClip
    return AnimationClip.load(path)[0]
