"""Outcome detection on scripted impact records (no simulation): what a return touched and where it
landed decide the outcome, exactly as the rules of play say."""

from __future__ import annotations

import numpy as np
import pytest

from tabletennis.ball.model import Impact
from tabletennis.evaluation.outcome import Result, Touch, classify, racket_ball_offset
from tabletennis.frames import SceneConfig

SCENE = SceneConfig()
Z = SCENE.table_top_z + 0.02


def impact(t, surface, p, n=(0.0, 0.0, 1.0), p_WRacket=None):
    v = np.zeros(3)
    return Impact(t, surface, np.array(p, float), np.array(n, float), v, v, v, v,
                  p_WRacket=None if p_WRacket is None else np.array(p_WRacket, float))


SERVE_BOUNCE = impact(0.6, "table", [0.1, -1.0, Z])          # the serve on the robot's half
HIT = impact(1.0, "racket", [0.1, -0.15, -0.5], n=(0.0, -1.0, 0.0), p_WRacket=[0.13, -0.125, -0.46])


def test_a_return_that_clips_the_net_and_lands_on_the_opponents_court_is_on_court():
    record = [SERVE_BOUNCE, HIT, impact(1.3, "net", [0.0, SCENE.y_net - 0.025, SCENE.net_top_z]),
              impact(1.45, "table", [0.05, SCENE.y_net - 0.3, Z])]
    c = classify(record, 0.0, SCENE)
    assert c.result is Result.HIT and c.first_touch is Touch.NET
    assert c.landing is Touch.OPPONENT_COURT and c.on_court and c.settled
    np.testing.assert_allclose(c.p_WLand, [0.05, SCENE.y_net - 0.3, Z])


def test_a_return_that_lands_long_is_out():
    record = [SERVE_BOUNCE, HIT, impact(1.8, "floor", [0.0, SCENE.y_opponent_end - 0.8,
                                                       SCENE.floor_z + 0.02])]
    c = classify(record, 0.0, SCENE)
    assert c.result is Result.HIT and c.first_touch is Touch.OUT and c.landing is Touch.OUT
    assert not c.on_court


def test_a_return_onto_the_robots_own_court_is_not_a_return():
    record = [SERVE_BOUNCE, HIT, impact(1.2, "table", [0.0, -0.9, Z]),
              impact(1.9, "table", [0.0, -2.5, Z])]
    c = classify(record, 0.0, SCENE)
    assert c.first_touch is Touch.OWN_COURT and c.landing is Touch.OWN_COURT and not c.on_court


def test_a_hit_whose_ball_has_not_come_down_yet_is_not_settled():
    c = classify([SERVE_BOUNCE, HIT], 0.0, SCENE)
    assert c.result is Result.HIT and c.landing is None and not c.settled


def test_once_a_stroke_was_tried_only_a_refusal_during_it_makes_the_ball_refused():
    # Serve 880 of the learned player's chapter-2 run: refused at first, retried, a stroke that
    # missed, then no hit found on the ball flying on. It was counted refused with the late reason.
    before = (0.55, "no feasible hit along the path (19 points)")
    stop = (0.9, "safety stop at t = 0.900 s: the arm would come within 4 mm of the table")
    after = (1.4, "no point of the predicted path lies in the reachable region after the bounce")
    missed = classify([SERVE_BOUNCE], 0.5, SCENE, (before, after), strokes=[(0.7, 1.0)])
    assert missed.result is Result.MISSED
    assert classify([SERVE_BOUNCE], 0.5, SCENE, (before, after)).result is Result.REFUSED
    # A safety stop ends the stroke at its own update (the log shows it up to a step later).
    for end in (0.9, 0.898, 0.902):
        c = classify([SERVE_BOUNCE], 0.5, SCENE, (before, stop, after), strokes=[(0.7, end)])
        assert c.result is Result.REFUSED and c.reason == stop[1]
    # A hit is a hit whatever was refused around it.
    assert classify([SERVE_BOUNCE, HIT], 0.5, SCENE, (stop,), strokes=[(0.7, 0.9)]).result \
        is Result.HIT


def test_no_hit_is_refused_with_the_players_reason_or_missed():
    refusals = ((0.2, "an earlier ball"), (0.7, "t_hp 0.1 s < 0.25 s"))
    c = classify([SERVE_BOUNCE], 0.5, SCENE, refusals)
    assert c.result is Result.REFUSED and c.reason == "t_hp 0.1 s < 0.25 s"
    assert classify([SERVE_BOUNCE], 0.5, SCENE, refusals[:1]).result is Result.MISSED
    c = classify([SERVE_BOUNCE], 0.5, SCENE, (), no_stroke="no prediction (never reaches)")
    assert c.result is Result.REFUSED and "never reaches" in c.reason
    # Impacts of an earlier serve do not count for this one.
    assert classify([HIT, SERVE_BOUNCE], 1.5, SCENE).result is Result.MISSED


def test_racket_ball_offset_is_the_distance_from_the_blade_centre_in_its_plane():
    # Contact normal -y: the in-plane offset is the (x, z) distance, 0.03 and 0.04 -> 0.05 m.
    assert racket_ball_offset(HIT) == pytest.approx(0.05)
