import numpy as np
import pytest

from pydrake.multibody.plant import MultibodyPlant

from tabletennis.errors import ConfigError
from tabletennis.frames import SceneConfig
from tabletennis.planning.config import PlannerConfig, StageMachineConfig
from tabletennis.planning.ik import IKConfig
from tabletennis.planning.planner import PLANNED_HIT_LAYOUT, PlannedHit, Refusal
from tabletennis.planning.stage_machine import Stage, StageMachine
from tabletennis.planning.strategy import Target
from tabletennis.planning.strokes import READY, STROKES, StrokeKind, stroke_for
from tabletennis.world.models import ArmLimits, add_arm_only, arm_limits

from ..support import thesis_model

P_HIT = np.array([0.0, -0.15, -0.5])
V_IN = np.array([0.0, 4.5, -0.3])


def _model_limits() -> ArmLimits:
    plant = MultibodyPlant(0.0)
    arm = add_arm_only(plant, SceneConfig())
    plant.Finalize()
    return arm_limits(plant, arm.wam).shrunk(IKConfig().limit_margin)


LIMITS = _model_limits()


class StubPlanner:
    """Plans the stroke's comfort posture with a fixed joint velocity, or refuses; counts calls.
    Has the WAM's position limits but no speed or torque limits: its hits are not meant to be
    reachable in time (FarPlanner below tests the speed check)."""

    limits = ArmLimits(LIMITS.q_lo, LIMITS.q_hi, np.full(7, np.inf), np.full(7, np.inf))
    model = thesis_model()

    def __init__(self, refuse=False):
        self.refuse = refuse
        self.calls = []

    def candidates(self, t_hit, p_WHit, v_WHit, ball_index, q_guess=None, stroke=None, near=None,
                   window=True, branches=False, target=None, attempts=None, runway=None, warm=None):
        yield self.plan(t_hit, p_WHit, v_WHit, ball_index, q_guess)

    def branch_plans(self, planned, runway=None):
        return iter(())

    def plan(self, t_hit, p_WHit, v_WHit, ball_index, q_guess=None, stroke=None):
        self.calls.append((t_hit, np.array(p_WHit), ball_index))
        if self.refuse:
            return Refusal("stub refuses")
        stroke = stroke_for(p_WHit)
        return PlannedHit(t_hit, np.array(p_WHit), np.array(v_WHit), stroke.comfort + 0.01 * p_WHit[0],
                          np.full(7, 0.5), np.array([0, -2.0, 0.3]), np.array([0, -1.0, 0]),
                          np.array([0, -6.0, 1.0]), Target(np.array([0, -2.5, -0.9]), -0.55),
                          stroke.kind, ball_index)


def _machine(planner=None, **cfg):
    """The machine with the thesis's stage timing (preparation at t_hp <= t_as + t_hs) and fixed
    backswings unless cfg says otherwise."""
    cfg.setdefault("prepare_early", False)
    cfg.setdefault("backswing", "stroke")
    cfg.setdefault("waiting", "ready")
    sm = StageMachine(planner or StubPlanner(), StageMachineConfig(**cfg))
    ctx = sm.CreateDefaultContext()
    sm.arm_state_input.FixValue(ctx, np.concatenate([READY, np.zeros(7)]))
    _predict(sm, ctx, None)
    ctx.SetTime(0.0)
    sm.ExecuteForcedEvents(ctx)
    return sm, ctx


def _predict(sm, ctx, t_hit, p=P_HIT, v=V_IN):
    sm.valid_input.FixValue(ctx, [0.0 if t_hit is None else 1.0])
    sm.t_hit_input.FixValue(ctx, [0.0 if t_hit is None else t_hit])
    sm.p_WHit_input.FixValue(ctx, p)
    sm.v_WHit_input.FixValue(ctx, v)


def _tick(sm, ctx, t):
    ctx.SetTime(t)
    sm.ExecuteForcedEvents(ctx)
    return sm.stage(ctx)


def _desired(sm, ctx):
    x = sm.desired_state_output.Eval(ctx)
    return x[:7], x[7:], sm.desired_acceleration_output.Eval(ctx)


def test_a_full_stroke_goes_through_the_four_stages():
    sm, ctx = _machine()
    t_hit = 1.5
    _predict(sm, ctx, t_hit)
    assert _tick(sm, ctx, 0.5) is Stage.AWAITING              # t_hp 1.0 > 0.35 + 0.35
    assert _tick(sm, ctx, 0.80) is Stage.PREPARATION          # t_hp 0.70
    assert sm.stage_output.Eval(ctx)[0] == 1.0
    assert _tick(sm, ctx, 1.14) is Stage.PREPARATION          # t_hp 0.36
    assert _tick(sm, ctx, 1.15) is Stage.HITTING              # t_hp 0.35
    plan = sm.plan(ctx)
    assert plan.segment.t1 == pytest.approx(t_hit)
    # at the hitting time the reference is the planned hitting state
    ctx.SetTime(t_hit)
    q, qd, _ = _desired(sm, ctx)
    np.testing.assert_allclose(q, plan.hit.q_hit, atol=1e-9)
    np.testing.assert_allclose(qd, plan.hit.qd_hit, atol=1e-9)
    out = sm.planned_hit_output.Eval(ctx)
    assert out[PLANNED_HIT_LAYOUT["valid"]][0] == 1.0
    assert out[PLANNED_HIT_LAYOUT["t_hit"]][0] == pytest.approx(t_hit)
    np.testing.assert_allclose(out[PLANNED_HIT_LAYOUT["q_hit"]], plan.hit.q_hit)
    _predict(sm, ctx, None)                                    # the ball was hit
    assert _tick(sm, ctx, t_hit + 0.002) is Stage.FINISHING
    fin = sm.plan(ctx).segment
    assert fin.t0 == pytest.approx(t_hit)
    np.testing.assert_allclose(fin.end()[0], stroke_for(P_HIT).finish, atol=1e-9)
    assert _tick(sm, ctx, t_hit + 0.3) is Stage.FINISHING
    assert _tick(sm, ctx, fin.t1 + 0.002) is Stage.AWAITING
    np.testing.assert_allclose(sm.plan(ctx).segment.end()[0], READY, atol=1e-9)
    assert not np.any(sm.planned_hit_output.Eval(ctx))


def test_reference_is_continuous_across_transitions():
    sm, ctx = _machine()
    _predict(sm, ctx, 1.5)
    for t in (0.8, 1.15):
        ctx.SetTime(t)
        before = _desired(sm, ctx)
        sm.ExecuteForcedEvents(ctx)
        after = _desired(sm, ctx)
        for a, b in zip(before, after):
            np.testing.assert_allclose(a, b, atol=1e-9)
    # one 2 ms step past the hit: hitting (end acceleration held) vs finishing (a quintic from the
    # same state at t_hit) agree to second order in the step
    ctx.SetTime(1.502)
    before = _desired(sm, ctx)
    sm.ExecuteForcedEvents(ctx)
    assert sm.stage(ctx) is Stage.FINISHING
    after = _desired(sm, ctx)
    jerk = np.max(np.abs(6 * sm.plan(ctx).segment.alpha[3]))
    np.testing.assert_allclose(before[0], after[0], atol=jerk * 0.002**3)
    np.testing.assert_allclose(before[1], after[1], atol=jerk * 0.002**2)
    np.testing.assert_allclose(before[2], after[2], atol=jerk * 0.002 * 1.01)


def test_preparation_moves_to_the_backswing_of_the_region_s_stroke():
    for x, kind in ((-0.6, StrokeKind.FOREHAND_WIDE), (0.5, StrokeKind.BACKHAND)):
        sm, ctx = _machine(adapt_lateral=False)
        _predict(sm, ctx, 1.5, p=np.array([x, -0.15, -0.5]))
        assert _tick(sm, ctx, 0.8) is Stage.PREPARATION
        seg = sm.plan(ctx).segment
        np.testing.assert_allclose(seg.end()[0], STROKES[kind].backswing, atol=1e-9)
        assert seg.t1 == pytest.approx(1.5 - 0.35)


def test_hitting_stage_duration_is_clamped():
    cfg = StageMachineConfig()
    assert cfg.hitting_duration(0.1) == 0.25
    assert cfg.hitting_duration(0.3) == 0.3
    assert cfg.hitting_duration(0.9) == 0.35
    # a re-plan that moves the impact later than 0.35 s after the stage's start is clamped
    sm, ctx = _machine()
    _predict(sm, ctx, 1.0)
    assert _tick(sm, ctx, 0.7) is Stage.HITTING               # straight from awaiting, t_hp 0.3
    _predict(sm, ctx, 1.2)
    _tick(sm, ctx, 0.8)
    assert sm.plan(ctx).replans == 1
    assert sm.plan(ctx).segment.t1 == pytest.approx(0.7 + 0.35)
    # ... and one that moves it earlier than 0.25 s after the start
    sm, ctx = _machine()
    _predict(sm, ctx, 1.0)
    _tick(sm, ctx, 0.7)
    _predict(sm, ctx, 0.92)
    _tick(sm, ctx, 0.72)
    assert sm.plan(ctx).segment.t1 == pytest.approx(0.7 + 0.25)


def test_refuses_below_the_minimum_hitting_time():
    planner = StubPlanner()
    sm, ctx = _machine(planner)
    _predict(sm, ctx, 1.2)
    q_before = _desired(sm, ctx)[0]
    assert _tick(sm, ctx, 1.0) is Stage.AWAITING              # t_hp 0.2 < 0.25: let it go
    assert sm.plan(ctx).refusals == 1 and not planner.calls
    np.testing.assert_allclose(_desired(sm, ctx)[0], q_before)
    assert _tick(sm, ctx, 1.05) is Stage.AWAITING             # same ball: not tried again
    assert sm.plan(ctx).refusals == 1
    # a prediction that jumps below 0.25 s during preparation also refuses, back to rest
    sm, ctx = _machine(planner)
    _predict(sm, ctx, 1.5)
    assert _tick(sm, ctx, 0.8) is Stage.PREPARATION
    _predict(sm, ctx, 1.2)
    assert _tick(sm, ctx, 1.0) is Stage.AWAITING
    np.testing.assert_allclose(sm.plan(ctx).segment.end()[0], READY, atol=1e-9)


def test_refuses_when_no_hit_can_be_planned():
    planner = StubPlanner(refuse=True)
    sm, ctx = _machine(planner, adapt_lateral=False)
    _predict(sm, ctx, 1.5)
    _tick(sm, ctx, 0.8)
    assert _tick(sm, ctx, 1.15) is Stage.AWAITING
    plan = sm.plan(ctx)
    assert plan.refusals == 1 and "stub refuses" in plan.last_reason and plan.hit is None
    assert _tick(sm, ctx, 1.16) is Stage.AWAITING
    assert len(planner.calls) == 1                             # the refused ball is not re-planned


def test_replanning_stops_100_ms_before_the_impact():
    planner = StubPlanner()
    sm, ctx = _machine(planner, adapt_lateral=False)
    _predict(sm, ctx, 1.5)
    _tick(sm, ctx, 0.8)
    _tick(sm, ctx, 1.15)
    assert len(planner.calls) == 1
    _predict(sm, ctx, 1.5, p=P_HIT + [0.02, 0, 0])
    _tick(sm, ctx, 1.38)                                       # 120 ms before: re-planned
    assert len(planner.calls) == 2 and sm.plan(ctx).replans == 1
    np.testing.assert_allclose(sm.plan(ctx).hit.p_WHit, P_HIT + [0.02, 0, 0])
    _tick(sm, ctx, 1.382)                                      # unchanged prediction: no re-plan
    assert len(planner.calls) == 2
    _predict(sm, ctx, 1.5, p=P_HIT + [0.04, 0, 0])
    _tick(sm, ctx, 1.41)                                       # 90 ms before: too late
    assert len(planner.calls) == 2 and sm.plan(ctx).replans == 1
    np.testing.assert_allclose(sm.plan(ctx).hit.p_WHit, P_HIT + [0.02, 0, 0])
    # the re-planned segment ends at the new hitting state
    ctx.SetTime(1.5)
    np.testing.assert_allclose(_desired(sm, ctx)[0], sm.plan(ctx).hit.q_hit, atol=1e-9)


def test_lost_prediction_during_preparation_returns_to_rest():
    """A gap in the predictions shorter than prediction_dropout (0.1 s) is ridden out; a longer one
    returns the arm to rest."""
    sm, ctx = _machine()
    _predict(sm, ctx, 1.5)
    assert _tick(sm, ctx, 0.8) is Stage.PREPARATION
    _predict(sm, ctx, None)
    assert _tick(sm, ctx, 0.88) is Stage.PREPARATION
    assert _tick(sm, ctx, 0.92) is Stage.AWAITING
    np.testing.assert_allclose(sm.plan(ctx).segment.end()[0], READY, atol=1e-9)


def test_starts_from_the_measured_arm_state():
    sm = StageMachine(StubPlanner(), StageMachineConfig(waiting="ready"))
    ctx = sm.CreateDefaultContext()
    q0 = READY + 0.2
    sm.arm_state_input.FixValue(ctx, np.concatenate([q0, np.zeros(7)]))
    _predict(sm, ctx, None)
    from pydrake.systems.analysis import Simulator
    sim = Simulator(sm, ctx)
    sim.Initialize()
    np.testing.assert_allclose(_desired(sm, ctx)[0], q0, atol=1e-12)
    sim.AdvanceTo(1.0)
    np.testing.assert_allclose(_desired(sm, ctx)[0], READY, atol=1e-9)


def test_config_checks():
    with pytest.raises(ConfigError, match="hitting_duration_min"):
        StageMachineConfig(hitting_duration_min=0.4, hitting_duration_max=0.35)
    with pytest.raises(ConfigError, match="replan_cutoff"):
        StageMachineConfig(replan_cutoff=-0.1)
    from tabletennis.planning.config import AdaptiveConfig
    for bad in (0, 2.5, True):
        with pytest.raises(ConfigError, match="AdaptiveConfig.target_attempts"):
            AdaptiveConfig(target_attempts=bad)


def test_with_the_real_planner_the_stroke_meets_the_ball_at_the_planned_state():
    from tabletennis.planning.ik import HittingIK
    from tabletennis.planning.planner import HitPlanner

    planner = HitPlanner(PlannerConfig(), model=thesis_model())
    sm, ctx = _machine(planner=planner)
    _predict(sm, ctx, 1.5, p=np.array([0.1, -0.15, -0.45]), v=np.array([0.2, 4.8, -0.4]))
    _tick(sm, ctx, 0.8)
    assert _tick(sm, ctx, 1.15) is Stage.HITTING, sm.plan(ctx).last_reason
    hit = sm.plan(ctx).hit
    ik = HittingIK(IKConfig(), scene=SceneConfig())
    ctx.SetTime(1.5)
    q, qd, _ = _desired(sm, ctx)
    p_WR, z_WR = ik.racket_pose(q)
    p_WBlade = hit.p_WHit - planner.contact_distance * hit.n_WRacket
    assert np.linalg.norm(p_WR - p_WBlade) < 2e-3
    np.testing.assert_allclose(ik.racket_jacobian(q) @ qd, hit.v_WRacket, atol=1e-6)
    assert z_WR @ hit.n_WRacket > np.cos(1.01 * planner.ik.config.normal_tolerance)


def test_refuses_a_hitting_trajectory_beyond_the_joint_speed_limits():
    from dataclasses import replace

    class FarPlanner(StubPlanner):
        limits = replace(LIMITS, v_max=np.full(7, 2.0), tau_max=np.full(7, np.inf))

        def plan(self, t_hit, p_WHit, v_WHit, ball_index, q_guess=None, stroke=None):
            hit = super().plan(t_hit, p_WHit, v_WHit, ball_index, q_guess)
            return replace(hit, q_hit=hit.q_hit + np.array([2.0, 0, 0, 0, 0, 0, 0]))

    sm, ctx = _machine(FarPlanner(), adapt_lateral=False)
    assert sm.limits.v_max == pytest.approx(np.full(7, 2.0))
    _predict(sm, ctx, 1.5)
    _tick(sm, ctx, 0.8)
    assert _tick(sm, ctx, 1.15) is Stage.AWAITING          # 2 rad of J1 in 0.35 s: refused
    assert "joint 1" in sm.plan(ctx).last_reason and "speed limit" in sm.plan(ctx).last_reason


def test_backswing_and_finish_turn_about_j1_towards_the_predicted_hit():
    class Turned(StubPlanner):
        def plan(self, t_hit, p_WHit, v_WHit, ball_index, q_guess=None, stroke=None):
            hit = super().plan(t_hit, p_WHit, v_WHit, ball_index, q_guess)
            from dataclasses import replace
            return replace(hit, q_hit=hit.q_hit + np.array([0.3, 0, 0, 0, 0, 0, 0]))

    sm, ctx = _machine(Turned())
    _predict(sm, ctx, 1.5)
    assert _tick(sm, ctx, 0.8) is Stage.PREPARATION
    stroke = stroke_for(P_HIT)
    shift = sm.plan(ctx).segment.end()[0] - stroke.backswing
    np.testing.assert_allclose(shift, [0.3, 0, 0, 0, 0, 0, 0], atol=1e-9)
    _tick(sm, ctx, 1.15)
    assert _tick(sm, ctx, 1.502) is Stage.FINISHING
    np.testing.assert_allclose(sm.plan(ctx).segment.end()[0] - stroke.finish,
                               [0.3, 0, 0, 0, 0, 0, 0], atol=1e-9)
    # without a plan for the ball (refused early), the fixed backswing is used
    sm, ctx = _machine(StubPlanner(refuse=True))
    _predict(sm, ctx, 1.5)
    _tick(sm, ctx, 0.8)
    np.testing.assert_allclose(sm.plan(ctx).segment.end()[0], stroke.backswing, atol=1e-9)


def test_the_backswing_from_the_hit_is_reaimed_as_the_prediction_moves():
    """backswing='hit': the preparation ends at q_hit - qd_hit t_hs / 2 (at rest), and a prediction
    that moves by more than readapt_position re-aims it from where the arm is."""
    planner = StubPlanner()
    sm, ctx = _machine(planner, backswing="hit")
    T = sm.config.hitting_duration_max
    _predict(sm, ctx, 1.5)
    assert _tick(sm, ctx, 0.8) is Stage.PREPARATION
    hit = planner.plan(1.5, P_HIT, V_IN, 1)
    np.testing.assert_allclose(sm.plan(ctx).segment.end()[0], hit.q_hit - 0.5 * T * hit.qd_hit,
                               atol=1e-9)
    moved = P_HIT + np.array([0.05, 0.0, 0.0])
    sm.p_WHit_input.FixValue(ctx, moved)
    _tick(sm, ctx, 0.81)                        # within readapt_period: unchanged
    np.testing.assert_allclose(sm.plan(ctx).segment.end()[0], hit.q_hit - 0.5 * T * hit.qd_hit,
                               atol=1e-9)
    _tick(sm, ctx, 0.86)
    again = planner.plan(1.5, moved, V_IN, 1)
    np.testing.assert_allclose(sm.plan(ctx).segment.end()[0],
                               again.q_hit - 0.5 * T * again.qd_hit, atol=1e-9)
    assert sm.plan(ctx).segment.t0 == pytest.approx(0.86)


@pytest.mark.parametrize("attempts", [1, 3])
def test_a_reaim_of_the_backswing_tries_only_readapt_attempts_draws(attempts):
    """The re-aim while preparing asks the planner for StageMachineConfig.readapt_attempts draws
    (the hitting stage's own plan asks for them all)."""
    class Counting(StubPlanner):
        def candidates(self, *args, attempts=None, **kwargs):
            self.asked.append(attempts)
            return super().candidates(*args, attempts=attempts, **kwargs)

    planner = Counting()
    planner.asked = []
    sm, ctx = _machine(planner, backswing="hit", readapt_attempts=attempts)
    _predict(sm, ctx, 1.5)
    assert _tick(sm, ctx, 0.8) is Stage.PREPARATION
    asked = len(planner.asked)
    sm.p_WHit_input.FixValue(ctx, P_HIT + np.array([0.05, 0.0, 0.0]))
    _tick(sm, ctx, 0.86)                        # the re-aim
    assert planner.asked[asked:] == [attempts]
    with pytest.raises(ConfigError, match="readapt_attempts"):
        StageMachineConfig(readapt_attempts=0)


def test_a_failed_replan_keeps_the_plan_and_is_not_retried_for_the_same_prediction():
    class Flaky(StubPlanner):
        def plan(self, t_hit, p_WHit, v_WHit, ball_index, q_guess=None, stroke=None):
            if self.calls:                      # only the first plan succeeds
                self.calls.append((t_hit, np.array(p_WHit), ball_index))
                return Refusal("flaky")
            return super().plan(t_hit, p_WHit, v_WHit, ball_index, q_guess)

    planner = Flaky()
    sm, ctx = _machine(planner, adapt_lateral=False)
    _predict(sm, ctx, 1.5)
    _tick(sm, ctx, 0.8)
    _tick(sm, ctx, 1.15)
    first = sm.plan(ctx).hit
    _predict(sm, ctx, 1.5, p=P_HIT + [0.02, 0, 0])
    _tick(sm, ctx, 1.2)
    assert sm.stage(ctx) is Stage.HITTING and sm.plan(ctx).hit is first
    assert "flaky" in sm.plan(ctx).last_reason and len(planner.calls) == 2
    _tick(sm, ctx, 1.202)                                    # same prediction: not retried
    assert len(planner.calls) == 2
    _predict(sm, ctx, 1.5, p=P_HIT + [0.03, 0, 0])
    _tick(sm, ctx, 1.204)                                    # it moved: tried again
    assert len(planner.calls) == 3


def test_a_failed_direct_stroke_is_searched_again_only_once_the_ball_moved_away():
    """A direct stroke's full search that failed is not repeated on every 60 Hz frame: only once
    the ball is predicted more than miss_tolerance (3 cm) away, or 50 ms sooner or later."""
    planner = StubPlanner(refuse=True)
    sm, ctx = _machine(planner)
    plan = sm.plan(ctx)
    q, qd, qdd = plan.segment.at(1.0)
    tol = sm.config.miss_tolerance

    def search(t_hit, dx, plan):
        out = sm._direct(1.0, plan, (t_hit, P_HIT + [dx, 0, 0], V_IN), q, qd, qdd, 1)
        assert not isinstance(out, tuple)              # the stub refuses every hit
        return out

    plan = search(1.5, 0.0, plan)
    assert len(planner.calls) == 1 and plan.failed_direct[0] == 1.5
    plan = search(1.52, 0.9 * tol, plan)               # a frame later, moved a little: no search
    assert len(planner.calls) == 1 and plan.failed_direct[0] == 1.5
    plan = search(1.5, 1.1 * tol, plan)                # beyond miss_tolerance: searched again
    assert len(planner.calls) == 2
    np.testing.assert_allclose(plan.failed_direct[1], P_HIT + [1.1 * tol, 0, 0])
    plan = search(1.56, 1.1 * tol, plan)               # 60 ms later: searched again
    assert len(planner.calls) == 3


def test_a_refusal_near_a_joint_limit_comes_to_rest_within_the_limits():
    """The desired state at a refusal mid-backswing in serve 160 of the biomimetic 1000-serve run:
    J5 6 mm inside its planner limit and moving towards it, large accelerations from a short refit.
    Every quintic to a fixed posture from there fails (a short one on torque, a long one overshoots
    the limit; the old fallback ran J1 at 1.63x its speed limit): the way to rest is a stop braking
    steadily, within every limit and clear of the table, then on to the waiting posture."""
    from tabletennis.planning.planner import HitPlanner

    sm = StageMachine(HitPlanner(PlannerConfig(), model=thesis_model()), StageMachineConfig())
    q = np.array([-0.8084, -0.041, -1.5802, 2.5852, -4.6537, -1.0952, -1.3069])
    qd = np.array([-0.0259, 0.2986, -0.3695, -0.8078, -0.4893, 1.7613, -0.7489])
    qdd = np.array([13.975, 5.592, 4.205, -24.601, 8.686, 46.142, -9.203])
    assert q[4] - sm.limits.q_lo[4] < 0.01
    seg = sm._rest_motion(0.956, q, qd, qdd, sm.rest, sm.config.return_duration)
    assert sm.feasibility.check(seg) == ""
    assert sm.clearance.segment_violation(seg) == ""
    q1, qd1, _ = seg.end()
    np.testing.assert_allclose(qd1, 0.0, atol=1e-9)
    # From the stop, the machine sets off for the waiting posture once at rest.
    back = sm._rest_motion(seg.t1, q1, qd1, 0.0, sm.rest, sm.config.return_duration)
    assert sm.feasibility.check(back) == "" and sm.clearance.segment_violation(back) == ""
    np.testing.assert_allclose(back.end()[0], sm.rest, atol=1e-9)


def test_a_refusal_mid_backswing_keeps_the_backswing_when_nothing_else_fits():
    """A backswing that brings J6 to 5 mm of its limit at speed: refused 60 ms in (6 rad/s, 0.14 rad
    from the limit), no quintic to rest fits (the old return ran one passing the limit by 8 rad); the
    backswing itself, checked whole before it ran, ends at rest inside the limits and is kept."""
    from tabletennis.planning.planner import HitPlanner
    from tabletennis.planning.stages import Plan
    from tabletennis.quintic import Segment

    sm = StageMachine(HitPlanner(PlannerConfig(), model=thesis_model()), StageMachineConfig())
    lo = sm.limits.q_lo
    q0, qb = sm.rest.copy(), sm.rest.copy()
    q0[5], qb[5] = lo[5] + 0.35, lo[5] + 0.005
    backswing = Segment.make(0.0, 0.107, q0, 0.0, 0.0, qb, 0.0, 0.0)
    assert sm.feasibility.check(backswing) == ""
    new = sm._to_rest(0.06, Plan(backswing), "refused")
    assert new.segment is backswing and new.t_stage_start == 0.06
    assert sm.feasibility.check(new.segment) == ""


def test_a_hitting_quintic_too_fast_for_j1_is_run_with_a_cruise_within_the_limit():
    from dataclasses import replace

    stroke = stroke_for(P_HIT)
    # J1 turns 0.45 rad from the backswing to the hit (0.5 rad/s there) in the 0.35 s hitting
    # stage: the quintic peaks at 2.12 rad/s, the cruise at 1.60; plans may use 0.95 x 2.0.
    shift = stroke.backswing[0] + 0.45 - (stroke.comfort[0] + 0.01 * P_HIT[0])

    class FarPlanner(StubPlanner):
        limits = replace(LIMITS, v_max=np.full(7, 2.0), tau_max=np.full(7, np.inf))

        def plan(self, t_hit, p_WHit, v_WHit, ball_index, q_guess=None, stroke=None):
            hit = super().plan(t_hit, p_WHit, v_WHit, ball_index, q_guess)
            return replace(hit, q_hit=hit.q_hit + np.array([shift, 0, 0, 0, 0, 0, 0]))

    for ramp, expected in ((0.0, Stage.AWAITING), (0.25, Stage.HITTING)):
        sm, ctx = _machine(FarPlanner(), adapt_lateral=False, cruise_ramp=ramp,
                           prepare_early=True)
        _predict(sm, ctx, 3.0)
        for t in np.arange(0.8, 2.65, 0.05):          # the backswing, reached at rest
            _tick(sm, ctx, t)
        assert _desired(sm, ctx)[0][0] == pytest.approx(stroke.backswing[0], abs=1e-3)
        assert _tick(sm, ctx, 2.65) is expected, sm.plan(ctx).last_reason
    assert "joint 1" not in sm.plan(ctx).last_reason
    peak = 0.0
    for t in np.arange(2.652, 3.0, 0.002):
        _tick(sm, ctx, t)
        peak = max(peak, float(np.max(np.abs(_desired(sm, ctx)[1]))))
    assert 1.5 < peak <= 0.95 * 2.0
    assert _desired(sm, ctx)[0][0] == pytest.approx(sm.plan(ctx).hit.q_hit[0], abs=1e-2)


def test_a_hit_whose_follow_through_meets_the_table_cannot_stop_even_with_room_on_every_joint():
    """The hit of serve 64 of the replayed measured serves: every joint has more than a second of
    travel left at its hitting speed, and every way to rest after it brings link 6 within its
    margin of the table. It was once accepted unchecked, and the arm touched the table (4 mm)."""
    from tabletennis.planning.planner import HitPlanner

    sm = StageMachine(HitPlanner(PlannerConfig(), model=thesis_model()), StageMachineConfig())
    q = np.array([-0.43628, 0.20985, -0.87276, 1.44342, -3.44252, -0.62446, -1.36689])
    qd = np.array([0.55177, 0.62478, 3.09420, 0.24675, 2.46793, 0.29480, 0.0])
    room = np.where(qd > 0, sm.limits.q_hi - q, q - sm.limits.q_lo)
    assert np.all(room >= np.abs(qd))
    hit = PlannedHit(1.1, np.zeros(3), np.zeros(3), q, qd, np.zeros(3), np.array([0, -1.0, 0]),
                     np.zeros(3), Target(np.array([0, -2.5, -0.9]), -0.55), StrokeKind.FOREHAND, 0)
    why = sm._can_stop(hit)
    assert why.startswith("the follow-through") and "table" in why


def test_prepare_by_time_aims_the_backswing_at_the_hit_posture_reached_in_time():
    """The first plan's posture turns J1 2 rad away (2 rad/s at most: its backswing ends long after
    the hitting stage's start); another IK branch of the same hit is near the arm. With
    prepare_by_time the backswing aims at that one and is reached by the hitting stage's start;
    without, at the first plan's, late."""
    from dataclasses import replace

    class Branches(StubPlanner):
        limits = replace(LIMITS, v_max=np.array([2.0] + [np.inf] * 6), tau_max=np.full(7, np.inf))

        def plan(self, t_hit, p_WHit, v_WHit, ball_index, q_guess=None, stroke=None):
            hit = super().plan(t_hit, p_WHit, v_WHit, ball_index, q_guess)
            return replace(hit, q_hit=hit.q_hit + np.array([2.0, 0, 0, 0, 0, 0, 0]))

        def branch_plans(self, planned, runway=None):
            yield super().plan(planned.t_hit, planned.p_WHit, planned.v_WHit, planned.ball_index)

        def candidates(self, t_hit, p_WHit, v_WHit, ball_index, q_guess=None, stroke=None,
                       near=None, window=True, branches=False, target=None, attempts=None,
                       runway=None, warm=None):
            far = self.plan(t_hit, p_WHit, v_WHit, ball_index, q_guess)
            yield far
            if branches:
                yield from self.branch_plans(far)

    stroke = stroke_for(P_HIT)
    t_start = 1.5 - 0.35                             # the hitting stage's start
    for by_time in (True, False):
        sm, ctx = _machine(Branches(), prepare_by_time=by_time, rest_cruise=False)
        _predict(sm, ctx, 1.5)
        assert _tick(sm, ctx, 0.8) is Stage.PREPARATION
        seg = sm.plan(ctx).segment
        if by_time:
            np.testing.assert_allclose(seg.end()[0], stroke.backswing, atol=1e-9)
            assert seg.t1 <= t_start + sm.config.period
            assert _tick(sm, ctx, t_start) is Stage.HITTING
        else:
            assert seg.end()[0][0] > stroke.backswing[0] + 1.5
            assert seg.t1 > t_start + 1.0


class ReplanRecorder(StubPlanner):
    """Records the draws each search asks for; a re-plan (target given) fails when
    `fails(attempts)`; the first plan of a stroke always succeeds."""

    def __init__(self, fails):
        super().__init__()
        self.fails, self.attempts = fails, []

    def candidates(self, t_hit, p_WHit, v_WHit, ball_index, q_guess=None, stroke=None,
                   near=None, window=True, branches=False, target=None, attempts=None,
                   runway=None, warm=None):
        self.attempts.append(attempts)
        if target is not None and self.fails(attempts):
            yield Refusal("re-plan fails")
            return
        yield self.plan(t_hit, p_WHit, v_WHit, ball_index, q_guess)



def test_a_late_backswing_with_no_direct_stroke_cruises_and_ends_sooner_within_the_limits():
    """J1 must turn 2 rad at 2 rad/s at most: the backswing's quintic (peak 1.875x its mean speed)
    ends 1.7 s after the first prediction; no direct stroke fits. With rest_cruise the
    preparation's backswing cruises: it ends at least 25 % sooner, inside the speed limit all
    along."""
    from dataclasses import replace

    class Far(StubPlanner):
        limits = replace(LIMITS, v_max=np.array([2.0] + [np.inf] * 6), tau_max=np.full(7, np.inf))

        def plan(self, t_hit, p_WHit, v_WHit, ball_index, q_guess=None, stroke=None):
            hit = super().plan(t_hit, p_WHit, v_WHit, ball_index, q_guess)
            return replace(hit, q_hit=hit.q_hit + np.array([2.0, 0, 0, 0, 0, 0, 0]))

    ends = {}
    for cruise in (False, True):
        sm, ctx = _machine(Far(), prepare_by_time=False, rest_cruise=cruise)
        _predict(sm, ctx, 1.5)
        assert _tick(sm, ctx, 0.8) is Stage.PREPARATION
        seg = sm.plan(ctx).segment
        ends[cruise] = seg.t1 - 0.8
        ts = np.linspace(seg.t0, seg.t1, 400)
        speed = np.max(np.abs([seg.at(float(t))[1][0] for t in ts]))
        assert speed <= sm.config.feasibility.speed_fraction * 2.0 + 1e-6
        assert sm.feasibility.check(seg) == ""
    assert ends[True] < 0.75 * ends[False]

def _stroke_under_way(planner):
    sm, ctx = _machine(planner, adapt_lateral=False)
    _predict(sm, ctx, 1.5)
    _tick(sm, ctx, 0.8)
    _tick(sm, ctx, 1.15)
    return sm, ctx


def test_a_ball_that_moves_away_from_a_failed_replan_gets_the_full_search_again():
    """After a failed re-plan only the stroke's own target is tried; a ball predicted more than
    miss_tolerance from the plan (and from where such a search last failed) gets every draw again."""
    planner = ReplanRecorder(fails=lambda attempts: attempts is not None)
    sm, ctx = _stroke_under_way(planner)
    tol = sm.config.miss_tolerance
    first = sm.plan(ctx).hit
    _predict(sm, ctx, 1.5, p=P_HIT + [0.5 * tol, 0, 0])
    _tick(sm, ctx, 1.2)                                   # re-plan with a few draws: fails
    assert sm.plan(ctx).hit is first and planner.attempts[-1] == sm.config.replan_attempts
    _predict(sm, ctx, 1.5, p=P_HIT + [0.8 * tol, 0, 0])
    _tick(sm, ctx, 1.202)                                 # near the plan: its own target only
    assert sm.plan(ctx).hit is first and planner.attempts[-1] == 0
    moved = P_HIT + [1.5 * tol, 0, 0]
    _predict(sm, ctx, 1.5, p=moved)
    _tick(sm, ctx, 1.204)                                 # beyond the tolerance: every draw
    assert planner.attempts[-1] is None
    np.testing.assert_allclose(sm.plan(ctx).hit.p_WHit, moved)


def test_a_failed_full_search_is_not_repeated_until_the_ball_moves_on_from_it():
    planner = ReplanRecorder(fails=lambda attempts: True)
    sm, ctx = _stroke_under_way(planner)
    tol = sm.config.miss_tolerance
    for k, (dx, expected) in enumerate([(0.5, 3), (1.5, None), (2.0, 0), (3.0, None)]):
        _predict(sm, ctx, 1.5, p=P_HIT + [dx * tol, 0, 0])
        _tick(sm, ctx, 1.2 + 0.002 * k)
        assert planner.attempts[-1] == expected, (dx, planner.attempts)
        assert sm.stage(ctx) is Stage.HITTING
