"""Feasibility of planned segments: position, speed and torque (inverse dynamics against the motors'
envelope) checked along the way; rest-ending segments time-scaled to the shortest feasible."""

from __future__ import annotations

import numpy as np
import pytest

from tabletennis.frames import SceneConfig
from tabletennis.planning.ik import HittingIK, IKConfig
from tabletennis.planning.limits import Feasibility, FeasibilityConfig
from tabletennis.quintic import Segment
from tabletennis.planning.strokes import READY, STROKES, StrokeKind
from tabletennis.world.actuators import available_torque


@pytest.fixture(scope="module")
def feasibility():
    ik = HittingIK(IKConfig(), scene=SceneConfig())
    return Feasibility(FeasibilityConfig(), ik.limits, scene=SceneConfig())


BACKSWING = STROKES[StrokeKind.FOREHAND].backswing


def test_holding_still_is_feasible_and_the_torque_is_the_gravity_load(feasibility):
    hold = Segment.hold(0.0, READY)
    assert feasibility.check(hold) == ""
    tau = feasibility.torques(READY[None], np.zeros((1, 7)), np.zeros((1, 7)))[0]
    # The arm hangs from the ceiling: J1's axis is vertical (no gravity load), the rest is small.
    assert abs(tau[0]) < 1e-9 and np.all(np.abs(tau) < 0.2 * feasibility.limits.tau_max)


def test_a_backswing_in_the_thesis_time_is_too_fast_and_the_fitted_one_is_not(feasibility):
    fast = Segment.make(0.0, 0.35, READY, 0.0, 0.0, BACKSWING, 0.0, 0.0)
    assert "joint 1 needs" in feasibility.check(fast) and "speed limit" in feasibility.check(fast)
    make = lambda a, b: Segment.make(a, b, READY, 0.0, 0.0, BACKSWING, 0.0, 0.0)  # noqa: E731
    seg, why = feasibility.fit_rest_segment(make, 0.0, 0.35)
    assert why == ""
    T = seg.t1 - seg.t0
    # J1 turns 1.47 rad: at its 2.39 rad/s limit a quintic needs at least 1.875 x 1.47 / 2.39 s.
    assert T >= 1.875 * abs(BACKSWING[0] - READY[0]) / 2.39
    assert feasibility.check(seg) == ""
    shorter = make(0.0, T - 2 * feasibility.config.time_resolution)
    assert feasibility.check(shorter) != ""          # the shortest, to the fitting's resolution


def test_the_torque_check_uses_what_the_motor_gives_at_speed(feasibility):
    # A wrist flick: J5 (3 N m) from rest to rest over 0.5 rad in 0.1 s needs more than its motor
    # gives at the speed it has reached; the same move over 0.15 s does not.
    q1 = READY.copy()
    q1[4] += 0.5
    why = feasibility.check(Segment.make(0.0, 0.1, READY, 0.0, 0.0, q1, 0.0, 0.0))
    assert why.startswith("joint 5 needs") and "N m its motor gives at" in why
    assert feasibility.check(Segment.make(0.0, 0.15, READY, 0.0, 0.0, q1, 0.0, 0.0)) == ""
    lo, hi = available_torque(np.array([19.0]), np.array([1.0]), np.array([38.1]))
    assert hi[0] == pytest.approx(1.0 - 19.0 / 38.1)


def test_positions_beyond_the_limits_are_named(feasibility):
    far = READY.copy()
    far[3] = feasibility.limits.q_hi[3] + 0.2
    seg = Segment.make(0.0, 3.0, READY, 0.0, 0.0, far, 0.0, 0.0)
    assert feasibility.check(seg).startswith("joint 4 passes its position limit")
