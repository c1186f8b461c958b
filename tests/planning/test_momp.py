"""MompStageMachine with the gating and the DmpSource, the prediction and the arm fixed: the stages of
one stroke, the mixture's exact motion handed from the source to the controller's input, the hit's
joint state reached at the hitting time, and a refused mixture."""

import dataclasses
import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput

from tabletennis.ball.model import BallModel
from tabletennis.control.switch import ReferenceSwitch
from tabletennis.planning.momp import MompStageMachine
from tabletennis.planning.oracle import predict_crossing
from tabletennis.planning.planner import HitPlanner
from tabletennis.planning.stage_machine import Stage, StageMachine
from tabletennis.planning.strokes import READY, WAITING_POSTURES
from tabletennis.players.momp import DMP_PORTS
from tabletennis.primitives.demonstrations import library_from_demonstrations
from tabletennis.primitives.dmp_source import DmpSource
from tabletennis.primitives.gating_system import MixtureGating
from tabletennis.primitives.library import LibraryEntry
from tabletennis.primitives.momp import MovementLibrary
from tabletennis.primitives.momp_config import HittingPoint
from tests.momp_support import chapter3, scripted_demonstrations

H = 0.002


@pytest.fixture(scope="module")
def setup():
    # Waiting at READY (the demonstrations' start: the stroke of this serve from CENTRAL needs J1
    # beyond its speed limit in the time left, and would be refused).
    scenario = chapter3(hitting_point=HittingPoint.PLANE).with_seed(5)
    scenario = dataclasses.replace(scenario, planner=dataclasses.replace(
        scenario.planner, stages=dataclasses.replace(scenario.planner.stages, waiting="ready")))
    demos = scripted_demonstrations(scenario, range(8))
    library = MovementLibrary.from_entries(library_from_demonstrations(demos))
    model = BallModel.from_world(scenario.world)
    planner = HitPlanner(scenario.planner, model=model)
    serve = __import__("tabletennis.world.launcher", fromlist=["Launcher"]).Launcher(
        scenario.launcher, model=model).serve(100)
    crossing = predict_crossing(serve.launch, model, scenario.planner.plane)
    return scenario, library, planner, crossing


def run(scenario, library, planner, crossing, t_first=0.1):
    """The loop without the world: the ball's crossing shown from t_first, crossing at 0.1 +
    its flight time; the arm held at READY. Returns the systems, the context and the logs."""
    b = DiagramBuilder()
    sm = b.AddSystem(MompStageMachine(planner, library, scenario.planner.stages, scenario.momp))
    gating = b.AddSystem(MixtureGating(library, scenario.momp.gating))
    source = b.AddSystem(DmpSource(list(library.primitives), time_step=H, combine=True))
    switch = b.AddSystem(ReferenceSwitch(7))
    b.Connect(sm.GetOutputPort("augmented_state"), gating.augmented_state_input)
    b.Connect(gating.mixture_weights_output, sm.mixture_weights_input)
    b.Connect(gating.mixture_weights_output, source.GetInputPort("mixture_weights"))
    for out, inp in DMP_PORTS.items():
        b.Connect(sm.GetOutputPort(out), source.GetInputPort(inp))
    b.Connect(sm.desired_state_output, switch.GetInputPort("a_desired_state"))
    b.Connect(sm.desired_acceleration_output, switch.GetInputPort("a_desired_acceleration"))
    b.Connect(source.GetOutputPort("desired_state"), switch.GetInputPort("b_desired_state"))
    b.Connect(source.GetOutputPort("desired_acceleration"),
              switch.GetInputPort("b_desired_acceleration"))
    b.Connect(sm.use_dmp_output, switch.GetInputPort("use_b"))
    logs = {"stage": LogVectorOutput(sm.stage_output, b, publish_period=H),
            "ref": LogVectorOutput(switch.desired_state_output, b, publish_period=H),
            "plan": LogVectorOutput(sm.desired_state_output, b, publish_period=H),
            "start": LogVectorOutput(sm.GetOutputPort("dmp_start"), b, publish_period=H),
            "phase": LogVectorOutput(source.GetOutputPort("phase"), b, publish_period=H)}
    diagram = b.Build()
    ctx = diagram.CreateDefaultContext()
    smc = sm.GetMyMutableContextFromRoot(ctx)
    t_hit = 0.1 + crossing.t_hit - crossing.t_from
    valid = sm.valid_input.FixValue(smc, [0.0])
    sm.t_hit_input.FixValue(smc, [t_hit])
    sm.p_WHit_input.FixValue(smc, crossing.p_WHit)
    sm.v_WHit_input.FixValue(smc, crossing.v_WHit)
    sm.arm_state_input.FixValue(smc, np.concatenate([READY, np.zeros(7)]))
    sim = Simulator(diagram, ctx)
    sim.AdvanceTo(t_first)
    valid.GetMutableData().set_value(np.array([1.0]))
    sim.AdvanceTo(t_hit + 0.05)
    data = {k: (log.FindLog(ctx).sample_times(), log.FindLog(ctx).data()) for k, log in logs.items()}
    return sm, smc, t_hit, data


def test_one_stroke_runs_its_stages_and_the_source_reaches_the_hit_on_time(setup):
    scenario, library, planner, crossing = setup
    sm, smc, t_hit, data = run(scenario, library, planner, crossing)
    t, stage = data["stage"][0], data["stage"][1][0]
    order = [int(s) for k, s in enumerate(stage) if k == 0 or s != stage[k - 1]]
    assert order == [Stage.AWAITING, Stage.PREPARATION, Stage.HITTING, Stage.FINISHING]
    trial = sm.trial_output.Eval(smc)
    assert trial.executed and trial.weights.sum() == pytest.approx(1.0)
    np.testing.assert_allclose(trial.augmented[:6], np.concatenate([crossing.p_WHit,
                                                                    crossing.v_WHit]))
    assert 0.5 < trial.augmented[6] <= t_hit - 0.1 + 1e-9   # the time to the hit when decided
    hit = planner.plan(t_hit, crossing.p_WHit, crossing.v_WHit, 1)
    # dmp_start rises at the update t_go, and the source's phase is 1 from that update on: Drake
    # runs the stage machine's unrestricted update before the source's discrete one. (A log at t
    # shows the outputs before the updates at t.)
    ts, start = data["start"][0], data["start"][1][0]
    t_go = ts[np.argmax(start > 0.5)] - H
    tp, phase = data["phase"][0], data["phase"][1][0]
    assert tp[np.flatnonzero(phase < 1.0)[0]] == pytest.approx(t_go + 2 * H)
    # While hitting, the controller's reference is the source's, and it is the stage machine's own
    # plan of the motion (replicated exactly: the safety stop looks ahead along it).
    tr, ref = data["ref"]
    _, plan = data["plan"]
    hitting = (stage == Stage.HITTING) & (t > t_go + H) & (t <= t_hit)
    assert hitting.sum() > 50
    np.testing.assert_allclose(ref[:, hitting], plan[:, hitting], atol=1e-9)
    # The reference the controller gets at the last step before t_hit is the planned hitting
    # state, less the motion of the rest of the step (the DMP's own error at its end is ~1 mrad).
    k = np.flatnonzero(tr <= t_hit + 1e-12)[-1]
    lead = t_hit - tr[k]
    np.testing.assert_allclose(ref[:7, k] + lead * hit.qd_hit, hit.q_hit, atol=3e-3)
    np.testing.assert_allclose(ref[7:, k], hit.qd_hit, atol=0.1)


def test_a_mixture_whose_stroke_leaves_the_limits_is_refused_with_its_reason(setup):
    scenario, library, planner, crossing = setup
    wild = [LibraryEntry(p.replace(weights=40.0 * p.weights), augmented_state=s)
            for p, s in zip(library.primitives, library.states)]
    sm, smc, t_hit, data = run(scenario, MovementLibrary.from_entries(wild), planner, crossing)
    stage = data["stage"][1][0]
    assert set(stage) <= {Stage.AWAITING}
    trial = sm.trial_output.Eval(smc)
    assert not trial.executed and trial.weights is not None
    assert "the mixture's stroke" in trial.reason
    refusals = sm.refusals_output.Eval(smc)
    assert len(refusals) == 1 and "the mixture's stroke" in refusals[0][1]
    np.testing.assert_allclose(data["ref"][1][:7, -1], sm.rest, atol=1e-9)   # it stayed at rest


def test_the_learned_player_waits_where_the_analytical_players_wait(setup):
    # Their strokes, the demonstrations, start there: waiting elsewhere (READY, 0.65 rad away at
    # J5, J6) cost every mixture a 0.5 s preparation to the demonstrated start, and the stroke the
    # time (section 3.3.3's untrained mixture returned 10 % instead of 90 % of 20 serves).
    scenario, library, planner, _ = setup
    stages = scenario.planner.stages
    sm = MompStageMachine(planner, library, stages, scenario.momp)
    np.testing.assert_array_equal(sm.rest, WAITING_POSTURES[stages.waiting])
    np.testing.assert_array_equal(sm.rest, StageMachine(planner, stages).rest)


@pytest.mark.parametrize("retry", [True, False])
@pytest.mark.parametrize("retry_stroke", [True, False])
def test_a_ball_refused_along_the_path_is_tried_again_later(setup, retry, retry_stroke):
    # As the adaptive player: an early (noisy) prediction is the least certain. A ball with no
    # hitting point (MompConfig.retry), or whose mixture's stroke was refused (retry_stroke: 14 of
    # 16 such balls of the chapter-2 run were returned on the retry), is tried again
    # retry_period later; with the flag off it is let go. Another ball (track) is always fresh.
    from types import SimpleNamespace

    from tabletennis.planning.momp import Inputs, MompPlan
    from tabletennis.planning.momp_meta import TrialRecord
    from tabletennis.planning.planner import Refusal
    from tabletennis.quintic import Segment

    scenario, library, planner, _ = setup
    momp = dataclasses.replace(scenario.momp, hitting_point=HittingPoint.PATH, retry=retry,
                               retry_stroke=retry_stroke)
    sm = MompStageMachine(planner, library, scenario.planner.stages, momp,
                          scenario.planner.adaptive)
    inputs = Inputs(None, SimpleNamespace(track_id=3), np.ones(library.size))
    period = scenario.planner.adaptive.retry_period
    held = Segment.hold(0.0, sm.rest)
    sm.chooser.first = lambda *a: Refusal("no feasible hit along the path")
    stage, no_hit = sm.step(1.0, Stage.AWAITING, MompPlan(held), inputs)
    sm._plan_stroke = lambda t, *a: (held, sm.rest, 0.0, math.inf, "the mixture's stroke: J6")
    pending = MompPlan(held, pending=True, trial=TrialRecord.refused(0, ""), track=3)
    stage_s, no_stroke = sm.step(1.0, Stage.AWAITING, pending, inputs)
    assert stage is stage_s is Stage.AWAITING
    assert no_hit.last_reason == "refused: no feasible hit along the path"
    assert no_stroke.last_reason == "refused: the mixture's stroke: J6"
    for plan, again in ((no_hit, retry), (no_stroke, retry_stroke)):
        assert plan.refused_track == 3
        assert not sm._fresh(1.0 + 0.5 * period, plan, inputs)
        assert sm._fresh(1.0 + period, plan, inputs) is again
        assert sm._fresh(1.0 + period, plan, Inputs(None, SimpleNamespace(track_id=4), None))
    # The ball's attempts (the learner's `trials`): a mixture refused, or run and missed, is kept
    # for the next attempt at its ball, and forgotten for another ball.
    assert no_stroke.trial.weights is not None and not no_stroke.attempts
    other = Inputs(None, SimpleNamespace(track_id=4), None)
    ran = dataclasses.replace(no_stroke, trial=dataclasses.replace(no_stroke.trial, executed=True),
                              refused_track=-1)
    for plan in ((no_stroke, ran) if retry_stroke else (ran,)):
        _, again = sm.step(1.0 + period, Stage.AWAITING, plan, inputs)
        assert again.attempts == (plan.trial,) and again.trial.weights is None
        assert sm.step(1.0 + period, Stage.AWAITING, plan, other)[1].attempts == ()
    assert sm.step(1.0 + period, Stage.AWAITING, no_hit, inputs)[1].attempts == ()


def test_a_stroke_that_would_miss_after_a_failed_re_plan_is_stopped_and_its_ball_tried_again(
        setup):
    # MompConfig.abort_distance: in the chapter-2 run every missed stroke of the learned player
    # had kept its first plan after its re-plans left the limits, and passed a median 18 cm from
    # the ball. A failed re-plan with the predicted ball farther than abort_distance from the hit
    # stops the stroke (the arm to rest) and tries the ball again retry_period later, once the
    # last abort_after (3) re-plans failed so; nearer, sooner, or with the switch off, the kept
    # plan runs on.
    from types import SimpleNamespace

    from tabletennis.planning.momp import Inputs, MompPlan
    from tabletennis.planning.momp_meta import TrialRecord
    from tabletennis.quintic import Segment

    scenario, library, planner, crossing = setup
    t_hit = 0.1 + crossing.t_hit - crossing.t_from
    hit = planner.plan(t_hit, crossing.p_WHit, crossing.v_WHit, 1)
    period = scenario.planner.adaptive.retry_period
    trial = TrialRecord(1, np.zeros(7), np.zeros(15), weights=np.ones(library.size),
                        executed=True)

    def replanned(offset, doomed=2, **momp):
        momp = dataclasses.replace(scenario.momp, hitting_point=HittingPoint.PATH, **momp)
        sm = MompStageMachine(planner, library, scenario.planner.stages, momp,
                              scenario.planner.adaptive)
        sm._replan = lambda t, plan, inputs: dataclasses.replace(
            plan, failed_replan=(3, t), t_replanned=t,
            last_reason="re-plan kept the old plan: joint 6 passes its position limit")
        sample = lambda ts: (np.array([hit.p_WHit + offset]), np.array([hit.v_WHit]))  # noqa
        path = SimpleNamespace(track_id=3, t_estimate=0.2, path=SimpleNamespace(
            t_start=0.0, t_end=5.0, sample=sample))
        plan = MompPlan(Segment.hold(0.0, READY), hit=hit, trial=trial, t_go=0.4, track=3,
                        ball_index=1, doomed=doomed)
        return sm.step(0.2, Stage.PREPARATION, plan, Inputs(None, path, None))

    stage, plan = replanned(np.array([0.0, 0.0, 0.3]))
    assert stage is Stage.AWAITING and plan.hit is None and plan.refused_track == 3
    assert plan.retry_after == pytest.approx(0.2 + period)
    assert plan.last_reason == ("refused: the stroke would pass 0.30 m from the ball, and its "
                                "re-plan: joint 6 passes its position limit")
    assert plan.trial.executed and plan.trial.reason.startswith("the stroke would pass")
    np.testing.assert_allclose(plan.segment.at(plan.segment.t1)[0], READY, atol=1e-9)
    for offset, momp in ((0.05, {}), (0.3, dict(retry_stroke=False)),
                         (0.3, dict(abort_distance=0.0)), (0.3, dict(doomed=1))):
        stage, plan = replanned(np.array([0.0, 0.0, offset]), **momp)
        assert stage is Stage.PREPARATION and plan.hit is hit
        if "doomed" in momp or offset < 0.1:   # the count: up by one, or back to 0 when nearer
            assert plan.doomed == (0 if offset < 0.1 else 2)


def test_a_stroke_swinging_past_a_joint_limit_is_shortened_until_it_keeps_it(setup):
    # The mixture's moving target (Eq. 3.8's quintic) from rest to a goal velocity g-dot_f swings
    # back by about 0.2 g-dot_f T before it meets the goal: J6 waiting at -1.25 rad (0.25 rad from
    # its limit) and meeting the ball at 4 rad/s after the mixture's 0.59 s passes its limit
    # (the chapter-2 world's commonest refusal of the learned player). FEASIBLE takes the longest of
    # the shorter durations whose stroke keeps every limit; MIXTURE (the thesis's) refuses.
    from tabletennis.planning.momp import stroke_durations
    from tabletennis.primitives.momp_config import StrokeDuration

    scenario, library, planner, crossing = setup
    t_hit = 0.1 + crossing.t_hit - crossing.t_from
    hit = planner.plan(t_hit, crossing.p_WHit, crossing.v_WHit, 1)
    c = library.weights(np.ones(library.size))
    y0 = library.start(c, hit.q_hit)
    q_hit, qd_hit = hit.q_hit.copy(), hit.qd_hit.copy()
    q_hit[5], qd_hit[5] = y0[5], 4.0
    hit = dataclasses.replace(hit, q_hit=q_hit, qd_hit=qd_hit)
    rest = np.zeros(7)
    plans = {}
    for rule in StrokeDuration:
        momp = dataclasses.replace(scenario.momp, duration=rule)
        sm = MompStageMachine(planner, library, scenario.planner.stages, momp)
        plans[rule] = sm._plan_stroke(0.1, READY, rest, rest, hit, c)
    T_mix = library.duration(c)
    assert plans[StrokeDuration.MIXTURE][2] == pytest.approx(T_mix)
    assert "joint 6 passes its position limit" in plans[StrokeDuration.MIXTURE][4]
    _, _, T, t_go, why = plans[StrokeDuration.FEASIBLE]
    assert why == "" and T < T_mix and t_go == pytest.approx(t_hit - T)
    tried = stroke_durations(T_mix, scenario.planner.stages.hitting_duration_min, sm.momp)
    k = tried.index(T)
    dips = []
    for Tk in tried[:k + 1]:
        motion, why_k = sm._stroke(c, y0, hit, t_hit - Tk, Tk - H)
        dips.append(y0[5] - motion.run.position[:, 5].min())
        assert (why_k == "") == (Tk == T)   # every longer one fails, the one taken keeps the limits
    assert np.all(np.diff(dips) < 0)        # a shorter stroke swings back less
    assert y0[5] - dips[-1] >= sm.limits.q_lo[5]
    assert dips[0] == pytest.approx(0.2 * 4.0 * T_mix, rel=0.3)
    # At 6 rad/s even the shortest hitting stage swings past the limit: refused, saying so.
    qd_hit[5] = 6.0
    *_, why = sm._plan_stroke(0.1, READY, rest, rest, dataclasses.replace(hit, qd_hit=qd_hit), c)
    assert why.startswith("the mixture's stroke: joint 6 passes its position limit")
    # ... and the shortest's own reason follows (here J6's range too, by less).
    assert f"; so do {len(tried) - 1} shorter strokes, down to 0.250 s (mixture's stroke: " in why
    assert why.endswith(")") and why.count("joint 6 passes its position limit") == 2


def test_a_stroke_that_cannot_stop_after_the_hit_is_refused(setup):
    # J5 meeting the ball 0.04 rad from its limit and moving at 2 rad/s towards it: the stroke
    # keeps every limit up to the hit, but no follow-through stops it in time (about 50 rad/s^2).
    # Serve 462 of the chapter-2 run went ahead with such a stroke; its follow-through fell back
    # to an unchecked stop that pressed the forearm 8 mm into the table. 0.2 rad away it stops.
    scenario, library, planner, crossing = setup
    t_hit = 0.1 + crossing.t_hit - crossing.t_from
    hit = planner.plan(t_hit, crossing.p_WHit, crossing.v_WHit, 1)
    c = library.weights(np.ones(library.size))
    sm = MompStageMachine(planner, library, scenario.planner.stages, scenario.momp)
    lo, rest, T = sm.limits.q_lo, np.zeros(7), library.duration(c)
    reasons = {}
    for gap in (0.04, 0.2):
        q_hit, qd_hit = hit.q_hit.copy(), hit.qd_hit.copy()
        q_hit[4], qd_hit[4] = lo[4] + gap, -2.0
        near = dataclasses.replace(hit, q_hit=q_hit, qd_hit=qd_hit)
        motion, why = sm._stroke(c, library.start(c, q_hit), near, t_hit - T, T - H)
        assert motion.run.position[:, 4].min() >= lo[4] - 1e-9   # the stroke itself keeps it
        reasons[gap] = (why, sm._plan_stroke(0.1, READY, rest, rest, near, c)[4])
        if not why:
            t_f = np.ceil((t_hit - 1e-9) / H) * H
            finish = sm._follow_through(t_f, *motion.at(t_f)[:2])[0]
            q = np.array([finish.at(t)[0] for t in np.linspace(finish.t0, finish.t1, 200)])
            assert q[:, 4].min() >= lo[4] - 1e-9 and np.allclose(finish.end()[1], 0.0)
    for why in reasons[0.04]:
        assert why.startswith("the follow-through: joint 5 passes its position limit")
    assert reasons[0.2] == ("", "")


def test_a_follow_through_that_can_only_brake_is_one(setup):
    # J5 0.08 rad from its limit at 2 rad/s towards it: no follow-through along the hitting
    # velocity fits, but braking where the arm is does (rest.py's stop, 50 ms). That stop is
    # checked like the rest, so the hit can stop ('' ); 0.04 rad from the limit nothing fits.
    from tabletennis.planning.rest import follow_through

    scenario, library, planner, crossing = setup
    t_hit = 0.1 + crossing.t_hit - crossing.t_from
    hit = planner.plan(t_hit, crossing.p_WHit, crossing.v_WHit, 1)
    sm = MompStageMachine(planner, library, scenario.planner.stages, scenario.momp)
    lo = sm.limits.q_lo
    for gap, stops in ((0.08, True), (0.04, False)):
        q1, qd1 = hit.q_hit.copy(), hit.qd_hit.copy()
        q1[4], qd1[4] = lo[4] + gap, -2.0
        seg, why = follow_through(1.0, q1, qd1, 0.12, feasibility=sm.feasibility,
                                  clearance=sm.clearance, period=H)
        assert (why == "") == stops, why
        q = np.array([seg.at(t)[0] for t in np.linspace(seg.t0, seg.t1, 400)])
        if stops:
            assert seg.t1 - seg.t0 < 0.12   # the brake, not a way on along the velocity
            assert q[:, 4].min() >= lo[4] - 1e-9 and np.allclose(seg.end()[1], 0.0)
            assert sm.feasibility.check(seg) == "" and sm.clearance.segment_violation(seg) == ""
        else:
            assert why.startswith("joint 5 passes its position limit") and q[:, 4].min() < lo[4]


def test_stroke_durations_descend_by_the_ratio_to_the_shortest_hitting_stage():
    from tabletennis.errors import ConfigError
    from tabletennis.planning.momp import stroke_durations
    from tabletennis.primitives.momp_config import MompConfig, StrokeDuration

    assert stroke_durations(1.0, 0.25, MompConfig(duration=StrokeDuration.MIXTURE)) == (1.0,)
    d = stroke_durations(1.0, 0.25, MompConfig(duration_ratio=0.8))
    np.testing.assert_allclose(d, [1.0, 0.8, 0.64, 0.512, 0.4096, 0.32768, 0.262144, 0.25])
    assert stroke_durations(0.25, 0.25, MompConfig()) == (0.25,)
    for bad in (1.0, 0.1, float("nan")):
        with pytest.raises(ConfigError, match="duration_ratio"):
            MompConfig(duration_ratio=bad)
