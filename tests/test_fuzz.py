"""Random bytes and random mutations of valid files: each reader reads them or raises FormatError."""

import warnings

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from engine.errors import FormatError
from engine.formats.htr import parse_htr
from engine.formats.obj import parse_obj
from engine.formats.weights import parse_weights
from tests.test_htr import SMALL as HTR
from tests.test_obj import CUBE_PIECES as OBJ
from tests.test_weights import SMALL as XML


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
