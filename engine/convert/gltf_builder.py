"""A small GLB builder over pygltflib: accessors packed into one binary buffer, nodes, saving atomically."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pygltflib as g

from engine.formats.files import atomic_write_bytes

FLOAT, UBYTE, USHORT, UINT = 5126, 5121, 5123, 5125
ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER = 34962, 34963
TYPES = {1: "SCALAR", 2: "VEC2", 3: "VEC3", 4: "VEC4", 16: "MAT4"}


class Builder:
    def __init__(self):
        self.gltf = g.GLTF2(scene=0, scenes=[g.Scene(nodes=[])], nodes=[], meshes=[], skins=[], animations=[],
                            accessors=[], bufferViews=[], buffers=[])
        self.blob = bytearray()

    def accessor(self, data, component=FLOAT, normalized=False, target=None) -> int:
        data = np.asarray(data)
        width = 1 if data.ndim == 1 else data.shape[1]
        dtype = {FLOAT: "<f4", UBYTE: "<u1", USHORT: "<u2", UINT: "<u4"}[component]
        raw = data.astype(dtype).tobytes()
        while len(self.blob) % 4:
            self.blob.append(0)
        self.gltf.bufferViews.append(g.BufferView(buffer=0, byteOffset=len(self.blob), byteLength=len(raw),
                                                  target=target))
        self.blob.extend(raw)
        acc = g.Accessor(bufferView=len(self.gltf.bufferViews) - 1, componentType=component, count=len(data),
                         type=TYPES[width], normalized=normalized or None)
        if component == FLOAT and data.ndim == 2 and width <= 4:
            acc.min, acc.max = data.min(0).tolist(), data.max(0).tolist()
        if component == FLOAT and data.ndim == 1:
            acc.min, acc.max = [float(data.min())], [float(data.max())]
        self.gltf.accessors.append(acc)
        return len(self.gltf.accessors) - 1

    def buffer_view(self, raw: bytes) -> int:
        """Raw bytes (an image, say) as a buffer view of their own."""
        while len(self.blob) % 4:
            self.blob.append(0)
        self.gltf.bufferViews.append(g.BufferView(buffer=0, byteOffset=len(self.blob), byteLength=len(raw)))
        self.blob.extend(raw)
        return len(self.gltf.bufferViews) - 1

    def node(self, name, children=(), **kw) -> int:
        self.gltf.nodes.append(g.Node(name=name, children=list(children), **kw))
        return len(self.gltf.nodes) - 1

    def save(self, path) -> Path:
        """Write the GLB (to a temporary name beside ``path``, then renamed)."""
        self.gltf.buffers = [g.Buffer(byteLength=len(self.blob))]
        self.gltf.set_binary_blob(bytes(self.blob))
        atomic_write_bytes(path, b"".join(self.gltf.save_to_bytes()))
        return Path(path)
