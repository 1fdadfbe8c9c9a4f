"""The labs a handout can be made for, in one place: what each asks, in which files, and how it is graded.

A lab's pieces are marked in the project's source by comment lines ``# lab-solution: begin LAB/PIECE`` and
``# lab-solution: end``; the handout replaces each marked region with a stub that raises
``NotImplementedError`` with the piece's instruction.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Lab:
    name: str
    title: str
    files: tuple[str, ...]          # the files the students edit (and sign)
    pieces: dict[str, str]          # piece → the instruction the stub raises
    grader: str                     # module with ``checks(reference) -> list[Check]``


SKINNING = Lab(
    name="skinning",
    title="Linear blend skinning: v'_i = sum_j w_ji · T_j^W · (T_j^Bind)^-1 · v_i",
    files=("engine/skinning/equation.py",),
    pieces={
        "skinning_matrix": "return T_j^W · (T_j^Bind)^-1: the joint's world matrix times the inverse of its bind "
                           "matrix (4x4, column vectors)",
        "normal_matrix": "return the 3x3 rotation that normals get from the skinning matrix: no translation, and "
                         "no scale (the inverse-transpose of its 3x3 part, with the scale divided out)",
        "joint_term": "write w_ji · M · v_i into out[:, 0:3] and w_ji · N · n_i into out[:, 3:6] for every row "
                      "(w v, w, w n) of weighted_rows (M is the 3x4 skinning matrix, N the normal rotation)",
        "normalize_rows": "return the rows of v scaled to length 1 (rows of zeros stay zero), into out if given",
    },
    grader="engine.course.skinning_grader",
)

LABS = {lab.name: lab for lab in (SKINNING,)}
