"""OpenGL 3.3 core rendering through pyglet: the skinned mesh, joints as lines, a grid, offscreen capture."""
