"""``SharedVertices``: a scene's skin batch's vertex array as one persistently mapped GL buffer, drawn from.

The scene's :class:`~engine.skinning.skin_system.SkinSystem` blends every palette-path character of one data into one
(N, G, 8) array; a :class:`~engine.rendering.scene_view.SceneView` hands it this storage for that array
(:meth:`SceneView.vertex_storage <engine.rendering.scene_view.SceneView.vertex_storage>`), so the batch skins
straight into the buffer the GPU reads. Each character keeps its own renderer (its tint, its materials, its draw
order) and draws its row, from vertex ``k * G`` (:meth:`MeshRenderer.draw_from
<engine.rendering.mesh_renderer.MeshRenderer.draw_from>`): no character's vertices are copied each frame. The view
fences each storage after its draws; the batch waits on the fence before it writes again.
"""

from __future__ import annotations

from engine.rendering.mapped_buffer import MappedStorage
from engine.rendering.mesh_renderer import MeshRenderer


class SharedVertices(MappedStorage):
    """A skin group's vertex array in one mapped buffer; ``renderers``: each character's renderer, by ``id``."""

    def __init__(self, renderers: dict[int, MeshRenderer], on_disown=None):
        super().__init__(mapped=True)
        self.renderers = renderers
        self.drawing: list[MeshRenderer] = []
        self.on_disown = on_disown  # (called with this storage once no character is in it: the view forgets it)

    def adopt(self, characters: list) -> None:
        """The characters' vertices are the array's rows now: their renderers draw from them."""
        rows = self.array.shape[1]
        self.drawing = [self.renderers[id(character)] for character in characters]
        for k, renderer in enumerate(self.drawing):
            renderer.draw_from((self.name, k * rows))

    def disown(self) -> None:
        """The characters have their own arrays again: their renderers draw (and upload) their own buffers, and this
        buffer is deleted."""
        for renderer in self.drawing:
            renderer.draw_from(None)
        self.drawing = []
        self.release()
        if self.on_disown is not None:
            self.on_disown(self)
