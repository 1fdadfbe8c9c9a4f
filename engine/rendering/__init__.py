"""OpenGL 3.3 core rendering through pyglet: the skinned mesh, joints as lines, a grid, offscreen capture.

pyglet checks ``glGetError`` after every GL call by default, which costs more than the per-frame upload
itself; the engine switches that off (before pyglet's GL module loads) and checks errors in its own call
groups instead when ``--debug-gl`` sets :data:`engine.rendering.gl_utils.DEBUG`.

Importing this package loads no GL (pyglet's headless option has to be set before that, see
:mod:`engine.app`): the renderers are in their modules, :mod:`engine.rendering.scene_view` (``SceneView``: a
scene of characters, props and ground), :mod:`engine.rendering.character_view` (``CharacterView``: the viewer's),
:mod:`engine.rendering.mesh_renderer`, :mod:`engine.rendering.offscreen` and :mod:`engine.rendering.context`.
"""

import pyglet

pyglet.options["debug_gl"] = False

from engine.rendering.camera import OrbitCamera  # noqa: E402 - after the option above
from engine.rendering.shapes import box, ramp  # noqa: E402

__all__ = ["OrbitCamera", "box", "ramp"]
