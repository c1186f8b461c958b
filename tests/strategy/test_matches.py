"""The match simulator's scoring on scripted rallies, its data, and its determinism."""

import numpy as np
import pytest

from tabletennis.strategy.ballistics import FlightTable, fly_stroke
from tabletennis.strategy.matches import MatchConfig, MatchSimulator
from tabletennis.strategy.players import COOPERATIVE, SAFE, PlayerConfig, Skill, default_roster
from tabletennis.strategy.scoring import OPPONENT, PLAYER, ScoringConfig

EXACT = dict(speed_noise=0.0, elevation_noise=0.0, direction_noise=0.0, error_rate=0.0,
             fast_error=0.0)
REACHES_ALL = Skill(**EXACT, reach=10.0, reaction=0.0)
REACHES_NOTHING = Skill(**EXACT, reach=0.0, move_speed=1e-3, reaction=5.0)
OUT = np.array([9.0, -2.0, 3.0])         # off over the side line, wherever it is struck from
INTO_NET = np.array([0.0, -7.0, 0.3])    # under the net's top at the net's plane


class Scripted(MatchSimulator):
    """A simulator whose subject plays the scripted launches (None: his policy)."""

    def __init__(self, script, **kw):
        super().__init__(MatchConfig(**kw))
        self.script = list(script)

    def choose(self, player, cooperative, p_hit, p_opp, v_opp, rng):
        if player.name == "Subject" and self.script:
            v = self.script.pop(0)
            if v is not None:
                return v
        return super().choose(player, cooperative, p_hit, p_opp, v_opp, rng)


def subject(skill=REACHES_ALL):
    return PlayerConfig("Subject", skill, SAFE, COOPERATIVE)


def opponent(skill=REACHES_ALL):
    return PlayerConfig("Opponent", skill, SAFE, COOPERATIVE)


def rally(sim, me, them, server=PLAYER, seed=0):
    return sim.rally(me, them, "competitive", server, np.random.default_rng(seed))


def test_a_serve_over_the_end_line_or_into_the_net_loses_the_point():
    for v in (OUT, INTO_NET):
        res, rows = rally(Scripted([v]), subject(), opponent())
        assert res.winner == OPPONENT and res.strokes == 1 and res.lets == 0
        assert [r["outcome"] for r in rows] == ["loss"]


def test_a_good_ball_the_receiver_cannot_reach_wins_the_point():
    res, rows = rally(Scripted([None]), subject(), opponent(REACHES_NOTHING))
    assert res.winner == PLAYER and res.strokes == 1
    assert rows[0]["outcome"] == "win"
    assert -3.04 <= rows[0]["target_y"] <= -1.67      # it bounced on the opponent's court


def test_a_rally_ends_with_the_first_ball_out_and_only_the_last_stroke_is_terminal():
    res, rows = rally(Scripted([None, None, OUT]), subject(), opponent())
    assert res.winner == OPPONENT and res.strokes == 5    # S, O, S, O, S(out)
    assert [r["outcome"] for r in rows] == ["", "", "loss"]
    assert rows[1]["ball_y"] > -1.67 and rows[1]["ball_speed"] > 0   # the opponent's bounce
    # the opponent serves: the subject's ball out is still his loss, the opponent's first stroke
    res, rows = rally(Scripted([OUT]), subject(), opponent(), server=OPPONENT)
    assert res.winner == OPPONENT and res.strokes == 2 and rows[0]["server"] == "opponent"


def let_serve():
    """A serve (found by search) that touches the net and then lands on the far court."""
    table = FlightTable.build()
    g = table.geometry
    p = np.array([-0.25, g.y_near_end + 0.1, g.table_top_z + 0.2])
    for vz in np.arange(0.0, 2.0, 0.01):
        for vy in np.arange(-4.0, -9.0, -0.25):
            fl = fly_stroke(0.0, p, np.array([0.0, vy, vz]), g.y_far_end - 0.2)
            s = [b.surface for b in fl.bounces]
            if s[:2] == ["net", "table"] and fl.bounces[1].p[1] < g.y_net:
                return np.array([0.0, vy, vz])
    pytest.fail("no let serve found")


def test_a_serve_touching_the_net_is_a_let_and_played_again():
    v = let_serve()
    res, rows = rally(Scripted([v, None]), subject(), opponent(REACHES_NOTHING))
    assert res.lets == 1 and res.winner == PLAYER
    assert len(rows) == 1 and rows[0]["outcome"] == "win"


def test_a_game_against_a_subject_who_always_misses():
    sim = Scripted([OUT] * 200)
    rec, rows = sim.game(subject(), opponent(), "competitive")
    assert rec.score == (0, 33) and rec.board.set_scores == [(0, 11)] * 3
    assert len(rec.rallies) == 33 and rec.board.winner == OPPONENT
    # the subject serves rallies 1, 2, 5, 6, ... of a set; the opponent serves the rest and the
    # subject then strikes once: every one of his strokes is a terminal loss
    servers = [r.server for r in rec.rallies[:11]]
    assert servers == [0, 0, 1, 1, 0, 0, 1, 1, 0, 0, 1]
    assert all(r["outcome"] == "loss" for r in rows) and len(rows) == 33


def test_same_seed_same_study_and_the_data_is_valid():
    cfg = dict(scoring=ScoringConfig(points=4, sets=1), cooperative_rallies=3, seed=5)
    roster = default_roster()
    names = ["Naive 1", "Expert"]
    a, b = MatchSimulator(MatchConfig(**cfg)), MatchSimulator(MatchConfig(**cfg))
    for n in names:
        ra, da = a.game(roster.subjects[n], roster.opponent, "competitive")
        rb, db = b.game(roster.subjects[n], roster.opponent, "competitive")
        assert ra.score == rb.score and da == db
        assert max(ra.score) == 4
    other = MatchSimulator(MatchConfig(**{**cfg, "seed": 6}))
    rc, dc = other.game(roster.subjects["Naive 1"], roster.opponent, "competitive")
    ra, da = a.game(roster.subjects["Naive 1"], roster.opponent, "competitive")
    assert dc != da


def test_a_ball_met_above_the_lookup_is_still_played():
    sim = MatchSimulator(MatchConfig())
    v = sim.choose(subject(), False, np.array([0.0, -0.1, 1.5]), np.array([0.0, -3.5]),
                   np.zeros(2), np.random.default_rng(0))
    assert v.shape == (3,) and np.all(np.isfinite(v)) and v[1] < 0
