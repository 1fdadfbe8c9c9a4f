"""OpenGL 3.3 core rendering through pyglet: the skinned mesh, joints as lines, a grid, offscreen capture.

pyglet checks ``glGetError`` after every GL call by default, which costs more than the per-frame upload
itself; the engine switches that off (before pyglet's GL module loads) and checks errors in its own call
groups instead when ``--debug-gl`` sets :data:`engine.rendering.gl_utils.DEBUG`.
"""

import pyglet

pyglet.options["debug_gl"] = False
