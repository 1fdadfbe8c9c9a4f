"""The glTF document checked at the reader boundary, before any array is read from it.

Every index points at something that exists, every accessor lies inside its buffer view and every view
inside its buffer, the node hierarchy is a forest, and the numbers the converter relies on are sane. A
failed check is a :class:`FormatError` naming the element (``accessors[3]``) and what was expected, so
nothing later can read past a buffer, loop on a cycle or allocate by a count the file does not hold.
"""

from __future__ import annotations

import math

import pygltflib

from engine.errors import FormatError
from engine.formats.limits import MAX_COORDINATE

COMPONENT_SIZES = {5120: 1, 5121: 1, 5122: 2, 5123: 2, 5125: 4, 5126: 4}
WIDTHS = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
FLOAT, UNSIGNED = (5126,), (5121, 5123, 5125)
# what the converter reads: attribute → (allowed types, allowed component types)
ATTRIBUTES = {"POSITION": (("VEC3",), FLOAT), "NORMAL": (("VEC3",), FLOAT), "TEXCOORD_0": (("VEC2",), FLOAT + UNSIGNED),
              "JOINTS_0": (("VEC4",), (5121, 5123)), "JOINTS_1": (("VEC4",), (5121, 5123)),
              "WEIGHTS_0": (("VEC4",), FLOAT + (5121, 5123)), "WEIGHTS_1": (("VEC4",), FLOAT + (5121, 5123))}
MAX_ZERO_ACCESSOR = 1 << 24  # an accessor without a buffer view is zeros: its count is all the file says


class Checker:
    """Checks one document; ``fail`` raises the error naming the element."""

    def __init__(self, gltf: pygltflib.GLTF2, blobs: list[bytes], path):
        self.gltf, self.blobs, self.path = gltf, blobs, path

    def fail(self, where: str, expected: str):
        raise FormatError(self.path, where, expected)

    def index(self, where: str, value, kind: str, items: list | None) -> None:
        """``value`` must index ``items`` (the document's ``kind`` list)."""
        count = len(items or [])
        if not isinstance(value, int) or isinstance(value, bool) or not 0 <= value < count:
            plural = kind + ("es" if kind.endswith("sh") else "s")
            have = {0: f"no {plural}", 1: f"one {kind} (index 0)"}.get(count, f"{count} {plural} (0 to {count - 1})")
            self.fail(where, f"refers to {kind} {value}, but the file has {have}")

    def objects(self) -> None:
        """Every element of the document's lists is an object of its kind (not null, a number or a string)."""
        g = pygltflib
        kinds = {"accessors": g.Accessor, "bufferViews": g.BufferView, "buffers": g.Buffer, "nodes": g.Node,
                 "meshes": g.Mesh, "skins": g.Skin, "animations": g.Animation, "materials": g.Material,
                 "textures": g.Texture, "images": g.Image, "scenes": g.Scene}
        for name, kind in kinds.items():
            items = getattr(self.gltf, name)
            if items is not None and not isinstance(items, list):
                self.fail(name, "expected a list")
            for k, item in enumerate(items or []):
                if not isinstance(item, kind):
                    self.fail(f"{name}[{k}]", f"expected a {kind.__name__} object, got {item!r}")
        parts = [(f"meshes[{m}].primitives", mesh.primitives, g.Primitive) for m, mesh in enumerate(self.gltf.meshes)]
        parts += [(f"animations[{a}].{name}", getattr(an, name), kind) for a, an in enumerate(self.gltf.animations)
                  for name, kind in (("samplers", g.AnimationSampler), ("channels", g.AnimationChannel))]
        for where, items, kind in parts:
            if not isinstance(items, list):
                self.fail(where, "expected a list")
            for k, item in enumerate(items):
                if not isinstance(item, kind):
                    self.fail(f"{where}[{k}]", f"expected a {kind.__name__} object, got {item!r}")
        for m, mesh in enumerate(self.gltf.meshes):
            for p, prim in enumerate(mesh.primitives):
                if not isinstance(prim.attributes, g.Attributes):
                    self.fail(f"meshes[{m}].primitives[{p}]", "expected an attributes object")
        for a, animation in enumerate(self.gltf.animations):
            for c, channel in enumerate(animation.channels):
                if not isinstance(channel.target, g.AnimationChannelTarget):
                    self.fail(f"animations[{a}].channels[{c}]", "expected a target object")

    def references(self) -> None:
        """Everything past :meth:`objects`: indices, bounds against ``blobs``, the hierarchy, kinds, ranges."""
        for k, view in enumerate(self.gltf.bufferViews or []):
            self.buffer_view(k, view)
        for k, acc in enumerate(self.gltf.accessors or []):
            self.accessor(k, acc)
        self.nodes()
        self.meshes()
        self.materials()
        self.skins()
        self.animations()

    def buffer_view(self, k: int, view) -> None:
        where = f"bufferViews[{k}]"
        self.index(where, view.buffer, "buffer", self.gltf.buffers)
        offset, length = view.byteOffset or 0, view.byteLength
        if not isinstance(length, int) or length < 1 or not isinstance(offset, int) or offset < 0:
            self.fail(where, f"byteOffset {offset} and byteLength {length} must be whole numbers, the length at least 1")
        size = len(self.blobs[view.buffer])
        if offset + length > size:
            self.fail(where, f"bytes {offset} to {offset + length} run past the end of buffer {view.buffer} "
                      f"({size} bytes)")
        stride = view.byteStride
        if stride is not None and not (isinstance(stride, int) and 4 <= stride <= 252 and stride % 4 == 0):
            self.fail(where, f"byteStride {stride} must be a multiple of 4 from 4 to 252")

    def accessor(self, k: int, acc) -> None:
        where = f"accessors[{k}]"
        if acc.componentType not in COMPONENT_SIZES:
            self.fail(where, f"componentType {acc.componentType} is not a glTF 2.0 component type "
                      f"(expected one of {', '.join(map(str, COMPONENT_SIZES))})")
        if acc.type not in WIDTHS:
            self.fail(where, f"type {acc.type!r} is not one of {', '.join(WIDTHS)}")
        if not isinstance(acc.count, int) or acc.count < 1:
            self.fail(where, f"count must be at least 1, got {acc.count}")
        item = COMPONENT_SIZES[acc.componentType] * WIDTHS[acc.type]
        offset = acc.byteOffset or 0
        if not isinstance(offset, int) or offset < 0:
            self.fail(where, f"byteOffset must be a non-negative whole number, got {offset}")
        if acc.bufferView is None:
            if acc.count > MAX_ZERO_ACCESSOR:
                self.fail(where, f"count {acc.count} with no bufferView: at most {MAX_ZERO_ACCESSOR}")
        else:
            self.index(where, acc.bufferView, "bufferView", self.gltf.bufferViews)
            view = self.gltf.bufferViews[acc.bufferView]
            stride = view.byteStride or item
            if stride < item:
                self.fail(where, f"elements of {item} bytes do not fit bufferView {acc.bufferView}'s byteStride {stride}")
            end = offset + stride * (acc.count - 1) + item
            if end > view.byteLength:
                self.fail(where, f"{acc.count} elements of {item} bytes (stride {stride}, offset {offset}) need {end} "
                          f"bytes, but bufferView {acc.bufferView} holds {view.byteLength}")
        if acc.sparse is not None:
            self.sparse(where, acc, item)

    def sparse(self, where: str, acc, item: int) -> None:
        s = acc.sparse
        if not isinstance(s.count, int) or not 1 <= s.count <= acc.count:
            self.fail(f"{where}.sparse", f"count must be 1 to {acc.count}, got {s.count}")
        if s.indices.componentType not in (5121, 5123, 5125):
            self.fail(f"{where}.sparse.indices", f"componentType {s.indices.componentType} is not an unsigned integer")
        for part, size in (("indices", COMPONENT_SIZES[s.indices.componentType]), ("values", item)):
            ref = getattr(s, part)
            self.index(f"{where}.sparse.{part}", ref.bufferView, "bufferView", self.gltf.bufferViews)
            end = (ref.byteOffset or 0) + size * s.count
            if end > self.gltf.bufferViews[ref.bufferView].byteLength:
                self.fail(f"{where}.sparse.{part}", f"needs {end} bytes, more than its bufferView holds")

    def nodes(self) -> None:
        nodes = self.gltf.nodes or []
        parent: dict[int, int] = {}
        for k, node in enumerate(nodes):
            where = f"nodes[{k}] {node.name!r}" if node.name else f"nodes[{k}]"
            for child in node.children or []:
                self.index(f"{where} children", child, "node", nodes)
                if child == k:
                    self.fail(where, "the node lists itself as its own child")
                if child in parent:
                    self.fail(where, f"node {child} is a child of both node {parent[child]} and node {k}")
                parent[child] = k
            if node.mesh is not None:
                self.index(f"{where} mesh", node.mesh, "mesh", self.gltf.meshes)
            if node.skin is not None:
                self.index(f"{where} skin", node.skin, "skin", self.gltf.skins)
            self.node_transform(where, node)
        for k in range(len(nodes)):
            seen, p = {k}, parent.get(k)
            while p is not None:
                if p in seen:
                    self.fail(f"nodes[{k}]", f"the node hierarchy has a cycle through node {p}")
                seen.add(p)
                p = parent.get(p)
        for s, scene in enumerate(self.gltf.scenes or []):
            for n in scene.nodes or []:
                self.index(f"scenes[{s}] nodes", n, "node", nodes)

    def node_transform(self, where: str, node) -> None:
        for name, size in (("matrix", 16), ("translation", 3), ("rotation", 4), ("scale", 3)):
            value = getattr(node, name)
            if value is None:
                continue
            if len(value) != size or not all(isinstance(x, (int, float)) and abs(x) <= MAX_COORDINATE for x in value):
                self.fail(f"{where} {name}", f"expected {size} finite numbers of magnitude at most {MAX_COORDINATE:g}")
        if node.rotation is not None and math.hypot(*node.rotation) < 1e-6:
            self.fail(f"{where} rotation", "a rotation quaternion must not have zero length")

    def meshes(self) -> None:
        for m, mesh in enumerate(self.gltf.meshes or []):
            for p, prim in enumerate(mesh.primitives or []):
                where = f"meshes[{m}].primitives[{p}]"
                for key, value in vars(prim.attributes).items():
                    if value is not None:
                        self.index(f"{where} {key}", value, "accessor", self.gltf.accessors)
                        if key in ATTRIBUTES:
                            self.kind_of(f"{where} {key}", value, *ATTRIBUTES[key])
                if prim.indices is not None:
                    self.index(f"{where} indices", prim.indices, "accessor", self.gltf.accessors)
                    self.kind_of(f"{where} indices", prim.indices, ("SCALAR",), UNSIGNED)
                if prim.material is not None:
                    self.index(f"{where} material", prim.material, "material", self.gltf.materials)

    def kind_of(self, where: str, index: int, types: tuple[str, ...], components: tuple[int, ...]) -> None:
        acc = self.gltf.accessors[index]
        if acc.type not in types or acc.componentType not in components:
            self.fail(where, f"accessor {index} is {acc.type} of componentType {acc.componentType}; expected "
                      f"{' or '.join(types)} of componentType {' or '.join(map(str, components))}")

    def materials(self) -> None:
        for k, material in enumerate(self.gltf.materials or []):
            pbr = material.pbrMetallicRoughness
            if pbr is not None and pbr.baseColorTexture is not None:
                self.index(f"materials[{k}] baseColorTexture", pbr.baseColorTexture.index, "texture",
                           self.gltf.textures)
        for k, texture in enumerate(self.gltf.textures or []):
            if texture.source is not None:
                self.index(f"textures[{k}] source", texture.source, "image", self.gltf.images)
        for k, image in enumerate(self.gltf.images or []):
            if image.bufferView is not None:
                self.index(f"images[{k}] bufferView", image.bufferView, "bufferView", self.gltf.bufferViews)

    def skins(self) -> None:
        for k, skin in enumerate(self.gltf.skins or []):
            where = f"skins[{k}]"
            if not skin.joints:
                self.fail(where, "a skin needs at least one joint")
            for j in skin.joints:
                self.index(f"{where} joints", j, "node", self.gltf.nodes)
            if len(set(skin.joints)) != len(skin.joints):
                self.fail(where, "a joint is listed twice")
            if skin.inverseBindMatrices is not None:
                self.index(f"{where} inverseBindMatrices", skin.inverseBindMatrices, "accessor", self.gltf.accessors)
                acc = self.gltf.accessors[skin.inverseBindMatrices]
                if acc.type != "MAT4" or acc.componentType != 5126 or acc.count < len(skin.joints):
                    self.fail(f"{where} inverseBindMatrices", f"expected {len(skin.joints)} float MAT4, got "
                              f"{acc.count} {acc.type}")

    def animations(self) -> None:
        for a, animation in enumerate(self.gltf.animations or []):
            where = f"animations[{a}]"
            if not animation.samplers or not animation.channels:
                self.fail(where, "an animation needs at least one sampler and one channel")
            for s, sampler in enumerate(animation.samplers or []):
                self.index(f"{where}.samplers[{s}] input", sampler.input, "accessor", self.gltf.accessors)
                self.index(f"{where}.samplers[{s}] output", sampler.output, "accessor", self.gltf.accessors)
                self.kind_of(f"{where}.samplers[{s}] input", sampler.input, ("SCALAR",), FLOAT)
                if sampler.interpolation not in (None, "LINEAR", "STEP", "CUBICSPLINE"):
                    self.fail(f"{where}.samplers[{s}]", f"interpolation {sampler.interpolation!r} is not LINEAR, "
                              "STEP or CUBICSPLINE")
            for c, channel in enumerate(animation.channels or []):
                self.index(f"{where}.channels[{c}] sampler", channel.sampler, "sampler", animation.samplers)
                if channel.target.node is not None:
                    self.index(f"{where}.channels[{c}] target", channel.target.node, "node", self.gltf.nodes)
