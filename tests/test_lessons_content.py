"""The lessons' statements about numbers and physics are true (lessons/NN-*.md, issue 13).

Each test takes a step's own set-up (``lessons.scene_at``) and checks what the step's text or
explanation says with ``rpr_core``: a value it quotes, a sign, "the energy stays flat", "the
slide does not hit its stop", what an end stop keeps. A lesson that changes its numbers without
changing its words (or the other way round) fails here.
"""

from __future__ import annotations

import math

import numpy as np

import rpr_core
from lessons import find_lesson, scene_at
from lessons.check import Scene, evaluate_scene  # noqa: F401
from rpr_core import RPRParams


def step_scene(lesson: str, title: str) -> Scene:
    """The scene of the step of ``lesson`` whose title contains ``title``."""
    les = find_lesson(lesson)
    hits = [i for i, s in enumerate(les.steps) if title in s.title]
    assert len(hits) == 1, f"{lesson}: {len(hits)} steps titled like {title!r}"
    return scene_at(les, hits[0])


def step_text(lesson: str, title: str) -> str:
    les = find_lesson(lesson)
    (step,) = [s for s in les.steps if title in s.title]
    out = step.text
    if step.task is not None:
        t = step.task
        out += "\n".join(["", t.prompt, t.explain, *t.hints, *t.options])
    return out


def arm(scene: Scene) -> RPRParams:
    return scene.arm()


# -- 01: DH frames -------------------------------------------------------------------------------

def test_01_dh_offsets_are_the_angles_the_text_explains() -> None:
    """θ1 = 90° + q1 because x1 is link 1's direction turned by 90°; d2 = l1 + q2 is |o2 − o1|;
    θ3 = q3 − 90° because x2 is perpendicular to the slide and x3 along link 3."""
    sc = step_scene("01", "The DH table")
    p, q = arm(sc), np.array(sc.q)
    T = rpr_core.frame_transforms(q, p)  # T_0_1, T_0_2, T_0_3
    x1, z1 = T[0][:3, 0], T[0][:3, 2]
    link1 = np.array([math.cos(q[0]), math.sin(q[0]), 0.0])
    assert np.allclose(z1, link1)
    assert math.isclose(math.atan2(x1[1], x1[0]), q[0] + math.pi / 2)
    assert math.isclose(np.linalg.norm(T[1][:3, 3] - T[0][:3, 3]), p.l1 + q[1])
    x2, x3 = T[1][:3, 0], T[2][:3, 0]
    assert np.allclose(x2, x1)
    link3 = np.array([math.cos(q[0] + q[2]), math.sin(q[0] + q[2]), 0.0])
    assert np.allclose(x3, link3)
    angle_x2_x3 = math.atan2(np.cross(x2, x3)[2], x2 @ x3)
    assert math.isclose(angle_x2_x3, q[2] - math.pi / 2)


def test_01_end_effector_is_along_x3_from_joint_3() -> None:
    sc = step_scene("01", "The end effector from")
    p, q = arm(sc), sc.q
    xe = rpr_core.end_effector_position(q, p)
    assert math.isclose(xe[0], 0.7 * math.cos(0.3) + 0.4 * math.cos(0.7), abs_tol=1e-12)
    assert math.isclose(xe[0], 0.9747, abs_tol=1e-4)
