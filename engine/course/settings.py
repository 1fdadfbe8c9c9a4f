"""Whether this copy of the project is a student's handout (the handout generator writes ``HANDOUT = True`` and the ``LAB``).

In a handout the tree path calls the lab's functions for every joint (the student's code), the palette and
GPU paths are not offered, and a stub that is not filled in yet shows the bind pose with a banner.
"""

HANDOUT = False
LAB: str | None = None  # the lab of a handout (its name in engine.course.labs)
