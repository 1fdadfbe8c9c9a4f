"""Small rigged glTF files built with pygltflib for the converter tests."""

from __future__ import annotations

import numpy as np
import pygltflib as g

from engine.convert.gltf_builder import UBYTE, UINT, USHORT, Builder


def quat(axis, degrees):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    h = np.radians(degrees) / 2
    return [*(axis * np.sin(h)), np.cos(h)]


def trs_matrix(t=(0, 0, 0), r=(0, 0, 0, 1), s=(1, 1, 1)):
    x, y, z, w = r
    rot = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                    [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                    [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    m = np.eye(4)
    m[:3, :3] = rot * np.asarray(s, float)
    m[:3, 3] = t
    return m


def bar_rig(path, skinned=True, with_normals=True, uneven=False):
    """A 2 m bar split into two primitives, under a non-joint parent with its own transform.

    Joints: Root > Mid > Tip, Mid > SideA, Mid > SideB (SideB is never animated). Clips: ``steps``
    (STEP rotations), ``cubic`` (CUBICSPLINE translation and rotation, LINEAR non-unit scale; ``uneven``: Mid
    scales unevenly, so its rotated children shear, which the lab's HTR cannot hold).
    """
    b = Builder()
    rings = np.linspace(0, 2.0, 11)
    square = np.array([[0.1, 0, 0.1], [0.1, 0, -0.1], [-0.1, 0, -0.1], [-0.1, 0, 0.1]])
    pos = np.concatenate([square + [0, y, 0] for y in rings])
    tris = []
    for r in range(10):
        for k in range(4):
            a, c = r * 4 + k, r * 4 + (k + 1) % 4
            tris += [[a, c, c + 4], [a, c + 4, a + 4]]
    tris = np.array(tris)
    normals = np.concatenate([square / np.linalg.norm(square, axis=1, keepdims=True)] * 11)
    # joints' rest transforms (local)
    rest = {"Root": ((0, 0, 0), quat([0, 0, 1], 0), (1, 1, 1)), "Mid": ((0, 1.0, 0), quat([1, 0, 0], 10), (1, 1, 1)),
            "Tip": ((0, 0.6, 0), quat([0, 0, 1], 0), (1, 1, 1)), "SideA": ((0.1, 0.3, 0), quat([0, 1, 0], 30), (1, 1, 1)),
            "SideB": ((-0.1, 0.3, 0), quat([0, 0, 1], 0), (1, 1, 1))}
    names = list(rest)
    parent = {"Root": None, "Mid": "Root", "Tip": "Mid", "SideA": "Mid", "SideB": "Mid"}
    y = pos[:, 1]
    w = np.zeros((len(pos), 5))
    w[:, 0] = np.clip(1.2 - y, 0, 1)
    w[:, 1] = np.clip(1 - np.abs(y - 1.1) / 0.7, 0, 1)
    w[:, 2] = np.clip((y - 0.9) / 0.8, 0, 1)
    w[:, 3] = np.where(pos[:, 0] > 0, 0.15, 0.0) * (y > 0.9) * (y < 1.7)
    w[:, 4] = np.where(pos[:, 0] < 0, 0.1, 0.05) * (y > 0.9) * (y < 1.7)
    w /= w.sum(1, keepdims=True)
    # the mesh is stored where the skeleton is: inside the Armature's transform (the bind pose)
    arm = trs_matrix([0.5, 0.2, -0.3], quat([0, 1, 0], 40), [0.8, 0.8, 0.8])
    pos = pos @ arm[:3, :3].T + arm[:3, 3]
    normals = normals @ arm[:3, :3].T / 0.8
    half = len(tris) // 2
    vert_sets = [np.unique(tris[:half]), np.unique(tris[half:])]
    prims = []
    for k, vs in enumerate(vert_sets):
        remap = -np.ones(len(pos), int)
        remap[vs] = np.arange(len(vs))
        t = remap[tris[:half] if k == 0 else tris[half:]]
        attrs = {"POSITION": b.accessor(pos[vs], target=34962)}
        if with_normals:
            attrs["NORMAL"] = b.accessor(normals[vs], target=34962)
        if skinned:
            order = np.argsort(-w[vs], axis=1)
            if k == 0:  # 8 influences across JOINTS_0 and JOINTS_1, normalised unsigned bytes
                j8 = np.pad(order, ((0, 0), (0, 3)))
                w8 = np.pad(np.take_along_axis(w[vs], order, 1), ((0, 0), (0, 3)))
                wb = np.round(w8 * 255).astype(int)
                wb[:, 0] += 255 - wb.sum(1)
                attrs.update(JOINTS_0=b.accessor(j8[:, :4], USHORT), WEIGHTS_0=b.accessor(wb[:, :4], UBYTE, True),
                             JOINTS_1=b.accessor(j8[:, 4:], USHORT), WEIGHTS_1=b.accessor(wb[:, 4:], UBYTE, True))
            else:  # the 4 heaviest as floats
                j4 = order[:, :4]
                w4 = np.take_along_axis(w[vs], j4, 1)
                w4 /= w4.sum(1, keepdims=True)
                attrs.update(JOINTS_0=b.accessor(j4, USHORT), WEIGHTS_0=b.accessor(w4))
        prims.append(g.Primitive(attributes=g.Attributes(**attrs), indices=b.accessor(t.ravel(), UINT, target=34963)))
    b.gltf.meshes.append(g.Mesh(name="bar", primitives=prims))
    idx = {}
    for n in reversed(names):
        kids = [idx[c] for c in names if parent[c] == n and c in idx]
        t, r, s = rest[n]
        idx[n] = b.node(n, kids, translation=list(t), rotation=list(r), scale=list(s))
    armature = b.node("Armature", [idx["Root"]], translation=[0.5, 0.2, -0.3], rotation=quat([0, 1, 0], 40),
                      scale=[0.8, 0.8, 0.8])
    mesh_node = b.node("body", mesh=0, skin=0 if skinned else None)
    b.gltf.scenes[0].nodes = [armature, mesh_node]
    if skinned:
        world = {}
        for n in names:
            t, r, s = rest[n]
            local = trs_matrix(t, r, s)
            world[n] = local if parent[n] is None else world[parent[n]] @ local
        # rounded, so that the file is the same bytes whatever numpy and BLAS compute the last bits with
        ibm = np.array([np.round(np.linalg.inv(arm @ world[n]), 6) + 0.0 for n in names])
        b.gltf.skins.append(g.Skin(joints=[idx[n] for n in names], inverseBindMatrices=b.accessor(
            ibm.transpose(0, 2, 1).reshape(-1, 16))))
        # clip "steps": STEP rotations on Mid and Tip
        t_in = b.accessor(np.array([0.0, 0.25, 0.5, 0.75]))
        rots = b.accessor(np.array([quat([1, 0, 0], a) for a in (10, 40, -20, 10)]))
        tip = b.accessor(np.array([quat([0, 0, 1], a) for a in (0, 30, 60, 0)]))
        b.gltf.animations.append(g.Animation(name="steps", samplers=[
            g.AnimationSampler(input=t_in, output=rots, interpolation="STEP"),
            g.AnimationSampler(input=t_in, output=tip, interpolation="STEP")], channels=[
            g.AnimationChannel(sampler=0, target=g.AnimationChannelTarget(node=idx["Mid"], path="rotation")),
            g.AnimationChannel(sampler=1, target=g.AnimationChannelTarget(node=idx["Tip"], path="rotation"))]))
        # clip "cubic": starts at 0.2 s; CUBICSPLINE translation of Root and rotation of SideA; LINEAR scale of Mid
        c_in = b.accessor(np.array([0.2, 0.7, 1.2]))
        tr = np.array([[0, 0, 0], [0, 0, 0], [0, 0, 0], [0.1, 0.2, 0], [0.3, 0.1, 0.2], [0, -0.1, 0],
                       [0, 0, 0], [0, 0.2, -0.1], [0, 0, 0]], float)  # (in, value, out) per key
        qs = np.array([[0, 0, 0, 0], quat([0, 1, 0], 30), [0, 0, 0, 0], [0.1, 0, 0, 0], quat([1, 1, 0], 50),
                       [0, 0.1, 0, 0], [0, 0, 0, 0], quat([0, 1, 0], -20), [0, 0, 0, 0]], float)
        sc = np.array([[1, 1, 1], [1.5, 0.7, 1.2], [0.8, 1.3, 1.0]] if uneven else
                      [[1, 1, 1], [1.5, 1.5, 1.5], [0.8, 0.8, 0.8]], float)
        b.gltf.animations.append(g.Animation(name="cubic", samplers=[
            g.AnimationSampler(input=c_in, output=b.accessor(tr), interpolation="CUBICSPLINE"),
            g.AnimationSampler(input=c_in, output=b.accessor(qs), interpolation="CUBICSPLINE"),
            g.AnimationSampler(input=c_in, output=b.accessor(sc), interpolation="LINEAR")], channels=[
            g.AnimationChannel(sampler=0, target=g.AnimationChannelTarget(node=idx["Root"], path="translation")),
            g.AnimationChannel(sampler=1, target=g.AnimationChannelTarget(node=idx["SideA"], path="rotation")),
            g.AnimationChannel(sampler=2, target=g.AnimationChannelTarget(node=idx["Mid"], path="scale"))]))
    return b.save(path)
