"""Draws a scene of characters: the ground grid, props, each character's skinned mesh and its blob shadow.

Each character hands its skinned vertex array to its own :class:`MeshRenderer` once per draw (the
characters may share bind data, never a vertex buffer); the texture is loaded once for all of them.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from pyglet import gl

from engine.rendering.camera import OrbitCamera
from engine.rendering.gl_utils import attribute, buffer, check_gl, load_program, update_buffer, upload_matrix, vertex_array
from engine.rendering.line_renderer import LineRenderer, grid
from engine.rendering.mesh_renderer import MeshRenderer
from engine.rendering.shapes import disc_fan
from engine.scene.game_object import world_positions

SKY = (0.55, 0.62, 0.70)
GROUP_FROM = 2  # characters of one data on the gpu path from which they are drawn as one instanced group
LIGHT = (0.4, 0.9, 0.6)  # towards the light


class ShadowRenderer:
    """Blob shadows: a soft dark disc on the ground under each character, alpha-blended."""

    SEGMENTS = 24

    def __init__(self, capacity: int, shade=(0.0, 0.0, 0.0), centre_alpha: float = 0.45):
        self.program = load_program("shadow")
        self.shade, self.centre_alpha = tuple(shade), centre_alpha
        self.capacity = capacity
        self.vao = vertex_array()
        gl.glBindVertexArray(self.vao)
        self.vbo = buffer(gl.GL_ARRAY_BUFFER, np.zeros((capacity * self.SEGMENTS * 3, 4), np.float32))
        attribute(0, 3, 16, 0)
        attribute(1, 1, 16, 12)
        gl.glBindVertexArray(0)
        self.count = 0

    def set(self, centres: np.ndarray, radius: float) -> None:
        data = disc_fan(centres[: self.capacity], radius, self.SEGMENTS, self.centre_alpha)
        update_buffer(gl.GL_ARRAY_BUFFER, self.vbo, data)
        self.count = len(data)

    def draw(self, view_projection: np.ndarray) -> None:
        gl.glEnable(gl.GL_BLEND)
        gl.glBlendFunc(gl.GL_SRC_ALPHA, gl.GL_ONE_MINUS_SRC_ALPHA)
        gl.glDepthMask(gl.GL_FALSE)
        self.program.use()
        upload_matrix(self.program, "view_projection", view_projection)
        gl.glUniform3f(gl.glGetUniformLocation(self.program.id, b"shade"), *self.shade)
        gl.glBindVertexArray(self.vao)
        gl.glDrawArrays(gl.GL_TRIANGLES, 0, self.count)
        gl.glBindVertexArray(0)
        self.program.stop()
        gl.glDepthMask(gl.GL_TRUE)
        gl.glDisable(gl.GL_BLEND)
        check_gl("ShadowRenderer draw")


class SceneView:
    """The camera and everything drawn for a scene; :meth:`render` draws one frame into the bound target."""

    def __init__(self, camera: OrbitCamera | None = None, capacity: int = 64, sky=SKY, light=LIGHT):
        self.camera = camera or OrbitCamera()
        self.sky, self.light = tuple(sky), tuple(light)
        self.characters: list[tuple[object, MeshRenderer]] = []
        self.groups: list = []  # CharacterGroupRenderers: characters of one data drawn in one instanced call
        self.crowds: list[tuple[object, MeshRenderer]] = []
        self.props: list[MeshRenderer] = []
        self.moving: list[tuple] = []  # (renderer, vertices about its origin, owner) of the props that move
        self.ground: MeshRenderer | None = None
        self.grid = LineRenderer(4000)
        self.show_grid = True
        self.set_grid(True, 1500.0, 100.0, (0.36, 0.42, 0.36))
        self.shadows = ShadowRenderer(capacity)
        self.shadow_radius = 28.0
        self.marked = None  # (character, ShadowRenderer, radius): a coloured disc under it (the player)
        self._textures: dict = {}  # every character's textures, loaded once
        self.timing = {"draw_ms": 0.0}
        self.skin_system = None  # the scene's SkinSystem whose batches skin into this view's buffers (see skin_into)
        self.storages: list = []  # those buffers (SharedVertices), fenced after each frame's draws

    def add_character(self, character, texture: Path | None = None) -> MeshRenderer:
        """Draw ``character``: on the CPU paths its mesh listener uploads its vertices into a buffer of its own; on
        the gpu path its renderer uploads its joint palette."""
        if character.skinning_path == "gpu":
            from engine.rendering.gpu_mesh_renderer import GpuMeshRenderer
            renderer: MeshRenderer = GpuMeshRenderer(character, texture, textures=self._textures)
        else:
            renderer = MeshRenderer(character.vertices, character.data.indices, texture, materials=character.bind_mesh,
                                    textures=self._textures)
        character.mesh_listeners.append(renderer.upload)
        self.characters.append((character, renderer))
        return renderer

    def add_characters(self, characters: list, texture: Path | None = None, tints: list | None = None,
                       group_from: int = GROUP_FROM) -> None:
        """Draw ``characters`` (each with its ``tints`` colour): those on the gpu path that share a bind data, skinned
        linearly with no morph targets, ``group_from`` or more of them, in one instanced call
        (:class:`~engine.rendering.group_renderer.CharacterGroupRenderer`); each other with a renderer of its own."""
        from engine.rendering.group_renderer import CharacterGroupRenderer, groupable
        tints = list(tints) if tints is not None else [(1.0, 1.0, 1.0)] * len(characters)
        by_data: dict[int, list[int]] = {}
        for k, character in enumerate(characters):
            if groupable(character):
                by_data.setdefault(id(character.data), []).append(k)
        grouped = set()
        for rows in by_data.values():
            if len(rows) >= group_from:
                group = CharacterGroupRenderer([characters[k] for k in rows], texture, textures=self._textures)
                group.set_tints([tints[k] for k in rows])
                self.groups.append(group)
                grouped.update(rows)
        for k, character in enumerate(characters):
            if k not in grouped:
                self.add_character(character, texture).tint = tuple(tints[k])

    def renderers(self) -> list[MeshRenderer]:
        """Every character's renderer (a group's once), then the crowds'."""
        return [r for _, r in self.characters] + self.groups + [r for _, r in self.crowds]

    def palette_uploaders(self) -> list:
        """The renderers that send palettes each frame (the gpu path's: each character's own, and the groups)."""
        from engine.rendering.gpu_mesh_renderer import GpuMeshRenderer
        return [r for _, r in self.characters if isinstance(r, GpuMeshRenderer)] + self.groups

    def skin_into(self, skin_system) -> None:
        """Let ``skin_system`` (a scene's :class:`~engine.skinning.skin_system.SkinSystem`) skin its batches straight
        into buffers this view draws from (:meth:`vertex_storage`), where the driver can map a buffer persistently."""
        from engine.rendering.mapped_buffer import buffer_storage_available
        if not buffer_storage_available():
            return
        self.skin_system = skin_system
        skin_system.use_storage(self.vertex_storage)

    def vertex_storage(self, characters: list):
        """A mapped buffer for the vertex array of a skin batch of ``characters``, drawn from by their renderers;
        None unless each is drawn here by a plain (palette or tree path) renderer."""
        from engine.rendering.shared_vertices import SharedVertices
        renderers = {id(c): r for c, r in self.characters}
        if not all(type(renderers.get(id(c))) is MeshRenderer for c in characters):
            return None
        storage = SharedVertices(renderers, on_disown=self.storages.remove)
        self.storages.append(storage)
        return storage

    def release(self) -> None:
        """Free every character's renderer (a benchmark makes many scenes in one context)."""
        if self.skin_system is not None:  # (the batches' vertices out of this view's buffers first)
            self.skin_system.use_storage(None)
            self.skin_system = None
        for character, renderer in self.characters:
            renderer.release()
            if renderer.upload in character.mesh_listeners:
                character.mesh_listeners.remove(renderer.upload)
        for group in self.groups:
            group.release()
        self.characters, self.groups = [], []

    def add_crowd(self, crowd, texture: Path | None = None) -> MeshRenderer:
        """Draw every member of ``crowd`` (a :class:`~engine.skinning.crowd.Crowd`) in one call: instanced from the
        batch's palettes when its members are on the gpu path, else one multi-draw of the batch's skinned vertices."""
        if crowd.members and crowd.members[0].skinning_path == "gpu":
            from engine.rendering.crowd_renderer import CrowdRenderer
            renderer: MeshRenderer = CrowdRenderer(crowd, texture, textures=self._textures)
        else:
            from engine.rendering.crowd_mesh_renderer import CrowdMeshRenderer
            renderer = CrowdMeshRenderer(crowd, texture, textures=self._textures)
        self.crowds.append((crowd, renderer))
        return renderer

    def add_prop(self, vertices: np.ndarray, indices: np.ndarray, colour=(0.55, 0.45, 0.35)) -> MeshRenderer:
        prop = MeshRenderer(vertices, indices.reshape(-1), None, base_colour=colour)
        prop.upload(vertices)
        self.props.append(prop)
        return prop

    def add_moving_prop(self, vertices: np.ndarray, indices: np.ndarray, owner, colour=(0.75, 0.55, 0.3)) -> MeshRenderer:
        """A prop that moves (a physics body): ``vertices`` about its own origin, drawn where ``owner``'s world matrix
        puts it, uploaded each frame (a box is 24 vertices)."""
        prop = self.add_prop(vertices, indices, colour)
        self.moving.append((prop, np.array(vertices), owner))
        return prop

    def mark(self, character, colour=(1.0, 0.8, 0.15), radius: float = 45.0) -> None:
        """A coloured disc on the ground under ``character`` (the player, in a crowd of look-alikes)."""
        self.marked = (character, ShadowRenderer(1, colour, centre_alpha=0.9), radius)

    def set_ground(self, vertices: np.ndarray, indices: np.ndarray, colour=(0.46, 0.52, 0.42)) -> None:
        """The ground: drawn first; the grid and the shadows then lie on it, under everything else."""
        self.ground = MeshRenderer(vertices, indices.reshape(-1), None, base_colour=colour)
        self.ground.upload(vertices)

    def set_grid(self, shown: bool, half: float, step: float, colour) -> None:
        """The ground's grid: ``half`` its half width, ``step`` between lines (cm); at most 4000 line ends."""
        self.show_grid = shown
        step = max(float(step), 2 * half / 999)  # within the line buffer
        self.grid.set(*grid(half=half, step=step, colour=tuple(colour)))

    def render(self) -> None:
        start = time.perf_counter()
        cam = self.camera
        gl.glClearColor(*self.sky, 1.0)
        gl.glClear(gl.GL_COLOR_BUFFER_BIT | gl.GL_DEPTH_BUFFER_BIT)
        gl.glEnable(gl.GL_DEPTH_TEST)
        vp = cam.view_projection()
        if self.ground is not None:
            self.ground.draw(vp, cam.eye, self.light)
        gl.glDisable(gl.GL_DEPTH_TEST)  # on the ground plane: over the ground, under what is drawn next
        if self.show_grid:
            self.grid.draw(vp)
        gl.glEnable(gl.GL_DEPTH_TEST)
        for prop, vertices, owner in self.moving:
            world = owner.world_matrix
            placed = vertices.copy()
            placed[:, :3] = vertices[:, :3] @ world[:3, :3].T + world[:3, 3]
            placed[:, 3:6] = vertices[:, 3:6] @ world[:3, :3].T
            prop.upload(placed)
        for prop in self.props:
            prop.draw(vp, cam.eye, self.light)
        # the discs under the characters lie on the ground, a ramp or a step: depth-tested against them, not written
        if self.marked is not None:
            character, marker, radius = self.marked
            marker.set(np.array([character.world_position]), radius)
            marker.draw(vp)
        if self.characters or self.groups or self.crowds:
            centres = [np.array([c.world_position for c, _ in self.characters]).reshape(-1, 3)]
            centres += [world_positions(group.characters) for group in self.groups]
            centres += [crowd.world_positions() for crowd, _ in self.crowds]
            self.shadows.set(np.concatenate(centres), self.shadow_radius)
            self.shadows.draw(vp)
        for renderer in self.renderers():
            renderer.draw(vp, cam.eye, self.light)
        for storage in self.storages:  # (the next skinning into them waits for these draws)
            storage.fence()
        gl.glFinish()
        self.timing["draw_ms"] = (time.perf_counter() - start) * 1000

    def pixel_of(self, point: np.ndarray, size: tuple[int, int]) -> tuple[float, float]:
        """Where a world point lands in a ``size`` image (x right, y down), for tests and overlays."""
        clip = self.camera.view_projection() @ np.append(point, 1.0)
        ndc = clip[:3] / clip[3]
        return (ndc[0] + 1) / 2 * size[0], (1 - ndc[1]) / 2 * size[1]


