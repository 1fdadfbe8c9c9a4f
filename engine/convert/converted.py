"""What every converter produces: the lab's three files in memory, and how they are written or played.

A converter (glTF, FBX) fills a :class:`ConvertedCharacter`; :func:`write_character` writes it into a folder
all at once, :func:`playable` makes a character of it for the demo.
"""

from __future__ import annotations

import shutil
import tempfile
import warnings
import weakref
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy import sparse

from engine.animation.clip import AnimationClip, Skeleton
from engine.errors import FormatError
from engine.formats.files import atomic_write_bytes, staged_folder
from engine.formats.htr import HTRFile, write_htr
from engine.formats.morph_targets import MorphTargets
from engine.formats.obj import OBJMesh, write_obj
from engine.formats.weights import JointWeights, SkinWeights, write_weights


@dataclass
class ConvertedCharacter:
    """The lab's three files, in memory: no mesh and weights for an animation-only file; ``textures`` are
    file name → bytes, written beside the OBJ that the materials name them from.

    ``skeleton`` and ``exact`` (clip name → :class:`AnimationClip`, the same names as ``clips``) are the rig and
    its clips as the file has them, every joint's scale and shear kept: what ``--fbx``/``--gltf`` play, and what
    ``convert`` measures its HTR files against."""

    name: str
    mesh: OBJMesh | None
    weights: SkinWeights | None
    clips: dict[str, HTRFile]
    textures: dict[str, bytes] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    skeleton: Skeleton | None = None
    exact: dict[str, AnimationClip] = field(default_factory=dict)
    morphs: MorphTargets | None = None  # the mesh's morph targets (their weight tracks are in ``exact``'s clips)


def skin_weights(joints: np.ndarray, weights: np.ndarray, names: list[str], positions: np.ndarray, name: str,
             path, notes: list[str]) -> SkinWeights:
    """Per-joint weights: a joint listed twice for a vertex is summed; each vertex's weights sum to 1.

    A mesh whose weights are all zero would stand still: refused. Vertices with no weight follow the
    character's root, with a note.
    """
    n = len(positions)
    rows = np.repeat(np.arange(n), joints.shape[1])
    keep = weights.ravel() > 0
    table = sparse.csr_matrix((weights.ravel()[keep], (rows[keep], joints.ravel()[keep])), shape=(n, len(names)))
    sums = np.asarray(table.sum(axis=1)).ravel()
    if not (sums > 0).any():
        raise FormatError(path, "WEIGHTS_0", "every skin weight is zero: no vertex would follow the skeleton")
    if (sums <= 0).any():
        notes.append(f"{int((sums <= 0).sum())} vertices have no skin weight; they follow the character's root")
    table = (sparse.diags(np.divide(1.0, sums, out=np.zeros_like(sums), where=sums > 0)) @ table).tocsc()
    table.sort_indices()
    result = [JointWeights(joint, table.indices[a:b].astype(np.int64), table.data[a:b].copy(), layer=k)
              for k, (joint, a, b) in enumerate(zip(names, table.indptr[:-1], table.indptr[1:], strict=True))]
    return SkinWeights(result, points=positions.copy(), shape_name=f"{name}Shape", file_name=f"{name}_weights.xml")


def write_character(character: ConvertedCharacter, out: str | Path, source: str, direct: str | None = None) -> list[Path]:
    """Write ``<name>.obj/.mtl`` (+ textures), ``<name>_weights.xml`` and ``<name>_<clip>.htr`` into ``out``,
    all or nothing; the notes are printed. The written files are read back and posed against the exact clips at
    every frame (:mod:`engine.convert.approximation`), and the error is printed (``direct``: the option that
    plays the source exactly, named when the error is large). Returns the files written."""
    from engine.convert.approximation import measure
    for note in character.notes:  # a note that is a warning says so itself
        print(note if note.startswith("warning: ") else f"note: {note}")
    with staged_folder(out) as stage:  # every file is written, then all move into ``out`` together
        for file_name, data in character.textures.items():
            atomic_write_bytes(stage / file_name, data)
        if character.mesh is not None:
            obj = stage / f"{character.name}.obj"
            write_obj(character.mesh, obj, header=f"{character.name}: converted from {source} (units: centimeter)")
            write_weights(character.weights, stage / f"{character.name}_weights.xml", decimals=6)
            if character.morphs is not None:
                _write_morphs(character, stage)
        for clip, htr in character.clips.items():
            write_htr(htr, stage / f"{character.name}_{clip}.htr")
        written = _read_back(stage.path, stage.asked)
        from engine.progress import say
        frames = sum(h.num_frames for h in character.clips.values())
        say(f"measuring the written files against the file's own pose ({frames} frames)")
        approximation = measure(character, written)
        if approximation is not None:
            line = approximation.line(direct or f"the engine's direct path for {source}")
            print(line if line.startswith("warning:") else f"note: {line}")
    return stage.written


def _write_morphs(character: ConvertedCharacter, stage) -> None:
    """The morph targets beside the lab's files (:mod:`engine.formats.morph_files`), read back and measured."""
    from engine.formats.morph_files import read_morph_files, write_morph_files
    from engine.formats.obj import read_obj
    morphs, name = character.morphs, character.name
    tracks = {f"{name}_{clip}": exact.morph_weights for clip, exact in character.exact.items()
              if exact.morph_weights is not None}
    files = write_morph_files(morphs, character.mesh, tracks, stage.path, name)
    stage.asked.extend(files)
    base = read_obj(stage.path / f"{name}.obj", load_materials=False)
    read, _ = read_morph_files(stage.path / f"{name}_morphs.json", base)
    worst = max(float(np.abs(read.dense(s, base.vertex_count) + base.positions - character.mesh.positions
                             - morphs.dense(s, base.vertex_count)).max()) for s in range(len(morphs.shapes)))
    listed_names = ", ".join(morphs.names[:6]) + (", …" if len(morphs) > 6 else "")
    print(f"note: the mesh has {len(morphs)} morph targets ({listed_names}), which the lab's OBJ, weights and HTR "
          f"cannot hold: written beside them as {len(files) - 1} OBJ shapes and {name}_morphs.json (their weight "
          f"curves), within {worst:.1g} cm; their normals are made again from the positions when read")


def playable(character: ConvertedCharacter, path):
    """A playable SkinnedGameObject of a converted character (its textures in a temporary folder)."""
    from engine.skinning import SkinnedGameObject

    for note in character.notes:
        warnings.warn(f"{path}: {note.removeprefix('warning: ')}", stacklevel=3)
    if character.mesh is None:
        raise FormatError(path, None, "the file holds animation only (no mesh); give it to a character with --anim")
    if character.textures:  # the renderer reads them once; the folder goes when the character's shared data does
        # (every instance of it, as a scene's characters are, keeps that data), or at exit
        folder = Path(tempfile.mkdtemp(prefix="converted_textures_"))
        for file_name, data in character.textures.items():
            (folder / file_name).write_bytes(data)
        for material in character.mesh.materials.values():
            if material.texture is not None:
                material.texture = folder / Path(material.texture).name
    if character.skeleton is not None and character.exact:
        skeleton, clips = character.skeleton, list(character.exact.values())
    else:
        skeleton = Skeleton.from_htr(next(iter(character.clips.values())))
        clips = [AnimationClip.from_htr(h, name) for name, h in character.clips.items()]
    playing = SkinnedGameObject.from_data(character.mesh, character.weights, skeleton, clips, character.name,
                                          morphs=character.morphs)
    if character.textures:
        weakref.finalize(playing.data, shutil.rmtree, folder, True)
    return playing


def _read_back(folder: Path, names: list[str]) -> dict[str, object]:
    """Every OBJ, weights and HTR file just written, read by the engine's own readers (file name → what they
    read): a file they refuse is the converter's mistake, said here before anything reaches the user's folder."""
    from engine.formats.htr import read_htr
    from engine.formats.obj import read_obj
    from engine.formats.weights import read_weights
    readers = {".obj": read_obj, ".xml": read_weights, ".htr": read_htr}
    read: dict[str, object] = {}
    for name in names:
        reader = readers.get(Path(name).suffix.lower())
        if reader is None:
            continue
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                read[name] = reader(folder / name)
        except FormatError as exc:
            raise FormatError(name, None, f"convert wrote a file its own reader refuses ({exc.expected}); nothing was "
                              "written: please report it") from None
    return read
