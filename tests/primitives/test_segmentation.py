"""Cutting recorded strokes into submovements (thesis 3.3.3: contact, zero velocity, change of
direction), on scripted strokes whose submovements are known."""

import math

import numpy as np
import pytest

from tabletennis.errors import ConfigError, DmpError
from tabletennis.primitives.segmentation import (FOLLOW_THROUGH, HITTING, PREPARATION, RETURN,
                                                 SegmentationConfig, boundaries, segment)
from tabletennis.quintic import Segment as Quintic

RATE = 500.0
Q_REST = np.array([0.0, -0.5, 0.0, 1.8, 0.0, 0.3, 0.0])
Q_BACK = Q_REST + np.array([-0.6, 0.1, 0.2, -0.2, 0.1, 0.1, 0.0])
Q_HIT = Q_REST + np.array([0.5, 0.2, -0.2, 0.1, -0.1, 0.0, 0.1])
QD_HIT = np.array([2.0, 0.5, -0.8, 0.4, -0.3, -0.5, 0.6])


def scripted_stroke():
    """Rest; backswing 0.2-0.7 s (to rest); hit 0.7-1.0 s (contact at 1.0 with QD_HIT); follow-through
    1.0-1.3 s (to rest); return 1.3-1.9 s; rest to 2.1 s."""
    q_finish = Q_HIT + 0.12 * QD_HIT
    parts = [(0.2, Quintic.hold(0.0, Q_REST)), (0.7, Quintic.make(0.2, 0.7, Q_REST, 0, 0, Q_BACK, 0, 0)),
             (1.0, Quintic.make(0.7, 1.0, Q_BACK, 0, 0, Q_HIT, QD_HIT, 0)),
             (1.3, Quintic.make(1.0, 1.3, Q_HIT, QD_HIT, 0, q_finish, 0, 0)),
             (1.9, Quintic.make(1.3, 1.9, q_finish, 0, 0, Q_REST, 0, 0)),
             (math.inf, Quintic.hold(1.9, Q_REST))]
    t = np.arange(0.0, 2.1 + 0.5 / RATE, 1.0 / RATE)
    q, qd = np.zeros((t.size, 7)), np.zeros((t.size, 7))
    for k, tk in enumerate(t):
        seg = next(s for end, s in parts if tk < end)
        q[k], qd[k], _ = seg.at(float(tk))
    return t, q, qd


def test_a_scripted_stroke_splits_into_its_four_submovements():
    t, q, qd = scripted_stroke()
    parts = segment(t, q, qd, t_contact=1.0)
    assert [p.label for p in parts] == [PREPARATION, HITTING, FOLLOW_THROUGH, RETURN]
    # Where each starts and ends [s]: the motion leaves / reaches rest within a few percent of its
    # duration (the rest threshold is 2 % of the peak speed), the contact to the sample.
    expected = [(0.2, 0.7), (0.7, 1.0), (1.0, 1.3), (1.3, 1.9)]
    for p, (a, b) in zip(parts, expected):
        assert abs(t[p.start] - a) < 0.05 and abs(t[p.end] - b) < 0.1, (p, a, b)
    hit = parts[1]
    assert (hit.begins, hit.ends) == ("zero_velocity", "contact") and t[hit.end] == 1.0
    assert parts[2].begins == "contact" and parts[2].ends == "zero_velocity"


def test_velocities_from_finite_differences_give_the_same_submovements():
    t, q, qd = scripted_stroke()
    with_qd = [(p.label, p.start, p.end) for p in segment(t, q, qd, t_contact=1.0)]
    without = [(p.label, p.start, p.end) for p in segment(t, q, None, t_contact=1.0)]
    assert [w[0] for w in without] == [w[0] for w in with_qd]
    assert all(abs(a[1] - b[1]) <= 2 and abs(a[2] - b[2]) <= 2 for a, b in zip(with_qd, without))


def test_a_turn_without_stopping_is_a_change_of_direction():
    # Joint 1 swings back and forward (its velocity 3 cos(pi t / T) changes sign at T / 2) while
    # joint 2 keeps moving at 0.3 rad/s: the arm never rests, its direction reverses at T / 2.
    T = 0.5
    t = np.arange(0.0, T + 0.5 / RATE, 1.0 / RATE)
    qd = np.zeros((t.size, 2))
    qd[:, 0] = 3.0 * np.cos(math.pi * t / T)
    qd[:, 1] = 0.3
    q = np.cumsum(qd, axis=0) / RATE
    found = boundaries(t, q, qd)
    kinds = [(round(float(t[k]), 3), kind) for k, kind in found]
    assert kinds[0][1] == "start" and kinds[-1][1] == "end"
    turns = [tk for tk, kind in kinds if kind == "direction"]
    assert len(turns) == 1 and abs(turns[0] - T / 2) < 0.01
    # A gentler turn (joint 2 dominant) is no change of direction.
    qd[:, 1] = 3.0
    assert all(kind != "direction" for _, kind in boundaries(t, np.cumsum(qd, 0) / RATE, qd))


def test_speeds_scaled_per_joint_let_a_slow_joint_count():
    # Joint 1 moves at its (low) limit while joint 2 only drifts: scaled by the limits, joint 1's
    # stop is found although joint 2's raw speed is larger all the time.
    t = np.arange(0.0, 1.0 + 0.5 / RATE, 1.0 / RATE)
    qd = np.zeros((t.size, 2))
    qd[:, 0] = np.where(t < 0.5, 2.0 * np.sin(2 * math.pi * t) ** 2, 0.0)
    qd[:, 1] = 5.0 + 0.01 * np.sin(3 * t)
    q = np.cumsum(qd, axis=0) / RATE
    scaled = boundaries(t, q, qd, speed_scale=[2.4, 1000.0])
    assert any(kind == "zero_velocity" and abs(t[k] - 0.5) < 0.05 for k, kind in scaled)


def test_bad_recordings_and_configs_are_named():
    t, q, qd = scripted_stroke()
    with pytest.raises(DmpError, match="increase strictly"):
        segment(t[::-1], q, qd)
    with pytest.raises(DmpError, match="shape"):
        segment(t, q[:-1], qd)
    with pytest.raises(DmpError, match="t_contact"):
        segment(t, q, qd, t_contact=5.0)
    with pytest.raises(DmpError, match="speed_scale"):
        segment(t, q, qd, speed_scale=[1.0, -1.0])
    with pytest.raises(ConfigError, match="rest_fraction"):
        SegmentationConfig(rest_fraction=0.9)
