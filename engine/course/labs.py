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
    grader: str                     # module with ``reference_data()``, ``run_checks(reference, student)``
    intro: str = ""                 # the handout README's opening: what the lab computes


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
        "sum_terms": "return each vertex's sum of its joints' terms (the root's sum_j): row k of terms is one "
                     "joint's term for vertex vertex_of_term[k]; vertices no term names stay zero",
        "normalize_rows": "return the rows of v scaled to length 1 (rows of zeros stay zero), into out if given",
    },
    grader="engine.course.skinning_grader",
    intro="""Each joint j of the character adds its term for the vertices it influences; the character's root sums
them and draws the mesh:

    v'_i = sum_j  w_ji · T_j^W · (T_j^Bind)^-1 · v_i
    n'_i = normalise( sum_j  w_ji · N_j · n_i )      N_j: the rotation of T_j^W · (T_j^Bind)^-1 (no translation, no scale)""",
)

HTR = Lab(
    name="htr",
    title="Forward kinematics: an HTR skeleton's local and world matrices, frame by frame",
    files=("engine/animation/fk.py",),
    pieces={
        "segment_trs": "return each segment's local (translation, rotation, scale) at its frames: translation = "
                       "(base T + frame T) · to_cm, rotation = R(base) · R(frame) as quaternions x y z w "
                       "(engine.maths.euler_to_quat makes them), scale = the frame's BoneScaleFactor",
        "local_matrices": "return the 4x4 local matrices T · R · S (column vectors) of translations, unit quaternions "
                          "(engine.maths.quat_to_matrix) and uniform scales",
        "world_matrices": "return the world matrices: a root's is its local matrix, every other joint's is its "
                          "parent's world matrix times its own local one (parents come first)",
    },
    grader="engine.course.htr_grader",
    intro="""An HTR file holds each segment's base pose and, per frame, its pose relative to the base. Each joint's
local matrix, and from the root down its world matrix, follow:

    translation = (base T + frame T) · to_cm        rotation = R(base) · R(frame)        scale = BoneScaleFactor
    L_j = T · R · S          W_root = L_root          W_j = W_parent(j) · L_j""",
)

LABS = {lab.name: lab for lab in (SKINNING, HTR)}
