"""A ragdoll made from any rig: one capsule per bone that moves skin, ball joints with limits, from the bind pose.

A joint gets a body when it moves skin (at least :data:`MIN_SHARE` of the mesh's vertices weigh on it by half or
more) and has a bone of :data:`MIN_LENGTH` of the height or more (a hand and its fingers ride on the forearm): the
segment to its child with the most joints below it (a leaf: along its parent's bone, as far as its vertices
reach). The capsule's radius is where most of those vertices are (their 75th percentile of distance to the bone),
at least 1% of the height. Every body but the root's hangs from its nearest ancestor with a body by a
ball joint whose range is an anatomical default by the bone's kind (:data:`LIMITS`, matched by name), widened to
what the rig's own clips do (their largest turn of that joint from the bind pose, plus :data:`MARGIN`). Joints
without a body ride along with their parent.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from engine.errors import EngineError
from engine.maths import decompose, invert_affine

MIN_SHARE = 0.004  # of the mesh's vertices, for a joint to get a body
MIN_LENGTH = 0.04  # of the height: a shorter bone (and every bone below it) rides on its parent, as the major bones
# alone make a game's ragdoll (a capsule of a few centimetres flops at a 240 Hz step and tears the skin over it)
MARGIN = 5.0  # degrees past the clips' largest turn
LIMITS = [  # (a bone name's pattern, its ball joint's range in degrees), the first that matches
    (r"upleg|thigh|hip(?!s)", 70.0), (r"(up|upper)?arm", 80.0), (r"shoulder|clavicle|collar", 20.0),
    (r"hand|wrist", 50.0), (r"foot|ankle", 35.0), (r"toe", 25.0), (r"neck|head", 30.0),
    (r"spine|chest|torso", 20.0),
]
DEFAULT_LIMIT = 40.0
HINGES = r"fore|elbow|lowerarm|(^|[^p])leg|knee|calf|shin|lowerleg"  # bent one way about one axis
FLEX = 130.0  # degrees a hinge bends at most (the clips' own bend, if more, plus HINGE_MARGIN)
HINGE_MARGIN = 15.0


def default_limit(name: str) -> float:
    lower = name.lower()
    return next((angle for pattern, angle in LIMITS if re.search(pattern, lower)), DEFAULT_LIMIT)


@dataclass
class RagdollRig:
    """The ragdoll of one character data: per body, its joint, its parent body (-1: the root's, with a free joint),
    its bone's tip in its own frame (cm), its capsule's radius (cm) and its ball joint's range (degrees); per joint,
    its body (-1: it rides along with its parent)."""

    joints: np.ndarray
    parent_body: np.ndarray
    tips: np.ndarray
    radius: np.ndarray
    limit: np.ndarray
    body_of: np.ndarray
    bind_world: np.ndarray  # (J,4,4) the skeleton's bind pose: where the bodies are placed in each other's frames
    hinge_axis: np.ndarray = None  # (B,3) a hinge's axis in its body's frame; zeros: a ball joint
    hinge_range: np.ndarray = None  # (B,2) a hinge's range, degrees from the bind pose

    @classmethod
    def from_data(cls, data) -> RagdollRig:
        skeleton = data.skeleton
        parents = np.asarray(skeleton.parents)
        world = skeleton.bind_world
        points = np.asarray(data.mesh.positions, float)
        height = float(np.ptp(points[:, 1])) or 1.0
        weights = data.binding.matrix.tocsc()
        below = np.zeros(len(parents), int)
        for j in reversed(range(len(parents))):  # (parents come first)
            if parents[j] >= 0:
                below[parents[j]] += below[j] + 1
        chosen, tips, radius = [], [], []
        small = np.zeros(len(parents), bool)  # a bone too short to simulate, or under one: it rides on its parent
        for j in range(len(parents)):
            if parents[j] >= 0 and small[parents[j]]:
                small[j] = True
                continue
            column = weights[:, j].toarray().ravel()
            mine = np.flatnonzero(column >= 0.5)
            if len(mine) < MIN_SHARE * len(points):
                continue
            children = np.flatnonzero(parents == j)
            start = world[j, :3, 3]
            if len(children):
                end = world[children[np.argmax(below[children])], :3, 3]
            else:  # a leaf: on along its parent's bone, as far as its skin reaches
                along = start - world[parents[j], :3, 3] if parents[j] >= 0 else np.array([0.0, 1.0, 0.0])
                along = along / (np.linalg.norm(along) or 1.0)
                reach = float(((points[mine] - start) @ along).max()) if len(mine) else 0.0
                end = start + along * max(reach, 0.02 * height)
            length = float(np.linalg.norm(end - start))
            if length < 1e-6 * height:
                continue
            if length < MIN_LENGTH * height:  # (a hand, its fingers: they ride on the forearm)
                small[j] = True
                continue
            distance = _segment_distance(points[mine], start, end) if len(mine) else np.zeros(1)
            chosen.append(j)
            tips.append(invert_affine(unscaled(world[j])) @ np.append(end, 1.0))
            radius.append(max(float(np.percentile(distance, 75)), 0.01 * height))
        if not chosen:
            raise EngineError("this rig has no bone that moves skin: no ragdoll can be made of it")
        body_of = np.full(len(parents), -1)
        body_of[chosen] = np.arange(len(chosen))
        parent_body = []
        for j in chosen:
            p = parents[j]
            while p >= 0 and body_of[p] < 0:
                p = parents[p]
            parent_body.append(body_of[p] if p >= 0 else -1)
        tops = [k for k, p in enumerate(parent_body) if p < 0]
        if len(tops) > 1:  # several: the one with the most bodies below it is the root, the others hang from it
            below_body = [sum(1 for other in chosen if _above(parents, chosen[k], other)) for k in tops]
            root = tops[int(np.argmax(below_body))]
            parent_body = [root if (p < 0 and k != root) else p for k, p in enumerate(parent_body)]
        order = _parents_first(parent_body)  # (the root first: MuJoCo nests the bodies from it)
        chosen, tips, radius = [chosen[k] for k in order], [tips[k] for k in order], [radius[k] for k in order]
        renumber = {old: new for new, old in enumerate(order)}
        parent_body = [renumber[parent_body[k]] if parent_body[k] >= 0 else -1 for k in order]
        body_of = np.full(len(parents), -1)
        body_of[chosen] = np.arange(len(chosen))
        limit = np.array([default_limit(skeleton.names[j]) for j in chosen])
        turned = _clip_turns(data, chosen)
        axes, ranges = np.zeros((len(chosen), 3)), np.zeros((len(chosen), 2))
        for b, j in enumerate(chosen):
            if parent_body[b] >= 0 and re.search(HINGES, skeleton.names[j].lower()):
                found = _hinge(data, j)
                if found is not None:
                    axes[b], ranges[b] = found
        return cls(np.array(chosen), np.array(parent_body), np.array(tips)[:, :3], np.array(radius),
                   np.maximum(limit, turned + MARGIN), body_of, world, axes, ranges)

    def __len__(self) -> int:
        return len(self.joints)


def _above(parents: np.ndarray, joint: int, other: int) -> bool:
    """Whether ``joint`` is an ancestor of ``other``."""
    p = parents[other]
    while p >= 0:
        if p == joint:
            return True
        p = parents[p]
    return False


def _parents_first(parent_body: list[int]) -> list[int]:
    """The bodies in an order where each comes after its parent (the root first)."""
    order, placed = [], set()
    while len(order) < len(parent_body):
        for k, p in enumerate(parent_body):
            if k not in placed and (p < 0 or p in placed):
                order.append(k)
                placed.add(k)
    return order


def _segment_distance(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ab = b - a
    t = np.clip((points - a) @ ab / max(float(ab @ ab), 1e-12), 0.0, 1.0)
    return np.linalg.norm(points - (a + t[:, None] * ab), axis=1)


def unscaled(m: np.ndarray) -> np.ndarray:
    """A joint's world matrix without its scale (unit columns): the frame a body of it has."""
    out = np.array(m, float)
    out[..., :3, :3] /= np.linalg.norm(out[..., :3, :3], axis=-2, keepdims=True)
    return out


def _relative_turns(data, joint: int) -> np.ndarray:
    """(F,3) the joint's rotation from its bind rotation at every frame of the data's clips, as rotation vectors in
    its own frame (radians)."""
    from engine.maths import quat_multiply
    bind = decompose(data.skeleton.bind_local[joint])[1]
    inverse = bind * np.array([-1.0, -1.0, -1.0, 1.0])
    q = np.concatenate([c.rotations[:, joint] for c in data.clips]) if data.clips else np.zeros((0, 4))
    rel = quat_multiply(np.broadcast_to(inverse, q.shape), q) if len(q) else q
    rel = np.where(rel[:, 3:4] < 0, -rel, rel)
    angle = 2 * np.arccos(np.clip(rel[:, 3], -1.0, 1.0))
    sin = np.sqrt(np.maximum(1 - rel[:, 3] ** 2, 1e-12))
    return rel[:, :3] / sin[:, None] * angle[:, None]


def _hinge(data, joint: int) -> tuple[np.ndarray, np.ndarray] | None:
    """A knee's or an elbow's hinge from the clips: the axis they turn it most about, the side they bend it to; the
    range from a little past straight to :data:`FLEX` (or the clips' own bend and a margin). None when the clips
    hardly bend it (a ball joint then)."""
    turns = _relative_turns(data, joint)
    if not len(turns) or np.linalg.norm(turns, axis=1).max() < np.radians(10.0):
        return None
    axis = np.linalg.svd(turns, full_matrices=False)[2][0]
    angles = np.degrees(turns @ axis)
    if abs(angles.max()) < abs(angles.min()):  # (the bend positive)
        axis, angles = -axis, -angles
    low, high = min(float(angles.min()), 0.0) - 5.0, max(float(angles.max()) + HINGE_MARGIN, FLEX)
    return axis, np.array([low, high])


def _clip_turns(data, joints: list[int]) -> np.ndarray:
    """Each joint's largest turn (degrees) from its bind rotation over every frame of the data's clips."""
    bind = decompose(data.skeleton.bind_local[joints])[1]
    out = np.zeros(len(joints))
    for clip in data.clips:
        q = clip.rotations[:, joints]  # (F,B,4)
        dot = np.abs(np.einsum("fbk,bk->fb", q, bind))
        out = np.maximum(out, np.degrees(2 * np.arccos(np.clip(dot, 0.0, 1.0))).max(axis=0))
    return out
