"""Writes ``tests/data/bad/``: small bad files made from the project's own good ones, and ``cases.json``.

Run ``python -m tests.bad_corpus`` after changing it; ``tests/test_bad_corpus.py`` checks that the files on
disk are what this script writes, then runs every case. A case is the command line (``{bad}`` stands for the
corpus folder), the file the one-line error must name, and a phrase of that line.
"""

from __future__ import annotations

import json
import struct
import tempfile
from pathlib import Path

from tests.conftest import two_joint_rig
from tests.gltf_builder import bar_rig

BAD = Path(__file__).resolve().parent / "data" / "bad"
LAB = ["--weights", "{bad}/good_weights.xml", "--htr", "{bad}/good.htr"]


def lab_texts() -> tuple[str, str, str]:
    """The good two-joint bar as OBJ, weights XML and HTR text."""
    from engine.formats import write_htr, write_obj, write_weights
    mesh, weights, htr = two_joint_rig()
    weights.file_name = "good_weights.xml"
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        write_obj(mesh, folder / "good.obj")
        write_weights(weights, folder / "good_weights.xml")
        write_htr(htr, folder / "good.htr")
        return tuple((folder / n).read_text() for n in ("good.obj", "good_weights.xml", "good.htr"))


def glb_parts() -> tuple[dict, bytes]:
    """The bar rig's GLB as its JSON document and binary chunk."""
    with tempfile.TemporaryDirectory() as tmp:
        data = bar_rig(Path(tmp) / "bar.glb").read_bytes()
    length = struct.unpack_from("<I", data, 12)[0]
    doc = json.loads(data[20:20 + length])
    bin_length = struct.unpack_from("<I", data, 20 + length)[0]
    blob = data[28 + length:28 + length + bin_length]
    return doc, blob


def glb(doc: dict, blob: bytes) -> bytes:
    """A GLB from a JSON document and a binary chunk (both padded to 4 bytes)."""
    text = json.dumps(doc, separators=(",", ":")).encode()
    text += b" " * (-len(text) % 4)
    blob += b"\0" * (-len(blob) % 4)
    body = struct.pack("<I4s", len(text), b"JSON") + text + struct.pack("<I4s", len(blob), b"BIN\0") + blob
    return struct.pack("<4sII", b"glTF", 2, 12 + len(body)) + body


def float_accessor(doc: dict, blob: bytearray, index: int, values: list[float]) -> None:
    """Overwrite the first floats of accessor ``index`` in ``blob``."""
    acc = doc["accessors"][index]
    view = doc["bufferViews"][acc["bufferView"]]
    start = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
    struct.pack_into(f"<{len(values)}f", blob, start, *values)


def gltf_cases() -> dict[str, tuple[bytes, list[str], str]]:
    """name → (GLB bytes, extra convert arguments, phrase of the error)."""
    doc, blob = glb_parts()
    prim = doc["meshes"][0]["primitives"][0]
    attrs = prim["attributes"]
    nodes = {n["name"]: k for k, n in enumerate(doc["nodes"])}
    cases: dict[str, tuple[bytes, list[str], str]] = {}

    def case(name, change, args=(), phrase=""):
        d, b = json.loads(json.dumps(doc)), bytearray(blob)
        change(d, b)
        cases[name] = (glb(d, bytes(b)), list(args), phrase)

    def set_(path, value):
        def change(d, b):
            target = d
            for key in path[:-1]:
                target = target[key]
            target[path[-1]] = value
        return change

    pos_view = doc["accessors"][attrs["POSITION"]]["bufferView"]
    case("stride_4096", set_(["bufferViews", pos_view, "byteStride"], 4096), phrase="byteStride")
    case("view_past_buffer", set_(["bufferViews", pos_view, "byteLength"], 1 << 30), phrase="past the end")
    case("node_cycle", lambda d, b: d["nodes"][nodes["Root"]]["children"].append(nodes["Armature"]),
         phrase="cycle")
    case("joint_own_child", lambda d, b: d["nodes"][nodes["Mid"]]["children"].append(nodes["Mid"]),
         phrase="its own child")
    case("bad_accessor_index", set_(["meshes", 0, "primitives", 0, "attributes", "POSITION"], 999),
         phrase="accessor 999")
    case("bad_buffer_view_index", set_(["accessors", attrs["POSITION"], "bufferView"], 999),
         phrase="bufferView 999")
    case("bad_buffer_index", set_(["bufferViews", pos_view, "buffer"], 7), phrase="buffer 7")
    case("bad_node_index", set_(["scenes", 0, "nodes"], [0, 99]), phrase="node 99")
    case("bad_mesh_index", set_(["nodes", nodes["body"], "mesh"], 5), phrase="mesh 5")
    case("bad_material_index", set_(["meshes", 0, "primitives", 0, "material"], 3), phrase="material 3")

    def bad_texture(d, b):
        d["materials"] = [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 4}}}]
        d["meshes"][0]["primitives"][0]["material"] = 0
    case("bad_texture_index", bad_texture, phrase="texture 4")
    case("component_type_5124", set_(["accessors", prim["indices"], "componentType"], 5124),
         phrase="componentType 5124")
    case("accessor_count_0", set_(["accessors", attrs["POSITION"], "count"], 0), phrase="count")
    case("no_skins", lambda d, b: d.pop("skins"), phrase="skin 0")

    def junk_uri(d, b):
        d["buffers"] = [{"byteLength": 64, "uri": "data:application/octet-stream;base64,@@@not base64@@@"}]
    case("junk_data_uri", junk_uri, phrase="data: URI")

    def joints_out_of_range(d, b):
        acc = d["accessors"][attrs["JOINTS_0"]]
        view = d["bufferViews"][acc["bufferView"]]
        struct.pack_into("<H", b, view.get("byteOffset", 0), 40)
    case("joints_out_of_range", joints_out_of_range, phrase="JOINTS_0")

    def index_out_of_range(d, b):
        acc = d["accessors"][prim["indices"]]
        view = d["bufferViews"][acc["bufferView"]]
        struct.pack_into("<I", b, view.get("byteOffset", 0), 100000)
    case("index_out_of_range", index_out_of_range, phrase="vertex")
    nan = float("nan")
    case("nan_position", lambda d, b: float_accessor(d, b, attrs["POSITION"], [nan]), phrase="POSITION")
    case("nan_normal", lambda d, b: float_accessor(d, b, attrs["NORMAL"], [0.0, nan]), phrase="NORMAL")
    case("huge_position", lambda d, b: float_accessor(d, b, attrs["POSITION"], [3e38]), phrase="POSITION")
    ibm = doc["skins"][0]["inverseBindMatrices"]
    case("nan_inverse_bind_matrix", lambda d, b: float_accessor(d, b, ibm, [nan]), phrase="inverseBindMatrices")
    case("singular_inverse_bind_matrix", lambda d, b: float_accessor(d, b, ibm, [0.0] * 16),
         phrase="inverse bind matrix")
    rotation_output = doc["animations"][0]["samplers"][0]["output"]
    case("zero_quaternion_key", lambda d, b: float_accessor(d, b, rotation_output, [0.0] * 4),
         phrase="zero-length")
    times = doc["animations"][0]["samplers"][0]["input"]

    def long_sampler(d, b):
        float_accessor(d, b, times, [0.0, 1.0, 2.0, 1e5])
        d["accessors"][times]["max"] = [1e5]
    case("sampler_key_at_1e5_s", long_sampler, phrase="100,000 frames")
    case("times_not_increasing", lambda d, b: float_accessor(d, b, times, [0.0, 0.5, 0.25, 0.75]),
         phrase="increasing")

    def all_weights_zero(d, b):
        for p in d["meshes"][0]["primitives"]:
            for key in ("WEIGHTS_0", "WEIGHTS_1"):
                if key in p["attributes"]:
                    acc = d["accessors"][p["attributes"][key]]
                    view = d["bufferViews"][acc["bufferView"]]
                    start = view.get("byteOffset", 0)
                    b[start:start + view["byteLength"]] = bytes(view["byteLength"])
    case("all_weights_zero", all_weights_zero, phrase="weight")

    def corrupt_image(d, b):
        junk = b"\x89PNG\r\n\x1a\n" + b"\x13" * 60
        view = len(d["bufferViews"])
        d["bufferViews"].append({"buffer": 0, "byteOffset": len(b), "byteLength": len(junk)})
        b.extend(junk)
        d["buffers"][0]["byteLength"] = len(b)
        d["images"] = [{"bufferView": view, "mimeType": "image/png"}]
        d["textures"] = [{"source": 0}]
        d["materials"] = [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}]
        d["meshes"][0]["primitives"][0]["material"] = 0
    case("corrupt_embedded_png", corrupt_image, phrase="images[0]")
    for fps in ("1e5", "inf", "0", "1e-9"):
        case(f"fps_{fps}", lambda d, b: None, ["--fps", fps], "--fps")
    return cases


def lab_cases(obj: str, xml: str, htr: str) -> dict[str, tuple[str, str]]:
    """file name → (text, phrase of the error): OBJ, weights and HTR files with one defect each."""
    first_v = obj.index("\nv ") + 1
    out = {
        "bare_v.obj": (obj[:first_v] + "v\n" + obj[first_v:], "'v' needs 3 numbers"),
        "bare_vt.obj": (obj.replace("\nv ", "\nvt\nv ", 1), "'vt' needs 2 numbers"),
        "face_index_2_pow_63.obj": (obj + "f 9223372036854775808 1 2\n", "index"),
        "huge_vertex.obj": (obj[:first_v] + "v 1e200 0 0\n" + obj[first_v:], "magnitude"),
        "mtl_is_a_folder.obj": ("mtllib folder.mtl\n" + obj, "is a folder"),
    }
    point = xml.index("<point", xml.index("<weights"))
    out["weights_index_999999999.xml"] = (xml[:point] + '<point index="999999999" value="0.5"/>' + xml[point:],
                                          "999999999")
    shape_point = xml.index("<point", xml.index("<shape"))
    out["shape_index_999999999.xml"] = (xml[:shape_point] + '<point index="999999999" value="0 0 0"/>'
                                        + xml[shape_point:], "999999999")
    out["weights_index_2_pow_63.xml"] = (xml[:point] + '<point index="9223372036854775808" value="0.5"/>'
                                         + xml[point:], "index")
    lines = htr.splitlines(keepends=True)
    header_end = next(k for k, line in enumerate(lines) if line.startswith("[SegmentNames"))

    def htr_with(key, value):
        return "".join(f"{key} {value}\n" if line.split()[:1] == [key] else line for line in lines[:header_end]) \
            + "".join(lines[header_end:])
    frame_start = next(k for k, line in enumerate(lines) if line.startswith("[Lower]"))
    no_frames = htr_with("NumFrames", "0")
    no_frames_lines = no_frames.splitlines(keepends=True)
    kept = [line for line in no_frames_lines[frame_start:] if line.startswith("[") or line.startswith("#")]
    out["num_frames_0.htr"] = ("".join(no_frames_lines[:frame_start] + kept), "NumFrames")
    out["num_segments_6_5.htr"] = (htr_with("NumSegments", "6.5"), "NumSegments")
    out["scale_factor_1e308.htr"] = (htr_with("ScaleFactor", "1e308"), "ScaleFactor")
    row = next(k for k in range(frame_start + 1, len(lines)) if lines[k][:1].isdigit())
    parts = lines[row].split()
    parts[1] = "1e200"
    out["huge_translation.htr"] = ("".join(lines[:row]) + "\t".join(parts) + "\n" + "".join(lines[row + 1:]), "magnitude")
    for name, value in (("bone_scale_0.htr", "0"), ("bone_scale_1e-308.htr", "1e-308")):
        parts = lines[row].split()
        parts[7] = value
        out[name] = ("".join(lines[:row]) + "\t".join(parts) + "\n" + "".join(lines[row + 1:]), "BoneScaleFactor")
    return out


SCRIPTS = {  # input scripts that are not UTF-8 text: name → bytes
    "script_junk.txt": bytes(range(128, 256)) * 2,
    "script_latin1.txt": "hold W 1.0\n# caf\u00e9 au lait\ntap J\n".encode("latin-1"),
    "script_utf16.txt": "hold W 1.0\ntap J\n".encode("utf-16"),
}


def build() -> dict[str, bytes]:
    """Every corpus file (name → bytes), ``cases.json`` included."""
    obj, xml, htr = lab_texts()
    files: dict[str, bytes] = {"good.obj": obj.encode(), "good_weights.xml": xml.encode(), "good.htr": htr.encode()}
    cases = []
    for name, (data, args, phrase) in gltf_cases().items():
        model = f"{name}.glb" if not args else "good.glb"  # a bad option needs no file of its own
        files[model] = data
        cases.append({"args": ["convert", f"{{bad}}/{model}", "--out", "{out}", *args],
                      "names": f"{name}.glb" if not args else args[0], "phrase": phrase})
    for file_name, (text, phrase) in lab_cases(obj, xml, htr).items():
        files[file_name] = text.encode()
        suffix = Path(file_name).suffix
        if suffix == ".obj":
            args = ["pose", "--obj", f"{{bad}}/{file_name}", *LAB, "--frame", "0", "--out", "{out}/p.obj"]
        elif suffix == ".xml":
            args = ["pose", "--obj", "{bad}/good.obj", "--weights", f"{{bad}}/{file_name}", "--htr",
                    "{bad}/good.htr", "--frame", "0", "--out", "{out}/p.obj"]
        else:
            args = ["pose", "--obj", "{bad}/good.obj", "--weights", "{bad}/good_weights.xml", "--htr",
                    f"{{bad}}/{file_name}", "--frame", "0", "--out", "{out}/p.obj"]
        cases.append({"args": args, "names": file_name, "phrase": phrase})
        cases.append({"args": ["info", f"{{bad}}/{file_name}"], "names": file_name, "phrase": phrase})
    cases.append({"args": ["validate", "--weights-points", "--weights", "{bad}/shape_index_999999999.xml",
                           "--htr", "{bad}/good.htr"], "names": "shape_index_999999999.xml", "phrase": "999999999"})
    cases.append({"game": True, "args": ["--headless", "--frames", "1", "--gltf", "{bad}/corrupt_embedded_png.glb"],
                  "names": "corrupt_embedded_png.glb", "phrase": "images[0]"})
    cases.append({"game": True, "args": ["--headless", "--frames", "1", "--obj", "{bad}/good.obj", "--weights",
                                         "{bad}/good_weights.xml", "--htr", "{bad}/num_frames_0.htr"],
                  "names": "num_frames_0.htr", "phrase": "NumFrames"})
    for name, data in SCRIPTS.items():
        files[name] = data
        cases.append({"game": True, "args": ["--headless", "--frames", "1", "--script", f"{{bad}}/{name}"],
                      "names": name, "phrase": "is UTF-8 text"})
    for grid in ("grid:²", "grid:2000000", "grid:-5"):
        cases.append({"args": ["export", grid, "--gltf", "{out}/g.glb"], "names": grid, "phrase": "whole number"})
    files["cases.json"] = (json.dumps(cases, indent=1) + "\n").encode()
    return files


def write(folder: Path = BAD) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    for old in folder.iterdir():
        if old.is_file():
            old.unlink()
    (folder / "folder.mtl").mkdir(exist_ok=True)
    (folder / "folder.mtl" / ".keep").write_text("an MTL name that is a folder\n")
    for name, data in build().items():
        (folder / name).write_bytes(data)


if __name__ == "__main__":
    write()
    print(f"wrote {BAD}")
