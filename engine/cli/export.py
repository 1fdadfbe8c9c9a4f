"""``python -m engine export``: the lab's files (OBJ + weights XML + HTR clips) as one rigged, animated GLB."""

from __future__ import annotations

from pathlib import Path

from engine.errors import EngineError
from engine.formats.character_files import character_files

# the synthetic grid's size range for 'grid:N': 500,000 vertices peak at 0.8 GB while the GLB is built (2,000,000
# took 2.4 GB); the bench's largest scaling row is 200,000
GRID_VERTICES = (16, 500_000)


def add_parser(sub) -> None:
    p = sub.add_parser("export", help="write a lab character (OBJ + weights + HTR clips) as a rigged, animated GLB")
    p.add_argument("character", type=Path,
                   help="the character's OBJ; its weights and clips are <stem>_weights.xml and <stem>_*.htr beside it "
                        "unless --weights/--htr say otherwise ('sample' for the project's sample character, "
                        f"'grid:N' for the benchmark's synthetic grid of N vertices, {GRID_VERTICES[0]:,} to "
                        f"{GRID_VERTICES[1]:,}, 4 influences each)")
    p.add_argument("--weights", type=Path, help="the skin weights (default: <stem>_weights.xml beside the OBJ)")
    p.add_argument("--htr", type=Path, action="append", help="a clip (repeat for several)")
    p.add_argument("--gltf", type=Path, required=True, help="the .glb file to write")
    p.set_defaults(run=run)


def run(args) -> int:
    from engine.convert.gltf_writer import export_glb
    from engine.skinning import SkinnedGameObject
    from engine.skinning.sample import SAMPLE

    name = str(args.character)
    if name.startswith("grid:"):
        from engine.cli.bench import synthetic_character
        vertices = name[5:]
        if not (vertices.isascii() and vertices.isdigit()) or not GRID_VERTICES[0] <= int(vertices) <= GRID_VERTICES[1]:
            raise EngineError(f"{name}: expected grid:N with N a whole number of vertices from {GRID_VERTICES[0]:,} "
                              f"to {GRID_VERTICES[1]:,}")
        character, stem = synthetic_character(int(vertices)), "grid"
    else:
        if name == "sample":
            obj, weights, clips = SAMPLE["obj"], SAMPLE["weights"], SAMPLE["htr"]
        else:
            obj, weights, clips = character_files(args.character, args.weights, args.htr)
        character, stem = SkinnedGameObject.load(obj, weights, clips), obj.stem
    path = export_glb(character.data, args.gltf, stem)
    print(f"wrote {path} ({character.data.drawn:,} vertices, {len(character.joints)} joints, "
          f"{len(character.clips)} clip{'s' if len(character.clips) != 1 else ''}: "
          f"{', '.join(c.name for c in character.clips)})")
    return 0
