"""Random bytes and random mutations of valid files: each reader reads them or raises FormatError, in process
and, with convert, in a child process whose crashes, hangs and runaway allocations fail the test."""

import json
import os
import re
import resource
import select
import shutil
import struct
import subprocess
import sys
import tempfile
import warnings
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from engine.errors import FormatError
from engine.formats.htr import parse_htr
from engine.formats.obj import parse_obj
from engine.formats.weights import parse_weights
from tests.bad_corpus import glb, glb_parts
from tests.conftest import ROOT, SHARED
from tests.test_htr import SMALL as HTR
from tests.test_obj import CUBE_PIECES as OBJ
from tests.test_weights import SMALL as XML

pytestmark = pytest.mark.slow  # fuzzing: run by .ci/run


def reads_or_format_error(parse, data):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            parse(data)
        except FormatError:
            pass


def mutations(seed: bytes):
    edit = st.tuples(st.integers(0, len(seed)), st.integers(0, 12), st.binary(max_size=12))

    def apply(edits):
        data = seed
        for pos, cut, insert in edits:
            data = data[:pos] + insert + data[pos + cut:]
        return data

    tokens = st.sampled_from([b" ", b"\n", b"/", b"-", b"0", b"1e999", b"nan", b"[", b"]", b"<", b'"', b"#", b"f",
                              b"v", b"GLOBAL", b"-3", b"99"])
    token_edit = st.tuples(st.integers(0, len(seed)), st.integers(0, 4), tokens)
    return st.lists(st.one_of(edit, token_edit), min_size=1, max_size=6).map(apply)


fuzz = settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@fuzz
@given(st.one_of(st.binary(max_size=400), mutations(OBJ)))
def test_obj_reader(data):
    reads_or_format_error(lambda d: parse_obj(d, "fuzz.obj", load_materials=False), data)


@fuzz
@given(st.one_of(st.binary(max_size=400), mutations(HTR.encode())))
def test_htr_reader(data):
    reads_or_format_error(lambda d: parse_htr(d.decode("utf-8", "replace"), "fuzz.htr"), data)


@fuzz
@given(st.one_of(st.binary(max_size=400), mutations(XML)))
def test_weights_reader(data):
    reads_or_format_error(lambda d: parse_weights(d, "fuzz.xml"), data)


# -- the readers and convert in a child process: a crash, hang or runaway allocation fails the test ----------

class Worker:
    """``tests.reader_worker`` under an address-space limit; :meth:`ask` sends one file and waits for the answer. Its
    scratch files, and the worker's, live in ``folder`` (pytest's temporary folder, which keeps a failing input)."""

    def __init__(self, folder: Path):
        self.process, self.folder = None, folder

    def start(self):
        from tests.test_bad_corpus import MEMORY_LIMIT

        def limit():
            resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT, MEMORY_LIMIT))
        self.process = subprocess.Popen([sys.executable, "-m", "tests.reader_worker"], cwd=ROOT, text=True,
                                        env={**os.environ, "TMPDIR": str(self.folder)}, stdin=subprocess.PIPE,
                                        stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, preexec_fn=limit)

    def ask(self, kind: str, data: bytes, suffix: str, timeout: float = 30.0) -> dict:
        if self.process is None or self.process.poll() is not None:
            self.start()
        folder = Path(tempfile.mkdtemp(dir=self.folder))
        path = folder / f"fuzz{suffix}"
        path.write_bytes(data)
        try:
            self.process.stdin.write(f"{kind} {path}\n")
            self.process.stdin.flush()
            ready, _, _ = select.select([self.process.stdout], [], [], timeout)
            line = self.process.stdout.readline() if ready else ""
            if not line:
                code = self.process.poll()
                self.stop()
                saved = Path(tempfile.mkdtemp(prefix="fuzz_failure_", dir=self.folder)) / path.name
                saved.write_bytes(data)
                pytest.fail(f"{kind}: the reader {'hung' if code is None else f'died (exit {code})'} on {saved}")
            return json.loads(line)
        finally:
            shutil.rmtree(folder, ignore_errors=True)

    def stop(self):
        if self.process is not None:
            self.process.kill()
            self.process.communicate()  # waits and closes the pipes
            self.process = None


@pytest.fixture(scope="module")
def worker(tmp_path_factory):
    w = Worker(tmp_path_factory.mktemp("fuzz"))
    yield w
    w.stop()


def read_or_refused(worker: Worker, kind: str, data: bytes, suffix: str) -> None:
    answer = worker.ask(kind, data, suffix)
    assert answer["result"] in ("read", "refused"), answer
    if answer["result"] == "refused":
        assert not answer["left_output"], answer
        assert "fuzz" in answer["message"], answer  # the error names the file


def glb_mutations():
    """The bar rig's GLB with JSON values replaced by odd ones and bytes of its binary chunk overwritten."""
    doc, blob = glb_parts()
    paths = []

    def walk(value, path):
        if isinstance(value, dict):
            for k, v in value.items():
                walk(v, path + [k])
        elif isinstance(value, list):
            for k, v in enumerate(value):
                walk(v, path + [k])
        paths.append(path)
    walk(doc, [])
    odd = st.sampled_from([-1, 0, 1, 2, 3, 4, 7, 255, 4096, 99999, 2**31, 2**63, 1e308, -1e308, 0.5, "x", None, [],
                           [0, 0], {}, 5124, 5126, "MAT4", "SCALAR", "CUBICSPLINE", "data:;base64,@@"])
    json_edit = st.tuples(st.just("json"), st.integers(0, len(paths) - 1), odd)
    blob_edit = st.tuples(st.just("blob"), st.integers(0, len(blob) - 4),
                          st.sampled_from([b"\x00\x00\xc0\x7f", b"\x00\x00\x80\x7f", b"\xff\xff\xff\xff",
                                           b"\x00\x00\x00\x00", b"\x00\x00\x80\x3f", b"\x00\x00\x7f\x7f"]))

    def apply(edits):
        d, b = json.loads(json.dumps(doc)), bytearray(blob)
        for kind, where, value in edits:
            if kind == "blob":
                b[where:where + 4] = value
                continue
            path = paths[where]
            if not path:
                continue
            target = d
            try:
                for key in path[:-1]:
                    target = target[key]
                target[path[-1]] = value
            except (KeyError, IndexError, TypeError):
                pass
        return glb(d, bytes(b))
    return st.lists(st.one_of(json_edit, blob_edit), min_size=1, max_size=4).map(apply)


child = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                       HealthCheck.function_scoped_fixture])


@child
@given(data=glb_mutations())
def test_convert_in_a_child_process(worker, data):
    read_or_refused(worker, "convert", data, ".glb")


@child
@given(data=st.one_of(mutations(OBJ), mutations(HTR.encode()), mutations(XML)), kind=st.sampled_from(["obj", "htr",
                                                                                                    "weights"]))
def test_lab_readers_in_a_child_process(worker, data, kind):
    read_or_refused(worker, kind, data, {"obj": ".obj", "htr": ".htr", "weights": ".xml"}[kind])


FBX = SHARED / "fbx"
FBX_SEEDS = ("maya_mixed_inherit_mode_7700_ascii.fbx", "blender_279_sausage_6100_ascii.fbx",
             "maya_kenney_character_7700_binary.fbx", "blender_279_sausage_7400_binary.fbx")


def fbx_mutations():
    """A shared FBX (ASCII or binary) with numbers replaced by odd ones (ASCII) or 8 bytes overwritten by the bytes of
    NaN, infinity, 1e308 or huge integers (binary): what the reader must refuse in one line, or read."""
    seeds = [(FBX / name).read_bytes() for name in FBX_SEEDS]
    odd = st.sampled_from([b"nan", b"inf", b"-inf", b"1e308", b"-1", b"0", b"99999", b"2147483648", b"", b",", b"-"])
    doubles = st.sampled_from([struct.pack("<d", v) for v in (float("nan"), float("inf"), 1e308, -1e308, 0.0)]
                              + [struct.pack("<q", v) for v in (-1, 2**40, 2**62)])

    def ascii_edit(data: bytes, draw) -> bytes:
        numbers = [m.span() for m in re.finditer(rb"-?[0-9][0-9.e+-]*", data)]
        for _ in range(draw(st.integers(1, 4))):
            a, b = numbers[draw(st.integers(0, len(numbers) - 1))]
            data = data[:a] + draw(odd) + data[b:]
            numbers = [m.span() for m in re.finditer(rb"-?[0-9][0-9.e+-]*", data)]
        return data

    @st.composite
    def mutated(draw):
        data = seeds[draw(st.integers(0, len(seeds) - 1))]
        if data.startswith(b"Kaydara FBX Binary"):
            for _ in range(draw(st.integers(1, 4))):
                at = draw(st.integers(27, len(data) - 8))
                data = data[:at] + draw(doubles) + data[at + 8:]
            return data
        return ascii_edit(data, draw)
    return mutated()


fbx_child = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                           HealthCheck.function_scoped_fixture])


@pytest.mark.skipif(not (FBX / "README.md").exists(), reason="no shared FBX files (set SKINNING_SHARED)")
@fbx_child
@given(data=st.deferred(fbx_mutations))
def test_convert_fbx_mutations_in_a_child_process(worker, data):
    read_or_refused(worker, "convert_fbx", data, ".fbx")
