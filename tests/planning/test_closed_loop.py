"""The closed loop over seeded serves: world + player (perception -> planner -> inverse-dynamics
controller) as `tabletennis evaluate` runs it (evaluation/episode.py), outcomes from the world's
impact record (evaluation/outcome.py).

The players see the true ball state at the camera's frames (`perception.source: true`, the thesis's
"true ball state" of section 2.4.1): this measures planning and execution, not the filter (the
perception chain has its own statistics in tests/perception/test_perception_in_world.py), and keeps
20 serves at 0.2-0.4 s each. Floors and bounds come from measurement (scenario seed 0 below; seeds
1-3 measured for the margins), each figure in a comment beside it.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from tabletennis.evaluation.episode import Session
from tabletennis.perception.config import PerceptionSource
from tabletennis.scenario import Scenario, load_scenario

SERVES = 20
CHAPTER3 = Path(__file__).resolve().parents[2] / "scenarios" / "thesis_chapter3.yaml"


def _true_state(scenario: Scenario) -> Scenario:
    return dataclasses.replace(scenario, perception=dataclasses.replace(
        scenario.perception, source=PerceptionSource.TRUE))


def _rows(scenario: Scenario, player: str) -> list[dict]:
    session = Session(_true_state(scenario), player=player)
    return [session.run(k) for k in range(SERVES)]


@pytest.fixture(scope="module")
def adaptive_rows():
    # The chapter-2 setup (the launcher's 2 m x 0.75 m area), the player that chooses where along
    # the predicted path to meet the ball.
    return _rows(Scenario(seed=0), "adaptive")


@pytest.fixture(scope="module")
def biomimetic_rows():
    # The thesis's player (the fixed hitting plane) on the thesis's chapter-3 serves (1.1 m x 0.3 m,
    # no drag, the target fixed at the court's centre).
    return _rows(load_scenario(CHAPTER3).with_seed(0), "biomimetic")


def _on_court_errors(rows) -> np.ndarray:
    return np.array([r["target_error_m"] for r in rows if r["result"] == "hit" and r["on_court"]])


def _t_hit_errors(rows) -> np.ndarray:
    return np.abs([r["t_hit_error_s"] for r in rows
                   if r["result"] == "hit" and r["t_hit_error_s"] is not None])


def test_the_adaptive_player_returns_most_serves_near_their_targets(adaptive_rows):
    rows = adaptive_rows
    hits = [r for r in rows if r["result"] == "hit"]
    on_court = _on_court_errors(rows)
    # Measured (seeds 0 / 1 / 2 / 3): 17 / 18 / 16 / 18 of 20 hit, 17 / 16 / 13 / 15 on the
    # opponent's court; the rest were refused (named in the row), 1 missed in 80.
    assert len(hits) >= 14
    assert on_court.size >= 12
    # Landing error of the returns on court, median: 1.6 / 1.5 / 2.5 / 1.4 cm. (With the IK's
    # blade-normal tolerance ten times larger, 0.02 rad, it is 7.9 cm on seed 0: the blade's tilt
    # turns the return by about twice the tilt.)
    assert np.median(on_court) < 0.04
    # Met when it was planned: median |impact time - planned time| 0.23 / 0.31 / 0.30 / 0.19 ms.
    assert np.median(_t_hit_errors(rows)) < 1e-3
    for r in rows:
        if r["result"] == "refused":
            assert r["reason"]


def test_the_thesis_player_meets_every_serve_it_strokes_at_and_returns_them_to_the_target(
        biomimetic_rows):
    rows = biomimetic_rows
    results = [r["result"] for r in rows]
    # The fixed-plane player refuses the serves whose stroke needs a joint beyond the WAM's position,
    # speed or torque limits (the thesis's simulated arm had none of them): measured (seeds
    # 0 / 1 / 2 / 3) 8 / 10 / 8 / 6 of 20 hit, 0 / 0 / 0 / 1 missed, the rest refused, each
    # with the limit named.
    assert results.count("hit") >= 5
    assert results.count("missed") <= 1
    for r in rows:
        if r["result"] == "refused":
            assert r["reason"]
    on_court = _on_court_errors(rows)
    # On court 6 / 9 / 6 / 6, landing a median 1.5 / 1.6 / 3.7 / 0.8 cm from the target (12.9 cm on
    # seed 0 with the blade-normal tolerance ten times larger).
    assert on_court.size >= 4
    assert np.median(on_court) < 0.05
    # Median |impact time - planned time| 0.40 / 0.40 / 0.15 / 0.48 ms.
    assert np.median(_t_hit_errors(rows)) < 1e-3
