"""Everything drawn for one skinned character: lit mesh, joints (optionally x-ray), grid, background."""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pyglet import gl

from engine.rendering.camera import OrbitCamera
from engine.rendering.line_renderer import LineRenderer, grid
from engine.rendering.mesh_renderer import MeshRenderer
from engine.scene.component import Component
from engine.skinning import SkinnedGameObject

LAB_GREY = (0.5, 0.5, 0.5)
BONE_COLOUR = np.array([1.0, 1.0, 1.0])
SELECTED_COLOUR = np.array([1.0, 0.8, 0.1])


XRAY_OPACITY = 0.3


@dataclass
class ViewOptions:
    """``bones``: the joints drawn over the mesh; ``xray``: the mesh see-through, with the joints inside."""

    texture: bool = True
    bones: bool = False
    xray: bool = False
    mesh: bool = True
    grid: bool = True
    selected: int | None = None
    heat: bool = False  # the selected joint's weights as a heat map (the CPU paths)

    @property
    def joints_shown(self) -> bool:
        return self.bones or self.xray or not self.mesh


class CharacterView(Component):
    """A component on the character's root: it receives the skinned mesh once per frame and draws it."""

    def __init__(self, character: SkinnedGameObject, texture: Path | None = None, gpu: bool = False):
        """``texture``: one image laid over every material (default: each material's own map_Kd)."""
        self.character = character
        self.options = ViewOptions()
        self.camera = OrbitCamera()
        character.pose_mesh()  # first skinned arrays to size the buffers
        if gpu:
            from engine.rendering.gpu_mesh_renderer import GpuMeshRenderer
            self.mesh = GpuMeshRenderer(character, texture)
            character.skinning_path = "gpu"
        else:
            self.mesh = MeshRenderer(character.vertices, character.data.indices, texture, materials=character.bind_mesh)
        self.mesh_has_texture = self.mesh.use_texture  # whether any material (or --texture) has an image
        self.options.texture = self.mesh.use_texture
        self._heat_joint: int | None = None  # the joint whose weights the mesh shows
        character.mesh_listeners.append(self.upload)
        n_joints = len(character.joints)
        self.bones = LineRenderer(2 * n_joints + n_joints + 1)
        self.grid = LineRenderer(2000)
        self.grid.set(*grid())
        self.timing = {"upload_ms": 0.0, "draw_ms": 0.0}
        self.frame_clip()
        character.add_component(self)

    def frame_clip(self) -> None:
        """Aim the camera so the whole current clip stays in view (its bounding box over all its frames)."""
        from engine.rendering.framing import clip_bounds
        self.camera.frame(*clip_bounds(self.character))

    def upload(self, arrays: dict[str, np.ndarray]) -> None:
        start = time.perf_counter()
        self.mesh.upload(arrays)
        self.timing["upload_ms"] = (time.perf_counter() - start) * 1000

    def draw(self) -> None:
        """Called by ``character.draw()`` after the mesh was handed over: render everything."""
        start = time.perf_counter()
        self.render()
        gl.glFinish()
        self.timing["draw_ms"] = (time.perf_counter() - start) * 1000

    def render(self) -> None:
        o, cam = self.options, self.camera
        gl.glClearColor(*LAB_GREY, 1.0)
        gl.glClear(gl.GL_COLOR_BUFFER_BIT | gl.GL_DEPTH_BUFFER_BIT)
        gl.glEnable(gl.GL_DEPTH_TEST)
        gl.glEnable(gl.GL_PROGRAM_POINT_SIZE)
        vp = cam.view_projection()
        if o.grid:
            self.grid.draw(vp)
        if o.mesh:
            self.mesh.use_texture = o.texture
            self._heat()
            self.mesh.draw(vp, cam.eye, opacity=XRAY_OPACITY if o.xray else 1.0)
        if o.joints_shown:
            self._draw_bones(vp)

    def _heat(self) -> None:
        """Show (or stop showing) the selected joint's weights; the map reaches the buffer with the next upload."""
        wanted = self.options.selected if self.options.heat and self.character.skinning_path != "gpu" else None
        if wanted == self._heat_joint:
            return
        from engine.rendering.heat_map import joint_weights
        self._heat_joint = wanted
        self.mesh.heat = None if wanted is None else joint_weights(self.character.data, wanted)
        self.mesh.upload(self.character.vertices)

    def _draw_bones(self, vp: np.ndarray) -> None:
        """The joints as lines and points, drawn over everything (they sit inside the mesh)."""
        c = self.character
        world = c.joint_world_matrices()
        segments = c.skeleton.bone_segments(world)
        child = np.nonzero(c.skeleton.parents >= 0)[0]
        colours = np.tile(BONE_COLOUR, (len(segments), 2, 1))
        joint_colours = np.tile(BONE_COLOUR, (len(world), 1))
        if self.options.selected is not None:
            colours[child == self.options.selected] = SELECTED_COLOUR
            joint_colours[self.options.selected] = SELECTED_COLOUR
        points = np.vstack([segments.reshape(-1, 3), world[:, :3, 3]])
        selected = self.options.selected
        extra = [world[selected, :3, 3]] if selected is not None else []
        self.bones.set(np.vstack([points, *extra]) if extra else points,
                       np.vstack([colours.reshape(-1, 3), joint_colours, *[SELECTED_COLOUR[None]] * len(extra)]))
        gl.glDisable(gl.GL_DEPTH_TEST)
        gl.glLineWidth(1.0)  # wide lines are not in the core profile
        self.bones.draw(vp, gl.GL_LINES, count=len(segments) * 2)
        self.bones.draw(vp, gl.GL_POINTS, point_size=7.0, first=len(segments) * 2, count=len(world))
        if extra:  # the selected joint, large enough to find at a glance
            self.bones.draw(vp, gl.GL_POINTS, point_size=16.0, first=len(segments) * 2 + len(world), count=1)
        gl.glEnable(gl.GL_DEPTH_TEST)
