"""A rig and its clips from any file that has them: an HTR (its base pose and its frames), an FBX or a glTF
(their bind pose and every animation, exact), or the lab's OBJ (the HTR clips beside it)."""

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


def load_rig(path: str | Path, fps: float = 30.0) -> tuple[Skeleton, list]:
    """The skeleton (joints, hierarchy, bind pose) of ``path`` and its clips: HTR, FBX (namespaces kept: the
    joint mapping sees them), glTF/GLB, or an OBJ with ``<stem>_*.htr`` beside it."""
    from engine.animation.clip import AnimationClip
    path = Path(path)
    if path.suffix.lower() in (".glb", ".gltf"):
        from engine.convert.gltf import convert
        character = convert(path, fps=fps)
        return character.skeleton, list(character.exact.values())
    if is_fbx(path):
        from engine.convert.fbx import convert_fbx
        character = convert_fbx(path, fps=fps)
        return character.skeleton, list(character.exact.values())
    if path.suffix.lower() == ".obj":
        from engine.formats.character_files import character_files
        path = character_files(path, None, None)[2][0]
    skeleton, clip = AnimationClip.load(path)
    return skeleton, [clip]


def load_bind_skeleton(path: str | Path) -> Skeleton:
    """The skeleton (joints, hierarchy, bind pose) of ``path``: HTR, FBX or glTF/GLB (see :func:`load_rig`)."""
    return load_rig(path)[0]
