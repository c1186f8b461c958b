"""Seeded episodes of both players: every serve inside the WAM's limits and clear of the table, the arm
starting at its waiting posture, and the hit rates measured on these serves.

Measured (default chapter-2 scenario, noisy perception, serves 0-7, both waiting at the central
posture, 2026-12-15): adaptive 7 of 8 hit and returned (one refused: the blade would meet the table);
the biomimetic (fixed-plane) player 4 of 8 hit. The floors below leave a margin of two serves.
"""

import numpy as np
import pytest

from tabletennis.evaluation.episode import Session
from tabletennis.planning.strokes import CENTRAL
from tabletennis.scenario import Scenario

SERVES = range(8)
FLOORS = {"adaptive": 5, "biomimetic": 2}


@pytest.fixture(scope="module", params=sorted(FLOORS))
def played(request):
    session = Session(Scenario(), player=request.param)
    runs = [session.run(k, trajectories=True) for k in SERVES]
    return request.param, session, runs


def test_no_serve_exceeds_a_limit_or_touches_the_table(played):
    _, session, runs = played
    lim = session.limits
    for row, arr in runs:
        assert row["max_joint_speed_ratio"] <= 1.0, row["index"]
        assert row["max_joint_torque_ratio"] <= 1.0, row["index"]
        assert np.all(arr["q"] >= lim.q_lo - 1e-6) and np.all(arr["q"] <= lim.q_hi + 1e-6)
        assert row["arm_table_depth_m"] == 0.0, row["index"]
        assert row["racket_link_depth_m"] == 0.0, row["index"]


def test_the_arm_starts_at_rest_at_its_waiting_posture(played):
    _, session, runs = played
    waiting = session.player.waiting_posture
    assert np.allclose(waiting, CENTRAL)
    for _, arr in runs:
        assert np.allclose(arr["q"][0], waiting, atol=1e-9)
        assert np.allclose(arr["v"][0], 0.0, atol=1e-9)
        # Nothing moves before the serve (launched EpisodeConfig.lead after the start).
        before = arr["t"] < session.episode.lead
        assert np.max(np.abs(arr["q"][before] - waiting)) < 1e-4


def test_the_hit_rate_is_at_least_its_measured_floor(played):
    player, _, runs = played
    hits = sum(row["result"] == "hit" for row, _ in runs)
    assert hits >= FLOORS[player], [row["reason"] for row, _ in runs]


def test_a_refused_ball_that_bounces_off_the_arm_at_rest_is_not_a_hit():
    # Default scenario, serve 6: the thesis's player lets the ball go (its crossing needs more than
    # the arm can do) and it then bounces off the racket at rest. The racket met it, but no stroke
    # was planned for it: refused, with the player's reason, and not on court.
    from tabletennis.evaluation.episode import Session
    from tabletennis.scenario import Scenario

    row = Session(Scenario(), player="biomimetic").run(6)
    assert row["result"] == "refused" and not row["on_court"]
    assert "then the ball met the racket with no stroke planned" in row["reason"]
    assert row["first_touch"] is not None and row["p_WTarget"] is None
