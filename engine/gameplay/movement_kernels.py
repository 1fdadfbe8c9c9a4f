"""The movement system's compiled step (numba): every controller's velocity, turn and swept move in one call.

Each function here is the compiled form of one method of the per-object path, line for line, so that the batch
gives what each controller gives alone (the tests compare them):

- :func:`move_body` is :meth:`CollisionWorld.move <engine.gameplay.collision.CollisionWorld.move>` (with
  ``_push_out_of_shapes``, ``_push_out_of_bodies``, ``_overlap``, ``resolve`` and ``ground_height``);
- :func:`avoidance` and :func:`wander_desired` are :class:`~engine.gameplay.wander.WanderingController`'s, and
  :func:`open_way` is the test its ``reachable`` makes of a goal it might pick (with
  :meth:`CollisionWorld.segment_clear <engine.gameplay.collision.CollisionWorld.segment_clear>`);
- :func:`step_controllers` is :meth:`CharacterController.move <engine.gameplay.controller.CharacterController.move>`
  for each controller in turn, in the scene's order (each sees where the ones before it moved to).

The other capsules are found through a uniform grid of cells as wide as the farthest any capsule looks, made at the
start of the step; a cell's neighbours are visited in body order, as the per-object path visits every body, so the
grid only skips bodies too far away to count.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def _clip(v, lo, hi):
    return min(max(v, lo), hi)


@njit(cache=True)
def shape_top(k, x, z, lo, hi, ramp, walkable, depth):
    """Shape ``k``'s top above (x, z) (``CollisionWorld._tops`` for one shape)."""
    if ramp[k] and walkable[k]:
        t = (_clip(z, lo[k, 2], hi[k, 2]) - lo[k, 2]) / depth[k]
        return lo[k, 1] + t * (hi[k, 1] - lo[k, 1])
    return hi[k, 1]


@njit(cache=True)
def ground_height(x, z, feet, has_feet, lo, hi, ramp, walkable, depth, step_height):
    best, found = -np.inf, False
    for k in range(len(lo)):
        if not (lo[k, 0] <= x <= hi[k, 0] and lo[k, 2] <= z <= hi[k, 2] and walkable[k]):
            continue
        top = shape_top(k, x, z, lo, hi, ramp, walkable, depth)
        if has_feet and not top <= feet + step_height:
            continue
        found = True
        best = max(best, top)
    return max(0.0, best) if found else 0.0


@njit(cache=True)
def push_out_of_shapes(cx, cz, feet, r, h, lo, hi, ramp, walkable, depth, step_height, half_x, half_z,
                       bounded=True):
    """(cx, cz) pushed out of the shapes it touches, then kept inside the ground's edges, as a world with shapes
    keeps it (``bounded``: it has some, though these may be only the ones near)."""
    n = len(lo)
    if n == 0 and not bounded:
        return cx, cz
    touching = np.empty(n, np.bool_)
    for _ in range(3):
        anyone = False
        for k in range(n):
            nx, nz = _clip(cx, lo[k, 0], hi[k, 0]), _clip(cz, lo[k, 2], hi[k, 2])
            touching[k] = math.hypot(cx - nx, cz - nz) < r and lo[k, 1] < feet + h
            anyone = anyone or touching[k]
        if anyone:
            for k in range(n):
                if touching[k]:
                    nx, nz = _clip(cx, lo[k, 0], hi[k, 0]), _clip(cz, lo[k, 2], hi[k, 2])
                    touching[k] = shape_top(k, nx, nz, lo, hi, ramp, walkable, depth) > feet + step_height
        moved = False
        for k in range(n):
            if not touching[k]:
                continue
            moved = True
            gx, gz = cx - _clip(cx, lo[k, 0], hi[k, 0]), cz - _clip(cz, lo[k, 2], hi[k, 2])
            size = math.hypot(gx, gz)
            if size >= r:
                continue
            if size > 1e-9:
                cx, cz = cx + gx / size * (r - size), cz + gz / size * (r - size)
            else:  # the centre is inside: out through the nearest side
                exits = (cx - lo[k, 0], hi[k, 0] - cx, cz - lo[k, 2], hi[k, 2] - cz)
                j = 0
                for e in range(1, 4):
                    if exits[e] < exits[j]:
                        j = e
                push = (-1.0 if j % 2 == 0 else 1.0) * (exits[j] + r)
                if j // 2 == 0:
                    cx += push
                else:
                    cz += push
        if not moved:
            break
    lx, lz = half_x - r, half_z - r
    return _clip(cx, -lx, lx), _clip(cz, -lz, lz)


@njit(cache=True)
def push_out_of_bodies(cx, cz, feet, i, pos, radius, height, near, count, sx, sz, worst):
    """Body ``i`` at (cx, cz) pushed out of each of the ``near`` bodies it overlaps, in turn; also the farthest from
    (sx, sz) it stood at any test (``worst`` or more)."""
    for q in range(count):
        k = near[q]
        if not (pos[k, 1] < feet + height[i] and feet < pos[k, 1] + height[k]):
            continue
        dx, dz = cx - pos[k, 0], cz - pos[k, 2]
        distance = math.hypot(dx, dz)
        gap = radius[i] + radius[k]
        if distance < gap:
            if distance > 1e-9:
                ax, az = dx / distance, dz / distance
            else:
                ax, az = 1.0, 0.0
            cx, cz = pos[k, 0] + ax * gap, pos[k, 2] + az * gap
            worst = max(worst, math.hypot(cx - sx, cz - sz))
    return cx, cz, worst


@njit(cache=True)
def overlaps(cx, cz, feet, i, pos, radius, height, near, count):
    for q in range(count):
        k = near[q]
        level = pos[k, 1] < feet + height[i] and feet < pos[k, 1] + height[k]
        if level and math.hypot(cx - pos[k, 0], cz - pos[k, 2]) < radius[i] + radius[k] - 1e-6:
            return True
    return False


@njit(cache=True)
def make_grid(pos, cell, half_x, half_z):
    """Bodies sorted into square cells of ``cell`` cm over the ground: (cell of each body, cell starts, bodies in
    cell order, cells across x, cells across z). Within a cell, bodies keep their order."""
    nx, nz = int(2 * half_x / cell) + 1, int(2 * half_z / cell) + 1
    cells = np.empty(len(pos), np.int64)
    counts = np.zeros(nx * nz + 1, np.int64)
    for i in range(len(pos)):
        ix = min(max(int((pos[i, 0] + half_x) / cell), 0), nx - 1)
        iz = min(max(int((pos[i, 2] + half_z) / cell), 0), nz - 1)
        cells[i] = ix * nz + iz
        counts[cells[i] + 1] += 1
    starts = np.cumsum(counts)
    filled = starts[:-1].copy()
    items = np.empty(len(pos), np.int64)
    for i in range(len(pos)):
        items[filled[cells[i]]] = i
        filled[cells[i]] += 1
    return cells, starts, items, nx, nz


@njit(cache=True)
def neighbours(i, cells, starts, items, nz, nx, out):
    """Into ``out``: every body but ``i`` in ``i``'s cell and the eight around it (as the grid was made), cell by
    cell (:func:`close_bodies` puts the ones a sweep tests in body order); how many."""
    ix, iz = cells[i] // nz, cells[i] % nz
    count = 0
    for x in range(max(ix - 1, 0), min(ix + 2, nx)):
        for z in range(max(iz - 1, 0), min(iz + 2, nz)):
            c = x * nz + z
            for q in range(starts[c], starts[c + 1]):
                if items[q] != i:
                    out[count] = items[q]
                    count += 1
    return count


@njit(cache=True)
def avoidance(i, dx, dz, pos, near, count, look_ahead):
    """``WanderingController.avoidance``: a sideways push away from the capsules ahead."""
    px, pz = 0.0, 0.0
    sx, sz = dz, -dx
    for q in range(count):
        k = near[q]
        ox, oz = pos[k, 0] - pos[i, 0], pos[k, 2] - pos[i, 2]
        distance = math.sqrt(ox * ox + oz * oz)
        ahead = ox * dx + oz * dz
        if distance < 1e-6 or distance > look_ahead or ahead <= 0:
            continue
        sign = -1.0 if ox * sx + oz * sz > 0 else 1.0
        factor = (1.0 - distance / look_ahead)
        px += sx * sign * factor * 1.5
        pz += sz * sign * factor * 1.5
    return px, pz


@njit(cache=True)
def wander_desired(i, goal, walk_speed, pos, near, count, look_ahead, arrive):
    """``WanderingController.desired_velocity`` (a goal is set)."""
    ox, oz = goal[0] - pos[i, 0], goal[2] - pos[i, 2]
    distance = math.sqrt(ox * ox + oz * oz)
    if distance < arrive:
        return 0.0, 0.0
    dx, dz = ox / distance, oz / distance
    ax, az = avoidance(i, dx, dz, pos, near, count, look_ahead)
    sx, sz = dx + ax, dz + az
    size = max(math.sqrt(sx * sx + sz * sz), 1e-9)
    sx, sz = sx / size, sz / size
    factor = min(1.0, distance / 60.0 + 0.3)
    return sx * walk_speed * factor, sz * walk_speed * factor


@njit(cache=True)
def close_bodies(i, pos, radius, near, count, allow, out):
    """Into ``out``: those of the ``near`` bodies that body ``i`` could touch without its centre going farther than
    ``allow`` from where it is, in body order (as the per-object path visits them); how many."""
    cx, cz, kept = pos[i, 0], pos[i, 2], 0
    for q in range(count):
        k = near[q]
        if math.hypot(pos[k, 0] - cx, pos[k, 2] - cz) < radius[i] + radius[k] + allow:
            out[kept] = k
            kept += 1
    out[:kept].sort()
    return kept


@njit(cache=True)
def _sweep(i, mx, mz, pos, radius, height, near, count, lo, hi, ramp, walkable, depth, step_height, half_x, half_z,
           bounded):
    """The sweep of :func:`move_body` against the ``near`` bodies: the centre and feet it ends at, and the farthest
    from its start its centre stood while it tested a body."""
    cx, feet, cz = pos[i, 0], pos[i, 1], pos[i, 2]
    sx, sz, worst = cx, cz, 0.0
    r, h = radius[i], height[i]
    steps = max(1, int(math.ceil(math.hypot(mx, mz) / (0.4 * r))))
    for _ in range(steps):
        cx, cz = cx + mx / steps, cz + mz / steps
        for _ in range(3):  # resolve
            cx, cz = push_out_of_shapes(cx, cz, feet, r, h, lo, hi, ramp, walkable, depth, step_height, half_x,
                                        half_z, bounded)
            worst = max(worst, math.hypot(cx - sx, cz - sz))
            cx, cz, worst = push_out_of_bodies(cx, cz, feet, i, pos, radius, height, near, count, sx, sz, worst)
            cx, cz = push_out_of_shapes(cx, cz, feet, r, h, lo, hi, ramp, walkable, depth, step_height, half_x,
                                        half_z, bounded)
            worst = max(worst, math.hypot(cx - sx, cz - sz))
            if not overlaps(cx, cz, feet, i, pos, radius, height, near, count):
                break
        feet = max(feet, ground_height(cx, cz, feet, True, lo, hi, ramp, walkable, depth, step_height))
    return cx, cz, feet, worst


@njit(cache=True)
def close_shapes(cx, cz, reach, lo, hi, ramp, walkable, depth, near_shapes):
    """The shapes whose footprint comes within ``reach`` of (cx, cz), in their order, copied into ``near_shapes``
    (five arrays as the world's, of its length); how many."""
    f_lo, f_hi, f_ramp, f_walkable, f_depth = near_shapes
    kept = 0
    for k in range(len(lo)):
        if math.hypot(cx - _clip(cx, lo[k, 0], hi[k, 0]), cz - _clip(cz, lo[k, 2], hi[k, 2])) < reach:
            f_lo[kept], f_hi[kept] = lo[k], hi[k]
            f_ramp[kept], f_walkable[kept], f_depth[kept] = ramp[k], walkable[k], depth[k]
            kept += 1
    return kept


@njit(cache=True)
def move_body(i, mx, mz, dt, pos, radius, height, grounded, vspeed, rested, rested_set, near, count, close, allow,
              lo, hi, ramp, walkable, depth, step_height, half_x, half_z, gravity, near_shapes):
    """``CollisionWorld.move`` of body ``i`` by (mx, mz); writes its new feet into ``pos[i]``. The sweep tests only
    the bodies and shapes it could touch with its centre within ``allow`` cm of its start (:func:`close_bodies`, into
    ``close``; :func:`close_shapes`, into ``near_shapes``), and again against all of them if its centre went
    farther: the same result, for a thousand capsules among seventy neighbours each."""
    cx, feet, cz = pos[i, 0], pos[i, 1], pos[i, 2]
    still = mx == 0.0 and mz == 0.0
    if grounded[i] and still and rested_set[i] and rested[i, 0] == cx and rested[i, 1] == feet \
            and rested[i, 2] == cz:
        return
    kept = close_bodies(i, pos, radius, near, count, allow, close)
    shapes = close_shapes(cx, cz, radius[i] + allow, lo, hi, ramp, walkable, depth, near_shapes)
    f_lo, f_hi, f_ramp, f_walkable, f_depth = near_shapes
    f_lo, f_hi, f_ramp, f_walkable, f_depth = f_lo[:shapes], f_hi[:shapes], f_ramp[:shapes], f_walkable[:shapes], \
        f_depth[:shapes]
    bounded = len(lo) > 0
    cx, cz, feet, worst = _sweep(i, mx, mz, pos, radius, height, close, kept, f_lo, f_hi, f_ramp, f_walkable, f_depth,
                                 step_height, half_x, half_z, bounded)
    if worst >= allow:  # (it went where a body or shape left out might touch it)
        near[:count].sort()
        f_lo, f_hi, f_ramp, f_walkable, f_depth = lo, hi, ramp, walkable, depth
        cx, cz, feet, worst = _sweep(i, mx, mz, pos, radius, height, near, count, lo, hi, ramp, walkable, depth,
                                     step_height, half_x, half_z, bounded)
    ground = ground_height(cx, cz, feet, True, f_lo, f_hi, f_ramp, f_walkable, f_depth, step_height)
    if feet - ground <= step_height and grounded[i]:
        feet, vspeed[i] = ground, 0.0
    else:
        vspeed[i] -= gravity * dt
        feet = max(ground, feet + vspeed[i] * dt)
    grounded[i] = feet <= ground + 1e-6
    if grounded[i]:
        vspeed[i] = 0.0
    pos[i, 0], pos[i, 1], pos[i, 2] = cx, feet, cz
    rested_set[i] = still and grounded[i]
    if rested_set[i]:
        rested[i, 0], rested[i, 1], rested[i, 2] = cx, feet, cz


@njit(cache=True)
def step_controllers(dt, body, velocity, heading, walk_speed, acceleration, turn_rate, covered, wander, goal,
                     goal_set, desired, walk_to, pos, radius, height, grounded, vspeed, rested, rested_set, cell,
                     lo, hi, ramp, walkable, depth, step_height, half_x, half_z, gravity, look_ahead, arrive, slack,
                     margin):
    """Every controller ``m`` in order: its desired velocity (given, or its wander goal's with avoidance), the
    velocity and heading changed within its limits, the move along its facing swept through the world. A body that
    moves more than ``slack`` cm from where the grid has it (pushed out of a prop through its far side) has the grid
    made again, so that the bodies after it still find it. A sweep tests the bodies and shapes it could touch with
    its centre pushed ``margin`` cm beyond its own move (:func:`move_body`)."""
    cells, starts, items, nx, nz = make_grid(pos, cell, half_x, half_z)
    gridded = pos.copy()
    near, close = np.empty(len(pos), np.int64), np.empty(len(pos), np.int64)
    near_shapes = (np.empty_like(lo), np.empty_like(hi), np.empty_like(ramp), np.empty_like(walkable),
                   np.empty_like(depth))
    for m in range(len(body)):
        i = body[m]
        count = neighbours(i, cells, starts, items, nz, nx, near)
        if wander[m]:
            wx, wz = wander_desired(i, goal[m], walk_speed[m], pos, near, count, look_ahead,
                                    arrive) if goal_set[m] else (0.0, 0.0)
        else:
            wx, wz = desired[m, 0], desired[m, 2]
        cx, cz = wx - velocity[m, 0], wz - velocity[m, 2]
        limit = acceleration[m] * dt
        size = math.sqrt(cx * cx + cz * cz)
        if size <= limit:
            velocity[m, 0], velocity[m, 2] = velocity[m, 0] + cx, velocity[m, 2] + cz
        else:
            velocity[m, 0], velocity[m, 2] = velocity[m, 0] + cx / size * limit, velocity[m, 2] + cz / size * limit
        vy = velocity[m, 1]
        speed = math.sqrt(velocity[m, 0] ** 2 + vy * vy + velocity[m, 2] ** 2)
        mx, mz = 0.0, 0.0
        if speed > 1.0:
            target = np.degrees(np.arctan2(velocity[m, 0], velocity[m, 2]))
            turn = (target - heading[m] + 180.0) % 360.0 - 180.0
            step = turn_rate[m] * dt
            heading[m] = (heading[m] + min(max(turn, -step), step)) % 360.0
            fx, fz = np.sin(np.radians(heading[m])), np.cos(np.radians(heading[m]))
            if walk_to[m] and not abs(turn) < 60:
                fx, fz = 0.0, 0.0
            mx, mz = fx * speed * dt, fz * speed * dt
        bx, bz = pos[i, 0], pos[i, 2]
        move_body(i, mx, mz, dt, pos, radius, height, grounded, vspeed, rested, rested_set, near, count, close,
                  math.hypot(mx, mz) + margin, lo, hi, ramp, walkable, depth, step_height, half_x, half_z,
                  gravity, near_shapes)
        ox, oz = pos[i, 0] - bx, pos[i, 2] - bz
        covered[m] = math.sqrt(ox * ox + oz * oz) / dt if dt > 0 else 0.0
        if math.hypot(pos[i, 0] - gridded[i, 0], pos[i, 2] - gridded[i, 2]) > slack:
            cells, starts, items, nx, nz = make_grid(pos, cell, half_x, half_z)
            gridded[:] = pos


@njit(cache=True)
def ground_heights(x, z, feet, lo, hi, ramp, walkable, depth, step_height):
    """:func:`ground_height` at many points (each with its own feet)."""
    out = np.empty(len(x))
    for k in range(len(x)):
        out[k] = ground_height(x[k], z[k], feet[k], True, lo, hi, ramp, walkable, depth, step_height)
    return out


@njit(cache=True)
def open_way(px, pz, ax, az, feet, radius, half_x, half_z, lo, hi, ramp, walkable, depth,
             step_height):  # pragma: no cover - compiled
    """Whether (``px``, ``pz``) is open floor for a capsule of ``radius`` (inside the ground, 20 cm clear of every
    shape) that it can walk to straight from (``ax``, ``az``) with its feet at ``feet``: no shape it could not step onto
    from there is within ``radius`` + 5 cm of the way, tried every 10 cm or less (as ``segment_clear``)."""
    if abs(px) > half_x - radius - 20.0 or abs(pz) > half_z - radius - 20.0:
        return False
    clear = radius + 20.0
    for k in range(len(lo)):
        if lo[k, 0] - clear <= px <= hi[k, 0] + clear and lo[k, 2] - clear <= pz <= hi[k, 2] + clear:
            return False
    margin = radius + 5.0
    n = max(2, int(math.hypot(px - ax, pz - az) / 10.0) + 2)
    step = 1.0 / (n - 1)
    for k in range(len(lo)):
        top = shape_top(k, _clip(ax, lo[k, 0], hi[k, 0]), _clip(az, lo[k, 2], hi[k, 2]), lo, hi, ramp, walkable, depth)
        if not top > feet + step_height:  # (a shape it can step onto from where it is: no wall)
            continue
        for q in range(n):
            t = 1.0 if q == n - 1 else q * step
            x, z = ax + t * (px - ax), az + t * (pz - az)
            if lo[k, 0] - margin <= x <= hi[k, 0] + margin and lo[k, 2] - margin <= z <= hi[k, 2] + margin:
                return False
    return True
