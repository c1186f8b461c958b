"""The stroke library (thesis section 2.3.5): two forehands and a backhand, each with fixed rest,
backswing, finishing and comfort postures, chosen by the region of the hitting plane x_hp falls in.

Regions (world x of the hitting point; the robot faces -y, so its right hand side is -x):
    forehand_wide    x < -0.30      the ball far on the robot's right
    forehand         -0.30 <= x < 0.0
    backhand         x >= 0.0       the ball on the robot's left
The boundary at 0 was set by the joint motion from backswing to hit: for hitting points at 0 <= x <= 0.3
the backhand's largest arm-joint excursion is 0.7-1.1 rad against the central forehand's 1.3-1.7 rad.

How the postures were chosen (HittingIK on the arm-only plant, SNOPT, 25 random starts each, the
lowest cost kept): the comfort posture is the IK solution for the blade centre at the region's
centre hitting point (x = -0.55 / -0.05 / 0.50, y = -0.15, z = -0.50) with the blade facing the
opponent, 8.5 degrees up, with its comfort cost pulling towards the middle of every joint's range and
the joint limits shrunk by the largest margin that stayed feasible (0.9 / 0.6 / 0.9 rad): the thesis's
"distance to the joint limits as large as possible". The backswing moves the blade 0.22 m back
(towards the robot) and 0.15 m outwards, the finish 0.12 m forwards, 0.2 m up and 0.3 m across the
body, blade normal within 0.25 rad of the opponent's direction, each the IK solution nearest the
comfort posture with weights (1, 1, 2, 1, 10, 10, 10) (limits shrunk by 0.5 rad): the WAM's
wrist has little torque, and a first library whose backswing turned the wrist by 1.3 rad missed balls
in the closed loop because the wrist could not follow in the 0.25-0.35 s hitting stage. Every
posture keeps the elbow, wrist and blade above the table top or behind the end line
(tests/planning/test_strokes.py checks these facts on the stored numbers). The rest posture of every
stroke is `control.postures.READY` (racket before the robot, behind the end line), where the awaiting
stage returns.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from tabletennis.control.postures import READY
from tabletennis.errors import ConfigError


class StrokeKind(enum.IntEnum):
    FOREHAND_WIDE = 0
    FOREHAND = 1
    BACKHAND = 2


@dataclass(frozen=True)
class Stroke:
    """One stroke's fixed postures (7 joint angles each, rad) and the blade points they were
    designed for (world frame, m)."""

    kind: StrokeKind
    rest: np.ndarray
    backswing: np.ndarray
    comfort: np.ndarray
    finish: np.ndarray
    p_WComfort: np.ndarray
    p_WBackswing: np.ndarray
    p_WFinish: np.ndarray


def _a(*v: float) -> np.ndarray:
    return np.array(v, dtype=float)


STROKES: dict[StrokeKind, Stroke] = {
    StrokeKind.FOREHAND_WIDE: Stroke(
        StrokeKind.FOREHAND_WIDE, rest=READY,
        backswing=_a(1.17, 0.37, 0.52, 1.93, -1.85, -0.13, 0.21),
        comfort=_a(0.50, 0.20, 0.70, 2.16, -1.94, -0.32, 0.12),
        finish=_a(-0.07, 0.41, 0.61, 2.56, -2.20, -0.32, -0.10),
        p_WComfort=_a(-0.55, -0.15, -0.50), p_WBackswing=_a(-0.70, 0.07, -0.50),
        p_WFinish=_a(-0.25, -0.27, -0.30)),
    StrokeKind.FOREHAND: Stroke(
        StrokeKind.FOREHAND, rest=READY,
        backswing=_a(0.72, -0.56, 0.10, 2.58, -2.37, -1.02, 0.23),
        comfort=_a(1.11, -0.56, -0.98, 2.45, -2.80, -1.00, 0.08),
        finish=_a(1.52, -0.90, -2.04, 2.04, -3.28, -1.10, -0.10),
        p_WComfort=_a(-0.05, -0.15, -0.50), p_WBackswing=_a(-0.20, 0.07, -0.50),
        p_WFinish=_a(0.25, -0.27, -0.30)),
    StrokeKind.BACKHAND: Stroke(
        StrokeKind.BACKHAND, rest=READY,
        backswing=_a(-1.18, 0.37, -0.53, 1.71, -3.32, -0.60, -1.36),
        comfort=_a(-0.46, 0.22, -0.83, 1.92, -3.27, -0.70, -1.19),
        finish=_a(-0.03, 0.47, -0.69, 2.30, -3.05, -0.74, -1.03),
        p_WComfort=_a(0.50, -0.15, -0.50), p_WBackswing=_a(0.65, 0.07, -0.50),
        p_WFinish=_a(0.20, -0.27, -0.30)),
}

#: Region boundaries along world x [m] (module docstring).
FOREHAND_WIDE_BELOW = -0.30
BACKHAND_FROM = 0.0


def stroke_for(p_WHit) -> Stroke:
    """The stroke whose region of the hitting plane holds the hitting point."""
    p = np.asarray(p_WHit, dtype=float)
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise ConfigError(f"stroke_for needs a finite hitting point (3,), got {p!r}")
    if p[0] < FOREHAND_WIDE_BELOW:
        return STROKES[StrokeKind.FOREHAND_WIDE]
    if p[0] < BACKHAND_FROM:
        return STROKES[StrokeKind.FOREHAND]
    return STROKES[StrokeKind.BACKHAND]
