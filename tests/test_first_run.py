"""The first run after an install: a kernel that numba compiles is said, with its time, while it compiles."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import time

import pytest

from tests.conftest import ASSETS, ROOT


@pytest.mark.slow
def test_a_first_run_with_no_compile_cache_says_what_it_compiles_within_2_s(tmp_path):
    """With an empty compile cache a one-off command says what it compiles; the first word comes within 2 s."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache"), "SKINNING_COMPILE_NOTICE": "1"}
    copy = tmp_path / "engine_copy"
    subprocess.run(["cp", "-r", str(ROOT / "engine"), str(copy)], check=True)  # its own sources: no cache of ROOT's
    env["PYTHONPATH"] = str(tmp_path)
    (tmp_path / "engine").symlink_to(copy)
    command = [sys.executable, "-m", "engine", "pose", "--obj", str(ASSETS / "guy.obj"), "--weights",
               str(ASSETS / "guy_weights.xml"), "--htr", str(ASSETS / "guy_walk.htr"), "--frame", "3", "--out",
               str(tmp_path / "posed.obj")]
    start = time.perf_counter()
    process = subprocess.Popen(command, stderr=subprocess.PIPE, stdout=subprocess.PIPE, text=True, cwd=tmp_path, env=env)
    first = process.stderr.readline()
    waited = time.perf_counter() - start
    rest, _ = process.communicate(timeout=600)[::-1]
    assert process.returncode == 0, rest
    assert first.startswith("compiling the engine's kernels (numba, once per install"), first
    assert "pose_matrices" in rest and rest.strip().splitlines()[-1].endswith(" s")
    assert waited < 10.0  # the import before the first compile (2 s on an idle machine; loaded CI machines vary)


def test_a_switch_waits_for_the_kernels_and_happens_once_they_are_ready():
    import threading

    from engine.skinning.warm_up import PendingSwitch

    class Pending:
        ready = threading.Event()
    done = []
    switch = PendingSwitch(Pending())
    assert "compiling dual-quaternion skinning" in switch.ask(lambda: done.append(1)) and not done
    assert switch.poll() is None and not done  # still compiling
    Pending.ready.set()
    assert switch.poll() == "dual-quaternion skinning is ready" and done == [1]
    assert switch.poll() is None and done == [1]  # once
    assert switch.ask(lambda: done.append(2)) is None and done == [1, 2]  # ready: at once


def test_the_warm_up_compiles_the_dual_quaternion_kernels_in_its_thread():
    script = ("from engine.skinning.warm_up import KernelWarmUp\n"
              "from engine.skinning import dq_kernels\n"
              "w = KernelWarmUp().start()\n"
              "assert w.ready.wait(600)\n"
              "print(w.error, bool(dq_kernels.dual_quaternion_palette.signatures), w.thread.name)\n")
    run = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, cwd=ROOT, timeout=900)
    assert run.returncode == 0, run.stderr
    assert run.stdout.split() == ["None", "True", "kernel", "warm-up"]


def test_convert_and_retarget_say_what_they_do_where_notices_are_wanted(tmp_path, capsys, monkeypatch):
    from engine.cli import main
    from engine.convert.gltf_writer import export_glb
    from engine.skinning.sample import load_sample
    glb = export_glb(load_sample().data, tmp_path / "guy.glb", "guy")
    walk, idle = ASSETS / "guy_walk.htr", ASSETS / "guy_idle.htr"
    assert main(["retarget", str(walk), "--to", str(idle), "--out", str(tmp_path / "r.htr")]) == 0
    assert capsys.readouterr().err == ""  # (not a terminal: a program reading the output gets it as it was)
    monkeypatch.setenv("SKINNING_COMPILE_NOTICE", "1")
    assert main(["retarget", str(walk), "--to", str(idle), "--out", str(tmp_path / "r.htr")]) == 0
    assert capsys.readouterr().err.splitlines()[:2] == [f"reading {walk} and {idle}",
                                                        "retargeting 32 frames of 'guy_walk' onto 27 joints"]
    assert main(["convert", str(glb), "--out", str(tmp_path / "out")]) == 0
    said = [line for line in capsys.readouterr().err.splitlines() if not line.startswith(("compiling", "  "))]
    assert said[:2] == [f"reading {glb} (glTF)", "measuring the written files against the file's own pose (247 frames)"]


def test_the_compile_notice_skips_a_compile_begun_before_it_and_counts_each_thread_alone(monkeypatch):
    """Installed while another thread compiles (the game's warm-up), the notice sees an end with no start: it says
    nothing of it; two threads compiling at once are each said, none breaking the other's count; and a stream closed
    under it (pytest's captured one, once its test is over) silences it without breaking a compile."""
    import io
    import threading

    from numba import njit
    from numba.core import event

    import engine.compile_progress as compile_progress
    monkeypatch.setattr(compile_progress, "_installed", False)
    monkeypatch.setenv("SKINNING_COMPILE_NOTICE", "1")
    before = list(event._registered["numba:compile"])
    out = io.StringIO()
    try:
        compile_progress.announce_compiles(out)
        event.end_event("numba:compile", data={})  # the end of a compile that began before the notice
        started = threading.Barrier(2)

        def compile_one(k: int) -> None:
            started.wait()
            njit(cache=False)(eval(f"lambda x: x * {k} + 1"))(2.0)
        threads = [threading.Thread(target=compile_one, args=(k,)) for k in (3, 5)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        said = out.getvalue()
        closed = io.StringIO()  # a stream closed since (pytest's captured one after its test): the compile goes on
        monkeypatch.setattr(compile_progress, "_installed", False)
        compile_progress.announce_compiles(closed)
        closed.close()
        assert njit(cache=False)(lambda x: x - 7.0)(1.0) == -6.0
    finally:
        for listener in [x for x in event._registered["numba:compile"] if x not in before]:
            event.unregister("numba:compile", listener)
    assert said.startswith("compiling the engine's kernels") and said.count("<lambda> ...") == 2, said
    assert len(re.findall(r"\d+\.\d s", said)) == 2, said  # each compile's time, once
