"""Compiled pose kernels (numba): sampling and crossfading every joint's TRS, and all joint matrices at once.

The readable numpy forms of the same maths are the reference the tests compare with:
:meth:`engine.animation.clip.AnimationClip.sample`, :func:`engine.maths.compose`,
:func:`engine.animation.clip.world_from_local` and :func:`engine.skinning.equation.normal_matrix`.
numba compiles each kernel once per machine (``cache=True``).

:func:`crowd_pose` runs the same steps for every instance of a :class:`~engine.skinning.crowd.Crowd`, in parallel.
It lives here, beside the kernels it compiles in: numba's cache checks only the file a kernel is defined in, so a
kernel cached in another file would go on running an old copy of these after they changed.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange


@njit(cache=True, fastmath=True)
def interpolate_trs(a, b, alpha, out):  # pragma: no cover - compiled
    """Per joint of packed TRS rows (J,13): lerp translation and stretch, slerp rotation (shortest arc), from
    ``a`` to ``b`` by ``alpha``. Sampling a clip between two frames and crossfading two clips are both this step."""
    for j in range(a.shape[0]):
        interpolate_joint(a, b, alpha, out, j)


@njit(cache=True, fastmath=True, inline="always")
def interpolate_joint(a, b, alpha, out, j):  # pragma: no cover - compiled
    """:func:`interpolate_trs` for joint ``j`` alone."""
    for c in (0, 1, 2, 7, 8, 9, 10, 11, 12):
        out[j, c] = (1.0 - alpha) * a[j, c] + alpha * b[j, c]
    dot = a[j, 3] * b[j, 3] + a[j, 4] * b[j, 4] + a[j, 5] * b[j, 5] + a[j, 6] * b[j, 6]
    sign = 1.0
    if dot < 0.0:
        sign, dot = -1.0, -dot
    if dot > 1.0:
        dot = 1.0
    sin_theta = np.sqrt((1.0 - dot) * (1.0 + dot))
    if sin_theta < 1e-6:
        wa, wb = 1.0 - alpha, alpha
    else:  # sin((1-a)θ)/sinθ = cos(aθ) - cosθ·sin(aθ)/sinθ: one sine and cosine of one angle (a sincos)
        theta = np.arctan2(sin_theta, dot)
        wb = np.sin(alpha * theta) / sin_theta
        wa = np.cos(alpha * theta) - dot * wb
    wb *= sign
    norm = 0.0
    for c in range(3, 7):
        out[j, c] = wa * a[j, c] + wb * b[j, c]
        norm += out[j, c] * out[j, c]
    norm = np.sqrt(norm)
    for c in range(3, 7):
        out[j, c] /= norm


@njit(cache=True)
def sample_tracks(tracks, frames, position, loop, out):  # pragma: no cover - compiled
    """Every column of ``tracks`` (F,M) at a fractional frame, linear between the two around it
    (:func:`frame_pair`), into ``out`` (M,): weight tracks sampled in one call."""
    f0, f1, alpha = frame_pair(frames, position, loop)
    for k in range(out.shape[0]):
        out[k] = tracks[f0, k] + alpha * (tracks[f1, k] - tracks[f0, k])


@njit(cache=True)
def frame_pair(frames, position, loop):  # pragma: no cover - compiled
    """The two whole frames of a clip of ``frames`` around a fractional ``position`` (wrapped when ``loop``, else
    clamped), and how far (0..1) it is from the first: ``(f0, f1, alpha)``, with ``f1 == f0`` on a whole frame."""
    if loop:
        position = position % frames
    else:
        position = min(max(position, 0.0), frames - 1.0)
    f0 = min(int(np.floor(position)), frames - 1)
    alpha = position - f0
    f1 = (f0 + 1) % frames if loop else min(f0 + 1, frames - 1)
    if alpha < 1e-12 or f0 == f1:
        return f0, f0, 0.0
    return f0, f1, alpha


@njit(cache=True, fastmath=True)
def sample_clip(tracks, weight_tracks, position, loop, out, weights_out):  # pragma: no cover - compiled
    """A clip's packed TRS tracks (F,J,13) at a fractional frame ``position`` (wrapped when ``loop``, else
    clamped), into ``out`` (J,13): the :func:`frame_pair`, then the blend; and in the same call its morph weight
    tracks (F,M) into the first M of ``weights_out``, linear between the frames (M may be 0: none)."""
    f0, f1, alpha = frame_pair(tracks.shape[0], position, loop)
    interpolate_trs(tracks[f0], tracks[f1], alpha, out)
    for k in range(weight_tracks.shape[1]):
        weights_out[k] = weight_tracks[f0, k] + alpha * (weight_tracks[f1, k] - weight_tracks[f0, k])


@njit(cache=True, fastmath=True)
def pose_matrices(trs, parents, root, inverse_bind, local, world, skin, normal):  # pragma: no cover
    """Local ``T·R·S`` of packed TRS rows (``S`` symmetric: per-axis scale, and shear where a file has it), world
    ``parent · local`` (parents come before children, -1 hangs
    from ``root``), the skinning matrices ``T_j^W · (T_j^Bind)^-1`` as (3x4 rows, float32) and their normal
    rotations (three rows of four, as :class:`~engine.animation.pose.Pose` lays them out).

    ``skin``, ``normal`` and ``inverse_bind`` have one more row than there are joints: the root's own
    matrix (its inverse bind is the identity), which carries the vertices no joint moves.
    """
    n = trs.shape[0]
    root_det = _det3(root)  # the normal rows' det^(2/3), taken relative to the root's (one cube root a character)
    root_cbrt = np.cbrt(root_det)
    for j in range(n):
        x, y, z, w = trs[j, 3], trs[j, 4], trs[j, 5], trs[j, 6]
        inv = 1.0 / np.sqrt(x * x + y * y + z * z + w * w)
        x, y, z, w = x * inv, y * inv, z * inv, w * inv
        r00, r01, r02 = 1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)
        r10, r11, r12 = 2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)
        r20, r21, r22 = 2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)
        sx, sy, sz, sxy, sxz, syz = trs[j, 7], trs[j, 8], trs[j, 9], trs[j, 10], trs[j, 11], trs[j, 12]
        m = local[j]
        m[0, 0] = r00 * sx + r01 * sxy + r02 * sxz
        m[0, 1] = r00 * sxy + r01 * sy + r02 * syz
        m[0, 2] = r00 * sxz + r01 * syz + r02 * sz
        m[1, 0] = r10 * sx + r11 * sxy + r12 * sxz
        m[1, 1] = r10 * sxy + r11 * sy + r12 * syz
        m[1, 2] = r10 * sxz + r11 * syz + r12 * sz
        m[2, 0] = r20 * sx + r21 * sxy + r22 * sxz
        m[2, 1] = r20 * sxy + r21 * sy + r22 * syz
        m[2, 2] = r20 * sxz + r21 * syz + r22 * sz
        m[0, 3], m[1, 3], m[2, 3] = trs[j, 0], trs[j, 1], trs[j, 2]
        m[3, 0], m[3, 1], m[3, 2], m[3, 3] = 0.0, 0.0, 0.0, 1.0
        parent = root if parents[j] < 0 else world[parents[j]]
        _affine_product(parent, m, world[j])
        _skin_rows(world[j], inverse_bind[j], skin[j], normal[j], root_det, root_cbrt)
    _skin_rows(root, inverse_bind[n], skin[n], normal[n], root_det, root_cbrt)


@njit(cache=True, fastmath=True, parallel=True)
def crowd_pose(tracks, starts, clip, position, loop, fade_clip, fade_position, fade_loop, fade_weight, active,
               parents, roots, inverse_bind, trs, scratch, local, world, palette):  # pragma: no cover - compiled
    """Every active instance ``i``: its clip ``clip[i]`` (frames ``starts[c]`` to ``starts[c+1]`` of the packed
    ``tracks``) sampled at ``position[i]``, crossfaded from ``fade_clip[i]`` (-1: none) by ``fade_weight[i]``, then
    its local, world and skinning matrices under ``roots[i]`` (``palette[i]``: skin rows, then normal rows). Every
    array a kernel is handed is a whole C-ordered block, as for one character, so the same code runs."""
    for i in prange(clip.shape[0]):
        if not active[i]:
            continue
        c = clip[i]
        f0, f1, alpha = frame_pair(starts[c + 1] - starts[c], position[i], loop[i])  # sample_clip's two steps
        interpolate_trs(tracks[starts[c] + f0], tracks[starts[c] + f1], alpha, trs[i])
        f = fade_clip[i]
        if f >= 0:
            f0, f1, alpha = frame_pair(starts[f + 1] - starts[f], fade_position[i], fade_loop[i])
            interpolate_trs(tracks[starts[f] + f0], tracks[starts[f] + f1], alpha, scratch[i])
            interpolate_trs(scratch[i], trs[i], fade_weight[i], trs[i])
        pose_matrices(trs[i], parents, roots[i], inverse_bind, local[i], world[i], palette[i, 0], palette[i, 1])


@njit(cache=True, fastmath=True, inline="always")
def _affine_product(a, b, out):  # pragma: no cover - compiled
    """``out = a · b`` for 4x4 affine matrices (bottom row 0 0 0 1)."""
    for r in range(3):
        for c in range(4):
            out[r, c] = a[r, 0] * b[0, c] + a[r, 1] * b[1, c] + a[r, 2] * b[2, c] + (a[r, 3] if c == 3 else 0.0)
    out[3, 0], out[3, 1], out[3, 2], out[3, 3] = 0.0, 0.0, 0.0, 1.0


@njit(cache=True)
def _det3(m):  # pragma: no cover - compiled
    """The determinant of ``m``'s upper 3x3."""
    return m[0, 0] * (m[1, 1] * m[2, 2] - m[1, 2] * m[2, 1]) - m[0, 1] * (m[1, 0] * m[2, 2] - m[1, 2] * m[2, 0]) \
        + m[0, 2] * (m[1, 0] * m[2, 1] - m[1, 1] * m[2, 0])


@njit(cache=True)
def _inverse_det_two_thirds(det, root_det, root_cbrt):  # pragma: no cover - compiled
    """``det^(-2/3)``, in strict floating point (no fastmath: the same bits wherever it is compiled in). Where ``det``
    is within 1% of ``root_det`` (a joint no more scaled than the character's root: nearly always), ``(1+e)^(-2/3)``
    to the fourth power of ``e = det/root_det - 1`` (error below 5e-11, far under the float32 it is stored in) over
    the root's cube root squared; else a cube root of its own (a libm call, 30 ns, most of the pose's cost)."""
    e = det / root_det - 1.0 if root_det != 0.0 else 1.0
    if -0.01 < e < 0.01:
        return (1.0 + e * (-2.0 / 3.0 + e * (5.0 / 9.0 + e * (-40.0 / 81.0 + e * (110.0 / 243.0))))) / (root_cbrt * root_cbrt)
    return 1.0 / np.cbrt(det) ** 2


@njit(cache=True, fastmath=True, inline="always")
def _skin_rows(world, inverse_bind, skin_row, normal_row, root_det, root_cbrt):  # pragma: no cover - compiled
    """``M = world · inverse_bind`` as 12 floats, and its normal rotation (cofactors / det^(2/3)) as three rows of
    four (the fourth entries stay 0)."""
    for r in range(3):
        for c in range(4):
            v = world[r, 0] * inverse_bind[0, c] + world[r, 1] * inverse_bind[1, c] + world[r, 2] * inverse_bind[2, c]
            skin_row[4 * r + c] = v + (world[r, 3] if c == 3 else 0.0)
    a = skin_row
    c00, c01, c02 = a[5] * a[10] - a[6] * a[9], a[6] * a[8] - a[4] * a[10], a[4] * a[9] - a[5] * a[8]
    c10, c11, c12 = a[9] * a[2] - a[10] * a[1], a[10] * a[0] - a[8] * a[2], a[8] * a[1] - a[9] * a[0]
    c20, c21, c22 = a[1] * a[6] - a[2] * a[5], a[2] * a[4] - a[0] * a[6], a[0] * a[5] - a[1] * a[4]
    det = a[0] * c00 + a[1] * c01 + a[2] * c02
    k = _inverse_det_two_thirds(det, root_det, root_cbrt)
    normal_row[0], normal_row[1], normal_row[2] = c00 * k, c01 * k, c02 * k  # three rows of four (the GPU's vec4s)
    normal_row[4], normal_row[5], normal_row[6] = c10 * k, c11 * k, c12 * k
    normal_row[8], normal_row[9], normal_row[10] = c20 * k, c21 * k, c22 * k


@njit(cache=True, fastmath=True)
def masked_blend(trs, other, weights):  # pragma: no cover - compiled
    """``trs`` moved towards ``other`` joint by joint by ``weights`` (J,), as :func:`interpolate_trs` moves a whole
    pose: 0 keeps ``trs``, 1 takes ``other`` (an upper-body layer over the base pose)."""
    for j in range(trs.shape[0]):
        if weights[j] != 0.0:
            interpolate_joint(trs, other, weights[j], trs, j)


@njit(cache=True, fastmath=True, parallel=True)
def animate_poses(tracks, starts, base_clip, base_position, base_loop, second_clip, second_position, second_weight,
                  fade_clip, fade_position, fade_loop, fade_weight, layer_clip, layer_position, layer_weights, active,
                  parents, roots, inverse_bind, trs, scratch, local, world, palette):  # pragma: no cover - compiled
    """Every active character ``i`` posed as its Animator's ``apply_pose`` poses it, then its matrices: its base clip
    (-1: the pose as it is), a blend space's second clip kept by ``second_weight`` of the base, the clip it fades
    from, then each layer's clip (not looped) over it by ``layer_weights`` (mask × weight); then local, world and
    skinning matrices under ``roots[i]``. Characters across the cores."""
    for i in prange(base_clip.shape[0]):
        if not active[i]:
            continue
        c = base_clip[i]
        if c >= 0:
            f0, f1, alpha = frame_pair(starts[c + 1] - starts[c], base_position[i], base_loop[i])
            interpolate_trs(tracks[starts[c] + f0], tracks[starts[c] + f1], alpha, trs[i])
        c = second_clip[i]
        if c >= 0:
            f0, f1, alpha = frame_pair(starts[c + 1] - starts[c], second_position[i], True)
            interpolate_trs(tracks[starts[c] + f0], tracks[starts[c] + f1], alpha, scratch[i])
            interpolate_trs(scratch[i], trs[i], second_weight[i], trs[i])
        c = fade_clip[i]
        if c >= 0:
            f0, f1, alpha = frame_pair(starts[c + 1] - starts[c], fade_position[i], fade_loop[i])
            interpolate_trs(tracks[starts[c] + f0], tracks[starts[c] + f1], alpha, scratch[i])
            interpolate_trs(scratch[i], trs[i], fade_weight[i], trs[i])
        for k in range(layer_clip.shape[1]):
            c = layer_clip[i, k]
            if c >= 0:
                f0, f1, alpha = frame_pair(starts[c + 1] - starts[c], layer_position[i, k], False)
                interpolate_trs(tracks[starts[c] + f0], tracks[starts[c] + f1], alpha, scratch[i])
                masked_blend(trs[i], scratch[i], layer_weights[i, k])
        pose_matrices(trs[i], parents, roots[i], inverse_bind, local[i], world[i], palette[i, 0], palette[i, 1])


@njit(cache=True)
def advance_locomotion(dt, rows, phase, speed, values, durations, counts, clips, frames, base_clip, base_position,
                       second_clip, second_position, second_weight):  # pragma: no cover - compiled
    """For each row ``k`` of ``rows`` (a character playing its blend space alone, nothing over it): the
    :class:`~engine.animation.blend_space.BlendSpace1D`'s phase advanced at the cycle rate of its two points around
    ``speed[k]`` (``advance``), then the two clips' frames at that phase and the weight kept of the first
    (what ``Animator.pose_steps`` gives), in the same floating-point steps as the objects take them."""
    for q in range(len(rows)):
        k = rows[q]
        count, x = counts[k], speed[k]
        if count == 1 or x <= values[k, 0]:
            a, b, t = 0, 0, 0.0
        elif x >= values[k, count - 1]:
            a, b, t = count - 1, count - 1, 0.0
        else:
            b = 0
            while b < count and values[k, b] <= x:
                b += 1
            a = b - 1
            t = (x - values[k, a]) / (values[k, b] - values[k, a])
        da, db = durations[k, a], durations[k, b]
        if values[k, a] <= 0 < values[k, b]:  # from standing: the stepping clip's rate
            da = db
        phase[k] = (phase[k] + dt / ((1 - t) * da + t * db)) % 1.0
        base_clip[k], base_position[k] = clips[k, a], phase[k] * frames[k, a]
        if t > 0:
            second_clip[k], second_position[k], second_weight[k] = clips[k, b], phase[k] * frames[k, b], 1.0 - t
        else:
            second_clip[k] = -1
