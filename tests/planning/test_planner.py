import numpy as np
import pytest

from tabletennis.planning.planner import (PLANNED_HIT_LAYOUT, PLANNED_HIT_SIZE, HitPlanner,
                                          PlannedHit, Refusal)
from tabletennis.planning.config import PlannerConfig
from tabletennis.planning.strokes import stroke_for

from ..support import thesis_model


@pytest.fixture(scope="module")
def planner():
    return HitPlanner(PlannerConfig(), model=thesis_model())


def test_plan_puts_the_blade_face_at_the_ball_with_the_racket_velocity(planner):
    p, i = np.array([-0.5, -0.15, -0.45]), np.array([-0.1, 4.0, -0.5])
    hit = planner.plan(2.0, p, i, ball_index=3)
    assert isinstance(hit, PlannedHit), getattr(hit, "reason", "")
    p_WR, z_WR = planner.ik.racket_pose(hit.q_hit)
    d = planner.contact_distance
    assert d == pytest.approx(0.025)
    assert np.linalg.norm(p_WR - (p - d * hit.n_WRacket)) < 2e-3
    assert z_WR @ hit.n_WRacket > np.cos(1.01 * planner.ik.config.normal_tolerance)
    np.testing.assert_allclose(planner.ik.racket_jacobian(hit.q_hit) @ hit.qd_hit, hit.v_WRacket,
                               atol=1e-6)
    assert hit.stroke is stroke_for(p).kind
    np.testing.assert_array_equal(hit.target.p_WTarget, planner.strategy.choose(3).p_WTarget)
    v = hit.as_vector()
    assert v.shape == (PLANNED_HIT_SIZE,)
    np.testing.assert_allclose(v[PLANNED_HIT_LAYOUT["q_hit"]], hit.q_hit)
    np.testing.assert_allclose(v[PLANNED_HIT_LAYOUT["p_WHit"]], p)
    assert v[PLANNED_HIT_LAYOUT["ball_index"]][0] == 3
    covered = sorted((s.start, s.stop) for s in PLANNED_HIT_LAYOUT.values())
    assert covered[0][0] == 0 and covered[-1][1] == PLANNED_HIT_SIZE
    assert all(a[1] == b[0] for a, b in zip(covered, covered[1:]))


def test_plan_refuses_points_off_the_plane_and_impossible_returns(planner):
    off = planner.plan(2.0, np.array([1.5, -0.15, -0.5]), np.array([0, 4.0, 0]), 0)
    assert isinstance(off, Refusal) and "outside the hitting plane" in off.reason
    nan = planner.plan(2.0, np.array([np.nan, -0.15, -0.5]), np.array([0, 4.0, 0]), 0)
    assert isinstance(nan, Refusal)
    fast = planner.plan(2.0, np.array([0.3, -0.15, -0.5]), np.array([0, 60.0, 0]), 0)
    assert isinstance(fast, Refusal)   # returning a 60 m/s ball asks for more than the arm has


def test_a_ball_beyond_the_arms_reach_is_refused_before_its_return_is_solved(planner, monkeypatch):
    import tabletennis.planning.planner as planner_module

    ik = planner.ik
    u = np.array([0.0, -0.6, -0.8])
    # Beyond reach by 1 cm more than the contact distance: no normal brings the blade there.
    p = ik.p_WJ1 + (ik.reach + planner.contact_distance + 0.01) * u
    target = planner.strategy.choose(0)

    def no_solve(*args, **kwargs):
        raise AssertionError("the return was solved for a ball out of reach")

    monkeypatch.setattr(planner_module, "solve_hit", no_solve)
    refused = planner.plan_for(target, 2.0, p, np.array([0.0, 4.0, 0.0]), 0)
    assert isinstance(refused, Refusal)
    assert refused.reason.startswith("IK refused") and "beyond the arm's reach" in refused.reason


def test_a_target_the_arm_cannot_play_falls_back_to_another_draw():
    from tabletennis.planning.strategy import Target

    class Scripted:
        """First draw: a target needing a return flight through the net; then a normal one."""

        def choose(self, index, attempt=0):
            if attempt == 0:
                return Target(np.array([0.0, -1.9, -0.9]), -0.745)   # too low over the net
            return Target(np.array([0.0, -2.5, -0.9]), -0.55)

    planner = HitPlanner(PlannerConfig(), model=thesis_model(), strategy=Scripted())
    hit = planner.plan(2.0, np.array([-0.5, -0.15, -0.45]), np.array([-0.1, 4.0, -0.5]), 0)
    assert isinstance(hit, PlannedHit)
    assert hit.target.z_net == -0.55
    single = HitPlanner(PlannerConfig(target_attempts=1), model=thesis_model(), strategy=Scripted())
    refused = single.plan(2.0, np.array([-0.5, -0.15, -0.45]), np.array([-0.1, 4.0, -0.5]), 0)
    assert isinstance(refused, Refusal) and "net" in refused.reason


def test_a_stroke_under_way_follows_its_ball_out_of_the_accepted_area(planner):
    """The accepted area decides which balls a stroke starts for; a re-plan (window=False) follows
    a ball whose prediction moved just outside it while the arm can reach it (serve 39 of the
    biomimetic's 1000: 7 cm past x = -0.9, the edge then, missed on the old plan, now hit; here
    3 cm past x = -1.0), and still refuses one the arm cannot reach."""
    from tabletennis.planning.planner import first_acceptable

    p, v = np.array([-1.03, -0.15, -0.55]), np.array([-0.3, 4.0, -0.5])
    assert not planner.plane.contains(p)
    inside = first_acceptable(planner.candidates(2.0, p, v, 0))
    assert isinstance(inside, Refusal) and "outside the hitting plane" in inside.reason
    hit = first_acceptable(planner.candidates(2.0, p, v, 0, window=False))
    assert isinstance(hit, PlannedHit), getattr(hit, "reason", "")
    p_WR, _ = planner.ik.racket_pose(hit.q_hit)
    assert np.linalg.norm(p_WR - (p - planner.contact_distance * hit.n_WRacket)) < 2e-3
    far = first_acceptable(planner.candidates(2.0, np.array([-1.5, -0.15, -0.55]), v, 0,
                                              window=False))
    assert isinstance(far, Refusal) and "IK" in far.reason


def test_branch_plans_meet_the_same_hit_in_the_arms_other_postures(planner):
    """A far-left ball (serve 60 of the biomimetic runs): the backhand's own IK turns J1 far to the
    right of the central waiting posture; started from the forehands' postures, the IK meets the
    same hit with the shoulder turned the other way (which of them the arm reaches sooner depends
    on every joint's travel and run-up: the stage machine's prepare_by_time decides)."""
    from tabletennis.planning.strokes import CENTRAL, StrokeKind

    p, v = np.array([0.89, -0.15, -0.71]), np.array([0.3, 4.5, -1.0])
    hit = planner.plan(2.0, p, v, ball_index=0)
    assert isinstance(hit, PlannedHit), getattr(hit, "reason", "")
    assert hit.stroke is StrokeKind.BACKHAND and hit.q_hit[0] < -0.8
    alts = list(planner.branch_plans(hit))
    assert alts
    d = planner.contact_distance
    for alt in alts:
        assert np.max(np.abs(alt.q_hit - hit.q_hit)) > 0.05           # a different posture
        assert alt.target is hit.target and alt.stroke is hit.stroke   # of the same hit
        p_WR, z_WR = planner.ik.racket_pose(alt.q_hit)
        assert np.linalg.norm(p_WR - (p - d * alt.n_WRacket)) < 2e-3
        assert z_WR @ alt.n_WRacket > np.cos(1.01 * planner.ik.config.normal_tolerance)
        np.testing.assert_allclose(planner.ik.racket_jacobian(alt.q_hit) @ alt.qd_hit,
                                   alt.v_WRacket, atol=1e-6)
    assert any(a.q_hit[0] > CENTRAL[0] + 1.0 for a in alts)   # the shoulder turned the other way


def test_a_replan_tries_its_own_target_first_and_only_once(planner):
    from tabletennis.planning.planner import distinct_targets, same_target

    draws = list(distinct_targets(planner.strategy, 7, 8))
    own = draws[3]
    order = list(distinct_targets(planner.strategy, 7, 8, first=own))
    assert same_target(order[0], own)
    assert sum(same_target(t, own) for t in order) == 1
    assert len(order) == len(draws)
    only = list(distinct_targets(planner.strategy, 7, 0, first=own))
    assert len(only) == 1 and same_target(only[0], own)


def test_runway_plan_leaves_room_for_a_run_up_over_the_whole_hitting_stage(planner):
    """A high forehand ball: the comfort posture's J6 sits too near its limit for a run-up from rest
    over 0.35 s to its hitting speed; the runway plan meets the same hit with that room behind every
    angle."""
    p, v, T = np.array([-0.3, -0.15, -0.3]), np.array([0.0, 4.5, -1.0]), 0.35
    hit = planner.plan(2.0, p, v, 0)
    lim = planner.limits

    def room(h):
        return np.where(h.qd_hit > 0, h.q_hit - lim.q_lo, lim.q_hi - h.q_hit) - 0.5 * T * np.abs(
            h.qd_hit)

    assert isinstance(hit, PlannedHit) and room(hit)[5] < -0.1
    alt = planner.runway_plan(hit, T)
    assert isinstance(alt, PlannedHit) and np.all(room(alt) >= -1e-3)
    assert alt.target is hit.target
    p_WR, _ = planner.ik.racket_pose(alt.q_hit)
    assert np.linalg.norm(p_WR - (p - planner.contact_distance * alt.n_WRacket)) < 2e-3
    assert planner.runway_plan(hit, planner.config.ik.runway_time) is None   # no more room asked
