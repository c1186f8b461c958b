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
"distance to the joint limits as large as possible". The backswing moves the blade 0.18 m back
(towards the robot) and 0.08 m outwards, the finish 0.10 m forwards, 0.18 m up and 0.25 m across the
body, blade normal within 0.3 rad of the opponent's direction, each the IK solution nearest the
comfort posture with weights (12, 6, 2, 2, 10, 10, 10) (limits shrunk by 0.5 rad). Two limits of the
WAM shaped those weights: J1 turns at most 2.39 rad/s, and a quintic over the 0.25-0.35 s hitting
stage peaks near twice its mean speed, so the backswing may move J1 only about 0.3 rad from the hit
(a first library with 0.7 rad had its hitting trajectories refused by the stage machine's speed
check); and the wrist has 1-4 N m of torque, so it must not swing far either (a library that turned
it by 1.3 rad missed balls in the closed loop). Every
posture keeps the elbow, wrist and blade above the table top or behind the end line
(tests/planning/test_strokes.py checks these facts on the stored numbers). The rest posture of every
stroke is `READY` (below); the awaiting stage returns to the player's waiting posture (`CENTRAL`
by default, StageMachineConfig.waiting).

READY, the waiting posture: the racket in front of the robot, behind the table's robot-side end line,
about 0.35 m above the playing surface, blade facing the opponent. Found with InverseKinematics
(racket centre at (0.18, -0.07, -0.53) m in W, normal towards -y, joint limits shrunk by 0.35 rad):
with the table 0.30 m from the base (frames.py) the MPI lab's ready postures (models/README.md) put the
racket into the table.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from tabletennis.errors import ConfigError

#: The waiting posture (module docstring), joint angles [rad] in Barrett's convention.
READY = np.array([-0.45, -0.33, -0.48, 2.18, -3.24, -1.25, -0.49])


#: The central waiting posture: per joint, the middle of the three strokes' backswing angles (the
#: posture that minimises the worst joint travel to any of them): at the joints' speed limits at
#: most 0.36 s from each backswing, against 0.62 s from READY (J1 turns 1.47 rad from READY to the
#: forehand's). The blade rests 0.38 m above the table, 7 cm over its end, 9 cm clear of it
#: (tests/planning/test_strokes.py). On serves 0-19 of the default scenario the biomimetic player
#: hit 10 waiting here against 4 at READY, the adaptive player 17 against 16.
CENTRAL = np.array([0.16, -0.12, -0.03, 2.26, -2.60, -0.60, -0.53])

#: The waiting postures a player may use, by the name StageMachineConfig.waiting gives.
WAITING_POSTURES = {"central": CENTRAL, "ready": READY}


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
        backswing=_a(0.73, 0.36, 0.92, 2.08, -1.89, -0.14, 0.17),
        comfort=_a(0.50, 0.20, 0.70, 2.16, -1.94, -0.32, 0.12),
        finish=_a(0.39, 0.28, 0.27, 2.52, -2.13, -0.35, -0.03),
        p_WComfort=_a(-0.55, -0.15, -0.50), p_WBackswing=_a(-0.63, 0.03, -0.50),
        p_WFinish=_a(-0.30, -0.25, -0.32)),
    StrokeKind.FOREHAND: Stroke(
        StrokeKind.FOREHAND, rest=READY,
        backswing=_a(1.02, -0.60, -0.32, 2.60, -2.57, -1.05, 0.25),
        comfort=_a(1.11, -0.56, -0.98, 2.45, -2.80, -1.00, 0.08),
        finish=_a(1.38, -1.06, -1.92, 2.18, -3.11, -1.02, -0.02),
        p_WComfort=_a(-0.05, -0.15, -0.50), p_WBackswing=_a(-0.13, 0.03, -0.50),
        p_WFinish=_a(0.20, -0.25, -0.32)),
    StrokeKind.BACKHAND: Stroke(
        StrokeKind.BACKHAND, rest=READY,
        backswing=_a(-0.70, 0.34, -0.98, 1.92, -3.31, -0.52, -1.31),
        comfort=_a(-0.46, 0.22, -0.83, 1.92, -3.27, -0.70, -1.19),
        finish=_a(-0.38, 0.37, -0.44, 2.27, -3.11, -0.74, -1.08),
        p_WComfort=_a(0.50, -0.15, -0.50), p_WBackswing=_a(0.58, 0.03, -0.50),
        p_WFinish=_a(0.25, -0.25, -0.32)),
}

#: Region boundaries along world x [m] (module docstring).
FOREHAND_WIDE_BELOW = -0.30
BACKHAND_FROM = 0.0


#: A stroke already chosen for a ball is kept while its hitting point stays within this much of
#: the stroke's region [m]: a prediction wavering across a boundary would otherwise swap strokes
#: whose postures differ by up to 2.7 rad at J1 (forehand / backhand at x = 0).
STROKE_HYSTERESIS = 0.15

_REGIONS = {StrokeKind.FOREHAND_WIDE: (-np.inf, FOREHAND_WIDE_BELOW),
            StrokeKind.FOREHAND: (FOREHAND_WIDE_BELOW, BACKHAND_FROM),
            StrokeKind.BACKHAND: (BACKHAND_FROM, np.inf)}


def stroke_for(p_WHit, prefer: StrokeKind | None = None) -> Stroke:
    """The stroke whose region of the hitting plane holds the hitting point; `prefer` (the stroke
    already chosen for this ball) while the point is within STROKE_HYSTERESIS of its region."""
    p = np.asarray(p_WHit, dtype=float)
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise ConfigError(f"stroke_for needs a finite hitting point (3,), got {p!r}")
    if prefer is not None:
        lo, hi = _REGIONS[StrokeKind(prefer)]
        if lo - STROKE_HYSTERESIS <= p[0] < hi + STROKE_HYSTERESIS:
            return STROKES[StrokeKind(prefer)]
    if p[0] < FOREHAND_WIDE_BELOW:
        return STROKES[StrokeKind.FOREHAND_WIDE]
    if p[0] < BACKHAND_FROM:
        return STROKES[StrokeKind.FOREHAND]
    return STROKES[StrokeKind.BACKHAND]
