"""``python -m engine weights``: skin weights computed for a mesh and a skeleton, written as the lab's XML."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from engine.errors import EngineError


def add_parser(sub) -> None:
    p = sub.add_parser("weights", help="compute skin weights for a mesh and a skeleton (no Maya): the lab's weights XML")
    p.add_argument("model", nargs="?", type=Path,
                   help="a rigged glTF/GLB or FBX file: its mesh and skeleton (its own weights are not used)")
    p.add_argument("--obj", type=Path, help="the bind-pose mesh (OBJ), with --htr")
    p.add_argument("--htr", type=Path, help="the skeleton: an HTR whose base pose is the mesh's bind pose")
    p.add_argument("--out", type=Path, required=True, help="the weights file to write: Maya deformerWeights .xml, or "
                   "(for a glTF/GLB model) a .glb, the same file with only its skins' JOINTS/WEIGHTS replaced")
    p.add_argument("--max-influences", type=int, default=4, choices=range(1, 9), metavar="N",
                   help="joints per vertex at most (1 to 8, default 4)")
    p.add_argument("--compare", type=Path, metavar="WEIGHTS",
                   help="pose with both over the clips and say how far the computed weights are from these (an "
                        "artist's weights XML); with a glTF/FBX, its own weights are compared when this is not given")
    p.set_defaults(run=run)


def _inputs(args):
    """(points, faces in v indices, skeleton, clips, the file's own weights or None, where)."""
    from engine.animation.clip import AnimationClip, Skeleton
    if args.model is not None:
        if args.obj or args.htr:
            raise EngineError("weights takes a glTF/FBX file or --obj and --htr, not both")
        from engine.convert.rig_files import is_fbx
        if is_fbx(args.model):
            from engine.convert.fbx import convert_fbx
            character = convert_fbx(args.model)
        else:
            from engine.convert.gltf import convert
            character = convert(args.model)
        if character.mesh is None or character.skeleton is None:
            raise EngineError(f"{args.model}: no skinned mesh and skeleton to weight")
        mesh, skeleton = character.mesh, character.skeleton
        clips = list(character.exact.values()) if character.exact else []
        return mesh, skeleton, clips, character.weights, str(args.model)
    if args.obj is None or args.htr is None:
        raise EngineError("weights takes a glTF/FBX file, or --obj MESH.obj --htr RIG.htr")
    from engine.formats import read_htr, read_obj
    mesh, htr = read_obj(args.obj), read_htr(args.htr)
    return mesh, Skeleton.from_htr(htr), [AnimationClip.from_htr(htr)], None, str(args.obj)


def run(args) -> int:
    import time

    from engine.formats.weights import read_weights, write_weights
    from engine.skinning.auto_weights import compute_weights, weights_file
    from engine.skinning.weights_error import weight_table, weights_error
    start = time.perf_counter()
    glb = args.out.suffix.lower() in (".glb", ".gltf")
    if glb and (args.model is None or args.model.suffix.lower() not in (".glb", ".gltf")):
        raise EngineError(f"--out {args.out}: a .glb is written for a glTF/GLB model (the same file, new weights); "
                          "for --obj/--htr or an FBX, write the lab's .xml")
    if args.out.suffix.lower() == ".gltf":
        raise EngineError(f"--out {args.out}: the reweighted file is written as one .glb (its buffers inside)")
    mesh, skeleton, clips, own, where = _inputs(args)
    points = np.asarray(mesh.positions, float)
    faces = mesh.corners[:, 0][mesh.triangles] if len(mesh.triangles) else None
    table = compute_weights(points, faces, skeleton, args.max_influences, where)
    weights = weights_file(table, skeleton, points)
    if glb:
        from engine.convert.gltf_reweight import reweighted_glb
        reweighted_glb(args.model, table, args.out, args.max_influences)
    else:
        write_weights(weights, args.out)
    moved = sum(1 for _ in weights.joints)
    print(f"wrote {args.out}: {len(points):,} vertices, every one weighted, by {moved} of {len(skeleton)} joints "
          f"(at most {args.max_influences} a vertex), in {time.perf_counter() - start:.1f} s")
    theirs = read_weights(args.compare) if args.compare else own
    if theirs is not None and clips:
        error = weights_error(points, weight_table(weights, skeleton, len(points)),
                              weight_table(theirs, skeleton, len(points)), skeleton, clips)
        print(f"against {'the file' if args.compare is None else args.compare}'s weights: {error.line()}")
    return 0
