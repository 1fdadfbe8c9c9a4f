"""The benchmarks as instruments: a search that finds what fits, and a timing that sees a slower kernel."""

from __future__ import annotations

import numpy as np
import pytest

from engine.cli.crowd_search import largest_within


def test_the_crowd_search_returns_the_limit_when_everything_fits_and_the_edge_when_not():
    assert largest_within(lambda n: 1.0, limit=40_000) == (40_000, 1.0)
    calls = []

    def linear(n: int) -> float:
        calls.append(n)
        return n * 0.01  # 16.67 ms at 1,667

    n, ms = largest_within(linear, limit=40_000)
    assert 1_610 <= n <= 1_667 and ms <= 1000 / 60 and linear(n + 60) > 1000 / 60
    assert largest_within(lambda n: 100.0) == (0, 0.0)  # not even the first size fits
    off_by_one = largest_within(lambda n: 16.0 if n <= 1_000 else 17.0, limit=40_000)
    assert 970 <= off_by_one[0] <= 1_000


def table(text: str, width: int) -> list[list[str]]:
    """The rows of a printed table that have ``width`` cells between its bars, each cell stripped."""
    rows = ([c.strip() for c in line.split("|")] for line in text.splitlines())
    return [cells for cells in rows if len(cells) == width]


def weights_rows(capsys) -> dict[int, float]:
    from engine.cli.bench_weights import run_weights
    run_weights(levels=1)
    return {int(c[0].replace(",", "")): float(c[2]) for c in table(capsys.readouterr().out, 3)
            if c[0].replace(",", "").isdigit()}


@pytest.mark.slow
def test_the_weights_benchmark_prints_its_rows_and_sees_a_slower_solver(capsys, monkeypatch):
    import time

    import engine.skinning.auto_weights as auto_weights
    rows = weights_rows(capsys)
    assert set(rows) == {4_930, 19_690} and all(seconds > 0 for seconds in rows.values())
    solve = auto_weights.compute_weights

    def slowed(*args, **kw):  # a second more: far past how much a loaded machine moves a solve of about one
        time.sleep(1.0)
        return solve(*args, **kw)
    monkeypatch.setattr(auto_weights, "compute_weights", slowed)
    slow = weights_rows(capsys)
    monkeypatch.undo()
    again = weights_rows(capsys)  # the quicker of two, as this machine's speed moves between runs
    quick = {n: min(rows[n], again[n]) for n in rows}
    # the second shows whole on the small mesh (0.1 s a solve); on the large one (1 s, which a loaded machine moves by
    # a third) at least half of it
    assert slow[4_930] >= quick[4_930] + 0.8 and slow[19_690] >= quick[19_690] + 0.5, (rows, again, slow)


@pytest.mark.slow
def test_each_deliberate_fault_is_caught_by_the_tests_that_guard_it(tmp_path):
    """Five faults (tests/mutations.py), each applied to a copy of the project: its guarding tests must fail."""
    from tests.mutations import MUTATIONS, caught
    for k, mutation in enumerate(MUTATIONS):
        failed, tail = caught(mutation, tmp_path / str(k))
        assert failed, f"{mutation.name}: the tests passed with the fault in\n{tail}"


def budget_rows(text: str) -> dict[str, float]:
    return {c[0]: float(c[1]) for c in table(text, 2) if c[1].replace(".", "").isdigit()}


@pytest.mark.slow
@pytest.mark.render
def test_the_games_profile_prints_the_frame_by_system_and_its_parts_add_up(tmp_path):
    from tests.test_game import run_game
    run = run_game(tmp_path, "--npcs", "6", "--frames", "40", "--fps", "60", "--input", "hold W 1", "--profile")
    rows = budget_rows(run.stdout)
    parts = ["movement", "animation", "foot IK", "look at", "other components", "skinning and upload"]
    assert set(parts) <= set(rows) and "frame (the sum)" in rows, run.stdout
    assert all(rows[p] >= 0 for p in parts) and rows["movement"] > 0 and rows["animation"] > 0
    # the medians of the parts need not add up to the median of the sums, but they come near it
    assert 0.5 * rows["frame (the sum)"] <= sum(rows[p] for p in parts) <= 1.5 * rows["frame (the sum)"]
    assert "GL draw (not in the frame" in run.stdout


def test_a_scene_frame_sees_a_slower_system(monkeypatch):
    """The scene benchmark's frame is what the systems cost: a movement system made slower shows in its row and in
    the frame."""
    import time

    from engine.gameplay.frame_budget import step_frame
    from engine.gameplay.input import parse_script
    from engine.gameplay.movement import MovementSystem
    from engine.gameplay.playable import build_scene
    from game.scenes import SAMPLE_SCENE

    def frames(game, n=20):
        return [step_frame(game) for _ in range(n)]

    game = build_scene(SAMPLE_SCENE, npcs=4, script=parse_script("hold W 5"))
    frames(game, 10)
    quick = np.median([f["movement"] for f in frames(game)])
    real = MovementSystem.step_batch
    monkeypatch.setattr(MovementSystem, "step_batch", lambda self, m, dt: (time.sleep(0.004), real(self, m, dt)))
    slowed = frames(game)
    assert np.median([f["movement"] for f in slowed]) > quick + 3.5
    assert all(abs(f["frame"] - sum(f[p] for p in f if p != "frame")) < 1e-9 for f in slowed)


@pytest.mark.slow
def test_the_scene_benchmark_finds_what_fits_on_both_paths_with_its_json(tmp_path):
    import json
    import subprocess
    import sys

    from tests.conftest import ROOT
    run = subprocess.run([sys.executable, "-m", "engine", "bench", "--scene-max", "--scene-counts", "4", "--frames",
                          "5", "--json"], capture_output=True, text=True, cwd=ROOT, timeout=1800)
    if run.returncode != 0 and "headless OpenGL context" in run.stderr:
        pytest.skip(run.stderr.strip())
    assert run.returncode == 0, run.stderr
    result = json.loads(run.stdout.strip().splitlines()[-1])
    assert set(result["scene_max"]) == {"palette", "gpu"} and all(n >= 8 for n in result["scene_max"].values())
    assert all(ms <= 1000 / 60 for ms in result["ms_at_max"].values())
    assert set(result["parts_ms"]["palette"]["4 NPCs"]) >= {"movement", "animation", "frame"}
    assert "NPCs, " in run.stderr  # each trial said as it ends


@pytest.mark.slow
def test_the_morph_benchmark_prints_both_paths_and_sees_a_slower_morph_pass(capsys, monkeypatch):
    import time

    import engine.skinning.skinned_game_object as character_module
    from engine.cli.bench_morphs import run_morphs
    plain = run_morphs([50], repeat=20)
    table = capsys.readouterr().out
    assert {key for key in plain} == {("palette", 0), ("palette", 50), ("gpu", 0), ("gpu", 50)}
    assert "gpu path's CPU side    |      50 |" in table and all(t > 0 for t in plain.values())
    kernel = character_module.morphed_blend  # (what the palette path runs while the weights change)

    def slowed(*args):
        time.sleep(0.001)
        kernel(*args)

    monkeypatch.setattr(character_module, "morphed_blend", slowed)
    slow = run_morphs([50], repeat=5)
    assert slow[("palette", 50)] > plain[("palette", 50)] + 0.0008  # the table moves with the morph pass
    assert slow[("palette", 0)] < plain[("palette", 0)] + 0.0005   # (and not without morphs)


@pytest.mark.slow
def test_the_weights_comparison_prints_the_engine_and_blender_beside_it(capsys, monkeypatch, tmp_path):
    import shutil

    import engine.cli.bench_weights as bench_weights
    sample = bench_weights.weights_files(tmp_path)[:1]
    monkeypatch.setattr(bench_weights, "weights_files", lambda folder: sample)
    rows = bench_weights.run_weights_vs_blender()
    table = capsys.readouterr().out
    clips = ["guy_idle", "guy_walk", "guy_run", "guy_jab", "guy_wave"]  # (each clip, not only the first: a copy each)
    assert [row["clip"] for row in rows] == clips and all(row["file"] == "guy.glb" for row in rows)
    assert all(row["ours"]["unweighted"] == 0 and 0 < row["ours"]["mean"] < 1.0 for row in rows)
    assert rows[2]["ours"]["mean"] > rows[0]["ours"]["mean"]  # (the run moves more than the idle: another clip)
    assert "guy.glb" in table and "| guy_run        | engine  |" in table
    if shutil.which("blender") and bench_weights.BLENDER_SCRIPT.exists():
        assert all(row["blender"]["vertices"] > 0 for row in rows) and "| blender |" in table
        assert rows[2]["blender"]["err_mean"] > rows[0]["blender"]["err_mean"]  # (Blender measured the run too)
    else:
        assert "not here (apt-get install blender)" in table


@pytest.mark.slow
def test_the_physics_benchmark_prints_both_engines_and_the_scene_and_sees_a_slower_step(capsys, monkeypatch):
    import time

    import mujoco

    from engine.cli import bench_physics
    plain = bench_physics.run_physics()
    table = capsys.readouterr().out
    assert "MuJoCo     |" in table and "8 ragdolls falling" in table and "one knocked down" in table
    assert plain["crowd_movement_ms"] > 0 and plain["crowd_one_down_movement_ms"] > 0
    assert plain["mujoco"][1] < 1.0 and 0 < plain["scene_ms"] < plain["ragdolls_ms"]  # (stacks stand; limp costs more)
    if plain["bullet"] is not None:
        assert "Bullet     |" in table and plain["bullet"][0] > 0
    step = mujoco.mj_step
    again = bench_physics.scene_physics_ms(frames=20, ragdolls=False)  # (as the slowed one is measured, just before)

    def slowed(*args, **kw):
        time.sleep(0.005)
        return step(*args, **kw)

    monkeypatch.setattr(mujoco, "mj_step", slowed)
    # (5 ms more a step, seen as more than 3: a busy machine's noise in the plain figures stays under 2 ms)
    assert bench_physics.scene_physics_ms(frames=20, ragdolls=False) > min(plain["scene_ms"], again) + 3.0


@pytest.mark.slow
def test_the_first_run_table_times_the_first_word_and_the_end_of_each_command(capsys, tmp_path):
    import sys

    from engine.cli.bench_first_run import commands, run_first_runs
    late = [sys.executable, "-c", "import time; time.sleep(0.6); print('late', flush=True); time.sleep(0.4)"]
    table = commands(tmp_path)
    assert set(table) >= {"convert (glTF)", "pose", "validate", "export", "retarget", "weights"}
    rows = run_first_runs({"retarget": table["retarget"], "a late word": late})
    printed = capsys.readouterr().out
    assert "| first line s |" in printed and "a late word" in printed
    assert rows["retarget"]["code"] == 0 and rows["retarget"]["first_line"].startswith("reading ")  # (its notice)
    assert 0.6 <= rows["a late word"]["first_line_s"] < rows["a late word"]["total_s"]
    assert rows["a late word"]["total_s"] >= 1.0 and rows["a late word"]["first_line"] == "late"


@pytest.mark.slow
@pytest.mark.render
def test_the_crowd_frame_sees_a_slower_skinning_pass_and_the_bounds_are_this_machines(monkeypatch):
    """The crowd benchmark's frame, its palette scaling and its two bounds, run for real on a small crowd."""
    import time

    import numba

    from engine.cli import bench_crowd
    from engine.rendering.context import headless_context
    from engine.skinning.crowd import Crowd
    from engine.skinning.sample import load_sample
    window = headless_context()
    try:
        data = load_sample().data
        before = bench_crowd.frame_ms(data, 4, "palette", 20)
        draw = Crowd.draw
        monkeypatch.setattr(Crowd, "draw", lambda self: (time.sleep(0.003), draw(self)))
        slow = bench_crowd.frame_ms(data, 4, "palette", 20)
        monkeypatch.undo()
        quick = min(before, bench_crowd.frame_ms(data, 4, "palette", 20))  # the quicker of two: the machine's speed moves
        assert slow > quick + 2.5, (before, slow, quick)  # 3 ms slower: it shows
        scaling = bench_crowd.palette_scaling(data, 4, 5)
        assert set(scaling) == {"1", str(numba.config.NUMBA_NUM_THREADS)} and all(ms > 0 for ms in scaling.values())
        assert numba.get_num_threads() == numba.config.NUMBA_NUM_THREADS  # (put back after)
    finally:
        window.close()
    assert 1e8 < bench_crowd.fma_bound() < 1e12  # multiply-adds a second a thread: a CPU's, not a clock's error
    assert 1e8 < bench_crowd.copy_bound() < 1e12  # bytes a second


@pytest.mark.slow
def test_the_peers_own_crowds_run_for_real_and_return_the_limit_when_it_fits():
    """raylib's and Panda3D's crowds in their child processes, on the sample, up to 4 characters."""
    from engine.cli.bench_peers import peer_crowds
    from engine.skinning.sample import load_sample
    for module in ("pyray", "panda3d"):  # .[test] installs both: a missing peer is a broken install, not a skip
        __import__(module)
    peers = peer_crowds(["raylib", "panda3d"], load_sample().data, frames=3, limit=4)
    for name in ("raylib", "panda3d"):
        # (4 fit on an idle machine; a loaded one may hold fewer: the search's own test checks the limit is returned)
        assert 1 <= peers[name]["crowd_max"] <= 4 and 0 < peers[name]["ms"] <= 1000 / 60, (name, peers[name])


def obj_rows(capsys, triangles: int) -> dict[str, float]:
    from engine.cli.bench_obj import run_obj
    run_obj(triangles)
    return {c[0]: float(c[1]) for c in table(capsys.readouterr().out, 3) if c[1].replace(".", "").isdigit()}


def test_the_obj_benchmark_times_both_readers_and_sees_a_slower_one(capsys, monkeypatch):
    import time

    import engine.cli.bench_obj as bench_obj
    rows = obj_rows(capsys, 20_000)
    assert set(rows) == {"engine.formats.obj.read_obj", "trimesh.load (process=False)"}  # trimesh: .[test] has it
    read = bench_obj.read_obj
    monkeypatch.setattr(bench_obj, "read_obj", lambda *a, **kw: (time.sleep(0.2), read(*a, **kw))[1])
    slow = obj_rows(capsys, 20_000)
    assert slow["engine.formats.obj.read_obj"] > rows["engine.formats.obj.read_obj"] + 0.18
    assert slow["trimesh.load (process=False)"] < rows["trimesh.load (process=False)"] + 0.1  # (the peer's row is its own)


@pytest.mark.slow
@pytest.mark.render
def test_the_render_benchmark_prints_every_row_and_its_draw_holds_the_gpu_paths_skinning(capsys):
    from engine.cli.bench_render import run_render
    run_render(2)
    rows = {c[0]: [float(v) if v[:1].isdigit() else None for v in c[1:]] for c in table(capsys.readouterr().out, 6)
            if c[1].isdigit()}
    assert set(rows) == {"tree", "palette", "gpu", "scene palette", "scene gpu", "crowd palette", "crowd gpu"}
    for name, (fps, skin, _upload, draw, frame) in rows.items():
        assert frame >= skin + draw - 0.05 and abs(fps - 1000 / frame) <= 1, name  # (the parts within the frame)
    # on the gpu path the shader skins inside the draw: it takes more than its CPU side's pose and palette
    assert rows["gpu"][3] > rows["gpu"][1] and rows["crowd gpu"][3] > rows["crowd gpu"][1]
