"""``bench --only weights``: how long automatic weights take as the mesh grows (the sample, subdivided)."""

from __future__ import annotations

import json
import shutil
import subprocess
import time
from pathlib import Path

import numpy as np

from engine.cli.shared_files import shared_folder


def subdivided(points: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each triangle split in four at its edges' midpoints (shared edges share their midpoint)."""
    edges = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    unique, inverse = np.unique(edges, axis=0, return_inverse=True)
    middle = inverse.ravel().reshape(3, -1).T + len(points)
    a, b, c = faces.T
    ab, bc, ca = middle.T
    out = np.concatenate([np.c_[a, ab, ca], np.c_[ab, b, bc], np.c_[ca, bc, c], np.c_[ab, bc, ca]])
    return np.concatenate([points, (points[unique[:, 0]] + points[unique[:, 1]]) / 2]), out


def run_weights(levels: int = 2) -> None:
    from engine.animation.clip import Skeleton
    from engine.formats import read_htr, read_obj
    from engine.skinning.auto_weights import compute_weights
    from engine.skinning.sample import SAMPLE
    mesh = read_obj(SAMPLE["obj"])
    skeleton = Skeleton.from_htr(read_htr(SAMPLE["htr"][0]))
    points, faces = mesh.positions.astype(float), mesh.corners[:, 0][mesh.triangles]
    print("automatic weights (bone heat, robust Laplacian, 4 influences) on the sample, subdivided")
    print(f"{'vertices':>9} | {'faces':>9} | {'seconds':>8}")
    print("-" * 33)
    for level in range(levels + 1):
        if level:
            points, faces = subdivided(points, faces)
        start = time.perf_counter()
        compute_weights(points, faces, skeleton)
        print(f"{len(points):>9,} | {len(faces):>9,} | {time.perf_counter() - start:>8.2f}")
    print()


BLENDER_SCRIPT = shared_folder() / "anchors" / "blender_autoweights.py"


def weights_files(folder: Path) -> list[Path]:
    """The characters the comparison runs on: the sample (as a GLB written into ``folder``) and the shared rigged
    glTF and FBX files that are here."""
    from engine.convert.gltf_writer import export_glb
    from engine.skinning.sample import load_sample
    shared = shared_folder()
    files = [export_glb(load_sample().data, folder / "guy.glb", "guy")]
    files += [p for p in [shared / "gltf" / "greenman.glb", *(shared / "fbx" / f"{stem}.fbx" for stem in (
        "maya_kenney_character_7700_binary", "maya_game_sausage_7500_binary_combined", "max_transformed_skin_7500_binary",
        "maya_dq_weights_7500_binary"))] if p.exists()]
    # (not Blender 2.79's sausage: its first stack holds the bind pose, which the engine drops and Blender measures)
    return files


def clip_files(path: Path, folder: Path) -> list[Path]:
    """The file once per clip, each copy with that clip first (Blender's script measures the first action): a glTF's
    animations reordered into copies in ``folder``; an FBX (or a glTF of one clip) as it is, its first clip."""
    if path.suffix.lower() not in (".glb", ".gltf"):
        return [path]
    from pygltflib import GLTF2
    gltf = GLTF2().load(str(path))
    animations = list(gltf.animations or [])
    if len(animations) < 2:
        return [path]
    out = []
    for k, animation in enumerate(animations):
        gltf.animations = [animation, *animations[:k], *animations[k + 1:]]
        copy = folder / f"{path.stem}__{k}.glb"
        gltf.save_binary(str(copy))
        out.append(copy)
    gltf.animations = animations
    return out


def ours_on_first_clip(path: Path, frames: int = 8) -> dict:
    """The engine's weights against the file's own, posed at ``frames`` frames of its first clip (as Blender's script
    measures), in % of the largest extent of the mesh; with the seconds and the vertices left unweighted."""
    from engine.convert.rig_files import is_fbx
    from engine.skinning.auto_weights import compute_weights
    from engine.skinning.weights_error import posed, weight_table
    if is_fbx(path):
        from engine.convert.fbx import convert_fbx
        character = convert_fbx(path)
    else:
        from engine.convert.gltf import convert
        character = convert(path)
    mesh, skeleton = character.mesh, character.skeleton
    points = np.asarray(mesh.positions, float)
    start = time.perf_counter()
    table = compute_weights(points, mesh.corners[:, 0][mesh.triangles], skeleton)
    seconds = time.perf_counter() - start
    theirs = weight_table(character.weights, skeleton, len(points))
    clip = next(iter(character.exact.values()))
    height = float(np.ptp(points, axis=0).max())
    errors = np.concatenate([np.linalg.norm(posed(points, table, skeleton, clip, float(f)) -
                                            posed(points, theirs, skeleton, clip, float(f)), axis=1) / height * 100
                             for f in np.linspace(0, clip.num_frames - 1, min(frames, clip.num_frames))])
    return {"mean": float(errors.mean()), "p95": float(np.percentile(errors, 95)), "max": float(errors.max()),
            "unweighted": int((table.sum(axis=1) <= 0).sum()), "seconds": seconds, "clip": clip.name}


def blender_on(path: Path, folder: Path) -> dict | None:
    """Blender's own automatic weights measured by the shared anchor script (None: no Blender or no script here)."""
    if shutil.which("blender") is None or not BLENDER_SCRIPT.exists():
        return None
    out = folder / f"{path.stem}_blender.json"
    subprocess.run(["blender", "-b", "-noaudio", "--python", str(BLENDER_SCRIPT), "--", str(path), str(out)],
                   capture_output=True, text=True, timeout=600)
    if not out.exists():
        return {"error": "Blender wrote no result"}
    result = json.loads(out.read_text())
    return result


def run_weights_vs_blender() -> list[dict]:
    """Print the engine's automatic weights beside Blender's, file by file, in the same run."""
    import tempfile
    rows = []
    with tempfile.TemporaryDirectory(prefix="weights_vs_blender_") as tmp:
        folder = Path(tmp)
        print("automatic weights against each file's own (artist) weights: vertex error over 8 frames of each of a")
        print("glTF's clips (an FBX's first), % of the mesh's largest extent; the engine (bone heat on robust-laplacian's")
        print("Laplacian) beside Blender's own 'With Automatic Weights', run by ../shared/anchors/blender_autoweights.py")
        print("on a copy of the file with that clip first\n")
        header = (f"{'file':<34} | {'clip':<14} | {'who':<7} | {'mean %':>7} | {'p95 %':>7} | {'max %':>7} | "
                  f"{'unweighted':>10} | {'seconds':>7}")
        print(header)
        print("-" * len(header))
        for original in weights_files(folder):
            for path in clip_files(original, folder):
                ours = ours_on_first_clip(path)
                theirs = blender_on(path, folder)
                rows.append({"file": original.name, "clip": ours["clip"], "ours": ours, "blender": theirs})
                where = f"{original.name[:34]:<34} | {ours['clip'][:14]:<14}"
                print(f"{where} | {'engine':<7} | {ours['mean']:>7.2f} | {ours['p95']:>7.2f} | "
                      f"{ours['max']:>7.1f} | {ours['unweighted']:>10,} | {ours['seconds']:>7.2f}")
                blank = f"{'':<34} | {'':<14}"
                if theirs is None:
                    print(f"{blank} | {'blender':<7} | not here (apt-get install blender)")
                elif "err_mean" not in theirs:
                    print(f"{blank} | {'blender':<7} | {theirs.get('error', 'no result')}")
                else:
                    print(f"{blank} | {'blender':<7} | {theirs['err_mean'] * 100:>7.2f} | "
                          f"{theirs['err_p95'] * 100:>7.2f} | {theirs['err_max'] * 100:>7.1f} | "
                          f"{theirs['unweighted']:>10,} | {theirs['seconds']:>7.2f}")
        print()
    return rows
