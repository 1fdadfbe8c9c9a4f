"""``bench --only physics``: the physics engines side by side, and the physics of a playable scene.

1. MuJoCo and Bullet (``pybullet``) on the same bodies, in the same run: 20 boxes of 40 cm (5 kg) in four stacks of
   five on the ground and 8 upright capsules, stepped at 240 Hz, four steps a 60 Hz frame, for 5 s: milliseconds a
   frame (median of the frames) and how far the stacked boxes drift (a stable solver leaves them standing).
2. The sample scene with 8 NPCs and 20 dynamic boxes dropped among them: the physics system's milliseconds a frame
   (median), from the scene's profile, with the NPCs walking, and with all 8 knocked down at once (8 ragdolls).
3. The same scene with 300 NPCs: the movement system's milliseconds a frame with all walking, and with one knocked
   down (a character whose controller is off must not make the others step one by one).
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

STACKS, PER_STACK, CAPSULES, FRAMES = 4, 5, 8, 300


def _mujoco() -> tuple[float, float]:
    import mujoco
    boxes = [f'<body pos="{s:.3f} {0.2 + 0.4 * k + 0.001:.3f} 0"><freejoint/><geom type="box" size="0.2 0.2 0.2" '
             f'mass="5" friction="0.8"/></body>' for s in range(STACKS) for k in range(PER_STACK)]
    capsules = [f'<body mocap="true" pos="{0.6 * c - 2:.3f} 0 2"><geom type="capsule" fromto="0 0.3 0 0 1.5 0" '
                f'size="0.3"/></body>' for c in range(CAPSULES)]
    model = mujoco.MjModel.from_xml_string(
        f'<mujoco><option timestep="{1 / 240}" gravity="0 -9.81 0"/><worldbody><geom type="plane" size="0 0 1" '
        f'quat="0.70710678 -0.70710678 0 0" friction="0.8"/>{"".join(boxes + capsules)}</worldbody></mujoco>')
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    start = data.xpos[1:1 + STACKS * PER_STACK].copy()
    times = []
    for _ in range(FRAMES):
        t = time.perf_counter()
        mujoco.mj_step(model, data, nstep=4)
        times.append(time.perf_counter() - t)
    drift = np.linalg.norm(data.xpos[1:1 + STACKS * PER_STACK] - start, axis=1).max()
    return float(np.median(times)) * 1000, float(drift) * 100


def _bullet() -> tuple[float, float] | None:
    try:
        import pybullet as p
    except ImportError:
        return None
    client = p.connect(p.DIRECT)
    try:
        p.setGravity(0, -9.81, 0, physicsClientId=client)
        p.setTimeStep(1 / 240, physicsClientId=client)
        p.createMultiBody(0, p.createCollisionShape(p.GEOM_PLANE, planeNormal=[0, 1, 0], physicsClientId=client),
                          physicsClientId=client)
        shape = p.createCollisionShape(p.GEOM_BOX, halfExtents=[0.2, 0.2, 0.2], physicsClientId=client)
        boxes = [p.createMultiBody(5, shape, basePosition=[s, 0.2 + 0.4 * k + 0.001, 0], physicsClientId=client)
                 for s in range(STACKS) for k in range(PER_STACK)]
        for box in boxes:
            p.changeDynamics(box, -1, lateralFriction=0.8, physicsClientId=client)
        capsule = p.createCollisionShape(p.GEOM_CAPSULE, radius=0.3, height=1.2, physicsClientId=client)
        upright = p.getQuaternionFromEuler([np.pi / 2, 0, 0])
        for c in range(CAPSULES):
            p.createMultiBody(0, capsule, basePosition=[0.6 * c - 2, 0.9, 2], baseOrientation=upright,
                              physicsClientId=client)
        start = np.array([p.getBasePositionAndOrientation(b, physicsClientId=client)[0] for b in boxes])
        times = []
        for _ in range(FRAMES):
            t = time.perf_counter()
            for _ in range(4):
                p.stepSimulation(physicsClientId=client)
            times.append(time.perf_counter() - t)
        end = np.array([p.getBasePositionAndOrientation(b, physicsClientId=client)[0] for b in boxes])
        return float(np.median(times)) * 1000, float(np.linalg.norm(end - start, axis=1).max()) * 100
    finally:
        p.disconnect(client)


SCENE = """
[[character]]
role = "player"
model = "sample"
position = [0, 0, 0]

[[crowd]]
role = "npc"
model = "sample"
count = {npcs}
ring = [250, 400]
"""


def scene_parts(npcs: int = 8, boxes: int = 20, frames: int = 120, knocked: int | None = None) -> dict[str, float]:
    """The median milliseconds a frame, by part (the scene's profile), of the sample scene with ``npcs`` NPCs and
    ``boxes`` boxes dropped among them (the player walking), the first ``knocked`` NPCs knocked down at once (all
    when None; the frames while they all fall and lie, ``frames`` at most)."""
    from engine.gameplay.frame_budget import medians, step_frame
    from engine.gameplay.input import parse_script
    from engine.gameplay.playable import build_scene
    rng = np.random.default_rng(3)
    text = SCENE.format(npcs=npcs) + "".join(
        f"\n[[prop]]\nkind = \"dynamic\"\ncenter = [{x:.1f}, {60 + 45 * (k % 4):.1f}, {z:.1f}]\nsize = [40, 40, 40]\n"
        f"mass = 5\n" for k, (x, z) in enumerate(rng.uniform(-350, 350, (boxes, 2))))
    with tempfile.TemporaryDirectory(prefix="physics_scene_") as folder:
        path = Path(folder) / "scene.toml"
        path.write_text(text)
        knock = "".join(f"ragdoll npc{k}; " for k in range(npcs if knocked is None else knocked))
        game = build_scene(path, script=parse_script(f"wait 0.1; {knock}hold W 10"))
    for _ in range(8):  # (the knock-down, and the model made with the ragdolls in it)
        step_frame(game)
    count, parts = npcs if knocked is None else knocked, []
    for _ in range(frames):
        frame = step_frame(game)
        if count and len(game.physics.limp) < count:  # (one is getting up: the frames with all of them limp are over)
            break
        parts.append(frame)
    return medians(parts)


def scene_physics_ms(npcs: int = 8, boxes: int = 20, frames: int = 120, ragdolls: bool = True) -> float:
    """The physics system's median milliseconds a frame in :func:`scene_parts`, every NPC knocked down when
    ``ragdolls``."""
    return scene_parts(npcs, boxes, frames, None if ragdolls else 0)["physics"]


CROWD = 300  # NPCs walking while one of them is knocked down (the others step as one batch all the same)


def run_physics() -> dict:
    """Print both tables; returns their figures."""
    print(f"physics engines, the same bodies, the same run: {STACKS * PER_STACK} boxes (40 cm, 5 kg) in {STACKS} "
          f"stacks of {PER_STACK}, {CAPSULES} upright capsules, 240 Hz, 4 steps a 60 Hz frame, 5 s\n")
    header = f"{'engine':<10} | {'ms per frame':>12} | {'stacks drift cm':>15}"
    print(header)
    print("-" * len(header))
    results = {"mujoco": _mujoco(), "bullet": _bullet()}
    for name, label in (("mujoco", "MuJoCo"), ("bullet", "Bullet")):
        if results[name] is None:
            print(f"{label:<10} | not installed (pip install pybullet)")
            continue
        ms, drift = results[name]
        print(f"{label:<10} | {ms:>12.3f} | {drift:>15.2f}")
    walking, falling = scene_physics_ms(ragdolls=False), scene_physics_ms()
    results["scene_ms"], results["ragdolls_ms"] = walking, falling
    print("\nthe sample scene with 8 NPCs and 20 dynamic boxes dropped among them, physics ms a frame (median of 120;")
    print("knocked down: of those up to the first getting up):")
    print(f"  the NPCs walking (kinematic capsules): {walking:.3f}")
    print(f"  all 8 knocked down at once (8 ragdolls falling and lying): {falling:.3f}")
    walking, one = scene_parts(CROWD, frames=60, knocked=0), scene_parts(CROWD, frames=60, knocked=1)
    results["crowd_movement_ms"], results["crowd_one_down_movement_ms"] = walking["movement"], one["movement"]
    print(f"\nthe same scene with {CROWD} NPCs, the movement system's ms a frame (median of 60):")
    print(f"  all walking: {walking['movement']:.3f}")
    print(f"  one knocked down (its controller off, the others stepped as one): {one['movement']:.3f}\n")
    return results
