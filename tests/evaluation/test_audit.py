"""The reachability audit's time bound and its verdicts on serves."""

import numpy as np
import pytest

from tabletennis.evaluation.audit import audit_serve, min_time
from tabletennis.evaluation.episode import Session
from tabletennis.quintic import Segment
from tabletennis.scenario import Scenario
from tabletennis.world.launcher import Serve


def test_min_time_is_the_bang_bang_time():
    A, V = np.array([10.0]), np.array([2.0])
    # Rest to rest without reaching V: 2 sqrt(d / A).
    assert min_time(np.array([0.1]), np.zeros(1), V, A)[0] == pytest.approx(2 * np.sqrt(0.01))
    # With a cruise at V: d / V + V / A.
    assert min_time(np.array([2.0]), np.zeros(1), V, A)[0] == pytest.approx(2.0 / 2.0 + 2.0 / 10.0)
    # Reaching a final speed along the way: accelerate to it (d = v^2 / 2A exactly).
    assert min_time(np.array([0.2]), np.array([2.0]), V, A)[0] == pytest.approx(0.2)
    # Symmetric in direction.
    assert min_time(np.array([-0.1]), np.array([-0.5]), V, A)[0] == pytest.approx(
        min_time(np.array([0.1]), np.array([0.5]), V, A)[0])
    # A final velocity against the displacement: on past it to rest (d + v^2 / 2A = 1.05 at a
    # cruise: 1.05 / V + V / A), then back up to the speed (|v| / A).
    assert min_time(np.array([1.0]), np.array([-1.0]), V, A)[0] == pytest.approx(
        1.05 / 2.0 + 2.0 / 10.0 + 1.0 / 10.0)
    # A final speed too high to reach within d: back by what the run-up lacks (0.2 - 0.05 = 0.15,
    # rest to rest in 2 sqrt(0.15 / A)), then accelerate through.
    assert min_time(np.array([0.05]), np.array([2.0]), V, A)[0] == pytest.approx(
        2.0 * np.sqrt(0.015) + 0.2)


def test_min_time_never_beats_the_speed_limit():
    rng = np.random.default_rng(1)
    V, A = np.full(7, 2.39), np.full(7, 150.0)
    for _ in range(200):
        d, v1 = rng.uniform(-2.0, 2.0, 7), rng.uniform(-2.3, 2.3, 7)
        assert np.all(min_time(d, v1, V, A) >= np.abs(d) / V - 1e-12)


def test_no_quintic_within_the_limits_is_quicker_than_the_bound():
    rng = np.random.default_rng(0)
    V, A = np.full(7, 3.0), np.full(7, 20.0)
    for _ in range(200):
        d, v1, T = rng.uniform(-1.5, 1.5, 7), rng.uniform(-2.5, 2.5, 7), rng.uniform(0.1, 1.5)
        seg = Segment.make(0.0, T, np.zeros(7), 0.0, 0.0, d, v1, 0.0)
        ts = np.linspace(0.0, T, 400)
        _, qd, qdd = seg.sample(ts)
        within = np.all(np.abs(qd) <= V, axis=0) & np.all(np.abs(qdd) <= A, axis=0)
        bound = min_time(d, v1, V, A)
        assert np.all(bound[within] <= T + 1e-9)


@pytest.fixture(scope="module")
def session():
    return Session(Scenario(), player="adaptive")


def test_a_served_ball_the_player_returns_is_found_reachable(session):
    verdict = audit_serve(session.launcher.serve(0), session.player.planner,
                          session.player.waiting_posture)
    assert verdict["reachable"] and verdict["slack_s"] >= 0.0


def test_a_ball_that_never_bounces_on_the_robots_half_is_unreachable(session):
    serve = session.launcher.serve(0)
    long = serve.launch.__class__.make(serve.launch.t, serve.launch.p, serve.launch.v * 1.6,
                                       serve.launch.w)
    fake = Serve.__new__(Serve)
    object.__setattr__(fake, "launch", long)
    verdict = audit_serve(fake, session.player.planner, session.player.waiting_posture)
    assert not verdict["reachable"]
    assert verdict["binding"] == "no bounce on the robot's half"


def test_on_the_fixed_plane_the_one_candidate_is_the_crossing_and_the_window_bounds_it(session):
    from dataclasses import replace
    plane = session.scenario.planner.plane
    serve = session.launcher.serve(0)
    at_plane = audit_serve(serve, session.player.planner, session.player.waiting_posture,
                           plane=plane)
    # serve 0 (which both players return): the hit where the ball crosses the plane
    assert at_plane["candidates"] == 1 and at_plane["reachable"]
    assert at_plane["p_WHit"][1] == pytest.approx(plane.y, abs=0.01)
    # The same crossing outside a window that excludes it: out of a fixed-plane player's reach.
    x = at_plane["p_WHit"][0]
    narrow = replace(plane, x_range=(x + 0.5, x + 0.6))
    verdict = audit_serve(serve, session.player.planner, session.player.waiting_posture,
                          plane=narrow)
    assert not verdict["reachable"] and verdict["binding"] == "outside the plane's window"
