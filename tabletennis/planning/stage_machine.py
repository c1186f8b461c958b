"""StageMachine: the biomimetic player's four movement stages (thesis Algorithm 1, sections 2.3.1 and
2.3.5) as a LeafSystem.

    Awaiting    -> Preparation  when t_hp <= preparation_duration + t_hs_max (backswing starts;
                                the backswing is turned about J1 towards the predicted hit)
    Preparation -> Hitting      when t_hp <= t_hs_max: the hit is planned (HitPlanner) and the hitting
                                quintic runs from the current desired state to the hitting state
    Hitting     -> Finishing    when the planned hitting time has passed (the ball is met then; the
                                finishing quintic starts from the planned hitting state)
    Finishing   -> Awaiting     when the finishing motion ends; Awaiting returns to the rest posture
with t_hp = t_hit - t. Hitting-stage duration = t_hp clamped to [t_hs_min, t_hs_max] = [0.25, 0.35] s;
if t_hp < t_hs_min when the stroke would start, or no hit can be planned, or the hitting quintic
would exceed a joint's speed limit anywhere along the way, the ball is refused (let go, the arm
returns to rest) and not tried again. While hitting, the hitting quintic (and so the finishing
one, which starts from its end) is re-planned whenever the predicted hitting point / time / velocity
changes, up to `replan_cutoff` (100 ms) before the predicted impact. A ball that reaches t_hp <=
t_hs_max while Awaiting goes straight to Hitting.

Trajectories are fifth-order polynomials per joint between stage boundary states (quintic.py); the
hitting stage ends with the acceleration-minimising final acceleration. Every stage starts from the
desired state of the moment it starts, so the reference is continuous in position, velocity and
acceleration.

Input ports:
    valid (1), t_hit (1: absolute time [s]), p_WHit (3), v_WHit (3): the HittingPlanePredictor's
        outputs of the same names;
    arm_state (14): measured [q, v]; read once, at initialisation, to start from where the arm is.
Output ports:
    desired_state (14): [q_d, v_d], for add_arm_controller's desired_state input;
    desired_acceleration (7): a_d;
    stage (1): the Stage value (0 awaiting, 1 preparation, 2 hitting, 3 finishing);
    planned_hit (34): the current plan, layout planner.PLANNED_HIT_LAYOUT (zeros when none);
    refusals (abstract): the (time [s], reason) of each ball refused so far (the last 32), for
        evaluation and logs.
State (abstract, changed by a periodic unrestricted update every `period` and by forced updates):
    index 0: the Stage; index 1: the `Plan` (current segment, planned hit, ball counter, refusals).
Parameter: first_ball_index (numeric): the strategy's draw index of the first ball is this + 1 (0 by
    default; an evaluation sets it per episode so that each serve gets its own seeded targets in one
    built diagram, `set_first_ball_index`).
"""

from __future__ import annotations

import itertools
import operator
from dataclasses import replace

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem

from tabletennis.errors import ConfigError
from tabletennis.planning.clearance import ClearanceConfig, TableClearance
from tabletennis.planning.config import StageMachineConfig
from tabletennis.planning.limits import Feasibility
from tabletennis.planning.planner import (PLANNED_HIT_SIZE, PlannedHit, Refusal,
                                          first_acceptable)
from tabletennis.planning.rest import fit_rest, follow_through, rest_motion
from tabletennis.planning.safety import safety_stop
from tabletennis.planning.stages import Plan, Stage, moved, state_at
from tabletennis.planning.strokes import STROKES, WAITING_POSTURES, stroke_for
from tabletennis.quintic import Segment, min_peak_final_acceleration, speed_shapes

_EPS = 1e-9   # s: comparisons of times tolerate rounding (1.5 - 1.15 > 0.35 in floats)
_NEW_T_HIT = 0.05   # s: a prediction whose hitting time moved more is searched afresh


class StageMachine(LeafSystem):
    """The four-stage machine of the module docstring."""

    def __init__(self, planner, config: StageMachineConfig, rest=None):
        """planner: a HitPlanner (or anything with its `candidates`, `plan`, `limits` and, with
        prepare_by_time, `branch_plans`); rest: the waiting posture (config.waiting's if None)."""
        super().__init__()
        if not isinstance(config, StageMachineConfig):
            raise ConfigError(f"StageMachine needs a StageMachineConfig, got {config!r}")
        needs = ("candidates", "plan", "limits") + ("branch_plans",) * config.prepare_by_time
        missing = [a for a in needs if not hasattr(planner, a)]
        if missing:
            raise ConfigError(f"StageMachine's planner {planner!r} lacks {missing}")
        self.config = config
        self.planner = planner
        self.rest = np.asarray(WAITING_POSTURES[config.waiting] if rest is None else rest,
                               dtype=float).copy()
        # The joint limits the planner plans with: every segment must respect them all along (the
        # planner's IK only checks the hit itself), speeds and the torques that run it included.
        self.limits = planner.limits
        #: The run-up room a failing hit is planned again with (HitPlanner.runway_plan), or None.
        self.runway = config.hitting_duration_max if config.runway_from_hitting_stage else None
        self._last_hitting = None   # (arguments, segment) of the last _hitting_segment
        self.feasibility = Feasibility(config.feasibility, planner.limits,
                                       scene=planner.model.scene)
        # The planner's own table check when it has one (HitPlanner's IK), else the defaults'.
        self.clearance = getattr(getattr(planner, "ik", None), "clearance", None) or TableClearance(
            ClearanceConfig(), scene=planner.model.scene)
        self.valid_input = self.DeclareVectorInputPort("valid", 1)
        self.t_hit_input = self.DeclareVectorInputPort("t_hit", 1)
        self.p_WHit_input = self.DeclareVectorInputPort("p_WHit", 3)
        self.v_WHit_input = self.DeclareVectorInputPort("v_WHit", 3)
        self.arm_state_input = self.DeclareVectorInputPort("arm_state", 14)
        self._stage_index = self.DeclareAbstractState(AbstractValue.Make(Stage.AWAITING))
        self._plan_index = self.DeclareAbstractState(
            AbstractValue.Make(Plan(Segment.hold(0.0, self.rest))))
        self.desired_state_output = self.DeclareVectorOutputPort(
            "desired_state", 14, self._calc_desired_state,
            prerequisites_of_calc={self.abstract_state_ticket(self._plan_index),
                                   self.time_ticket()})
        self.desired_acceleration_output = self.DeclareVectorOutputPort(
            "desired_acceleration", 7, self._calc_desired_acceleration,
            prerequisites_of_calc={self.abstract_state_ticket(self._plan_index),
                                   self.time_ticket()})
        self.stage_output = self.DeclareVectorOutputPort(
            "stage", 1, self._calc_stage,
            prerequisites_of_calc={self.abstract_state_ticket(self._stage_index)})
        self.planned_hit_output = self.DeclareVectorOutputPort(
            "planned_hit", PLANNED_HIT_SIZE, self._calc_planned_hit,
            prerequisites_of_calc={self.abstract_state_ticket(self._plan_index)})
        self.refusals_output = self.DeclareAbstractOutputPort(
            "refusals", lambda: AbstractValue.Make(()), self._calc_refusals,
            prerequisites_of_calc={self.abstract_state_ticket(self._plan_index)})
        self._first_ball_index = self.DeclareNumericParameter(BasicVector([0.0]))
        self.DeclareInitializationUnrestrictedUpdateEvent(self._initialize)
        self.DeclarePeriodicUnrestrictedUpdateEvent(self.config.period, 0.0, self._update)
        self.DeclareForcedUnrestrictedUpdateEvent(self._update)

    # Reading the state ---------------------------------------------------------------------------
    def stage(self, context) -> Stage:
        return context.get_abstract_state(self._stage_index).get_value()

    def plan(self, context) -> Plan:
        return context.get_abstract_state(self._plan_index).get_value()

    def set_first_ball_index(self, context, index: int) -> None:
        """Sets the first_ball_index parameter (module docstring) in this system's context; it takes
        effect at the next initialization."""
        if isinstance(index, bool) or not isinstance(index, (int, np.integer)) or not (
                0 <= index < 2 ** 53):
            raise ConfigError(f"StageMachine first_ball_index must be a non-negative integer "
                              f"below 2^53, got {index!r}")
        context.get_mutable_numeric_parameter(self._first_ball_index).SetAtIndex(0, float(index))

    def set_stage_and_plan(self, context, stage: Stage, plan: Plan) -> None:
        """For tests and scenarios: put the machine in a given state."""
        context.get_mutable_abstract_state(self._stage_index).set_value(stage)
        context.get_mutable_abstract_state(self._plan_index).set_value(plan)

    # Outputs ------------------------------------------------------------------------------------
    def _calc_desired_state(self, context, output: BasicVector) -> None:
        q, qd, _ = state_at(self.plan(context).segment, context.get_time())
        output.SetFromVector(np.concatenate([q, qd]))

    def _calc_desired_acceleration(self, context, output: BasicVector) -> None:
        _, _, qdd = state_at(self.plan(context).segment, context.get_time())
        output.SetFromVector(qdd)

    def _calc_stage(self, context, output: BasicVector) -> None:
        output.SetFromVector([float(self.stage(context))])

    def _calc_refusals(self, context, output) -> None:
        output.set_value(self.plan(context).refused)

    def _calc_planned_hit(self, context, output: BasicVector) -> None:
        hit = self.plan(context).hit
        output.SetFromVector(hit.as_vector() if hit is not None else np.zeros(PLANNED_HIT_SIZE))

    # Updates ------------------------------------------------------------------------------------
    def _initialize(self, context, state) -> None:
        x = self.arm_state_input.Eval(context) if self.arm_state_input.HasValue(context) else None
        t = context.get_time()
        first = int(context.get_numeric_parameter(self._first_ball_index).GetAtIndex(0))
        if x is None:
            plan = Plan(Segment.hold(t, self.rest), t_stage_start=t, ball_index=first)
        else:
            plan = Plan(Segment.make(t, t + self.config.return_duration, x[:7], x[7:], 0.0,
                                     self.rest, 0.0, 0.0), t_stage_start=t, ball_index=first)
        state.get_mutable_abstract_state(self._stage_index).set_value(Stage.AWAITING)
        state.get_mutable_abstract_state(self._plan_index).set_value(plan)

    def _update(self, context, state) -> None:
        t = context.get_time()
        stage, plan = self.stage(context), self.plan(context)
        prediction = None
        if self.valid_input.HasValue(context) and self.valid_input.Eval(context)[0] > 0.5:
            prediction = (float(self.t_hit_input.Eval(context)[0]),
                          np.array(self.p_WHit_input.Eval(context)),
                          np.array(self.v_WHit_input.Eval(context)))
        new_stage, new_plan = self.guard(t, *self.step(t, stage, plan, prediction))
        state.get_mutable_abstract_state(self._stage_index).set_value(new_stage)
        state.get_mutable_abstract_state(self._plan_index).set_value(new_plan)

    # The transition logic (no Drake in here) ----------------------------------------------------
    def step(self, t: float, stage: Stage, plan: Plan, prediction) -> tuple[Stage, Plan]:
        """One update: (stage, plan) at time t given the prediction (t_hit, p_WHit, v_WHit) or None."""
        c = self.config
        q, qd, qdd = state_at(plan.segment, t)
        if stage is Stage.AWAITING or stage is Stage.PREPARATION:
            fresh = prediction is not None and abs(prediction[0] - plan.refused_t_hit) > _NEW_T_HIT
            if not fresh:
                if stage is Stage.PREPARATION and t - plan.t_predicted > c.prediction_dropout:
                    # The ball was lost: back to rest.
                    return Stage.AWAITING, self._to_rest(t, plan, "prediction lost")
                if (stage is Stage.AWAITING and t >= plan.segment.t1 - 1e-9
                        and t - plan.t_stage_start >= 0.1
                        and np.max(np.abs(plan.segment.end()[0] - self.rest)) > 1e-3):
                    # Stopped short of the waiting posture (a stop where the arm was, when no
                    # way back fitted the limits): from rest, set off for it again.
                    return stage, self._to_rest(t, plan, "")
                return stage, plan
            plan = replace(plan, t_predicted=t)
            t_hit, p_hit, v_hit = prediction
            t_hp = t_hit - t
            lead = c.preparation_duration + c.hitting_duration_max
            if stage is Stage.AWAITING and t_hp > lead + _EPS and not c.prepare_early:
                return stage, plan
            if t_hp < c.hitting_duration_min - _EPS:
                return Stage.AWAITING, self._refuse(t, plan, t_hit, f"t_hp {t_hp:.3f} s < "
                                                    f"{c.hitting_duration_min} s", stage)
            if t_hp > c.hitting_duration_max + _EPS:
                if stage is Stage.PREPARATION:
                    plan = self._readapt(t, plan, prediction, q, qd, qdd)
                    late = plan.segment.t1 > t_hit - c.hitting_duration_max + c.period
                    if c.direct_when_late and late:
                        direct = self._direct(t, plan, prediction, q, qd, qdd, plan.ball_index)
                        if isinstance(direct, tuple):
                            return direct
                        plan = direct
                    return stage, plan
                # Awaiting -> Preparation: to the stroke's backswing by the hitting stage's start.
                stroke = stroke_for(p_hit)
                t_end = max(t_hit - c.hitting_duration_max, t + 0.5 * c.preparation_duration)
                seg, why, q_early = self._prepare(t, q, qd, qdd, stroke, prediction,
                                                  plan.ball_index + 1, t_end)
                if why:
                    refused = replace(plan, ball_index=plan.ball_index + 1)
                    return Stage.AWAITING, self._refuse(t, refused, t_hit, f"the backswing: {why}",
                                                        stage)
                prepared = replace(plan, segment=seg, t_stage_start=t, hit=None,
                                   ball_index=plan.ball_index + 1,
                                   adapted=(t, prediction, q_early), stroke=stroke.kind)
                if c.direct_when_late and seg.t1 > t_end + c.period:
                    direct = self._direct(t, prepared, prediction, q, qd, qdd,
                                          prepared.ball_index)
                    if isinstance(direct, tuple):
                        return direct
                    prepared = direct
                    if c.rest_cruise:   # no direct stroke either: backswings that cruise
                        seg2, why2, q2 = self._prepare(t, q, qd, qdd, stroke, prediction,
                                                       prepared.ball_index, t_end, cruise=True)
                        if not why2 and seg2.t1 < seg.t1:
                            prepared = replace(prepared, segment=seg2, adapted=(t, prediction, q2))
                return Stage.PREPARATION, prepared
            # The hitting stage starts now.
            ball_index = plan.ball_index + (1 if stage is Stage.AWAITING else 0)
            kind = plan.stroke if stage is Stage.PREPARATION else None
            q_early = plan.adapted[2] if stage is Stage.PREPARATION and plan.adapted else None
            planned = first_acceptable(
                self.planner.candidates(t_hit, p_hit, v_hit, ball_index, q_early, stroke=kind,
                                        near=self._near(q), branches=c.prepare_by_time,
                                        runway=self.runway),
                lambda h: self._hit_check(self._hitting_segment(t, t, q, qd, qdd, h), h))
            if isinstance(planned, Refusal):
                return Stage.AWAITING, self._refuse(t, replace(plan, ball_index=ball_index), t_hit,
                                                    planned.reason, stage)
            seg = self._hitting_segment(t, t, q, qd, qdd, planned)
            return Stage.HITTING, replace(plan, segment=seg, t_stage_start=t, hit=planned,
                                          ball_index=ball_index, last_reason="", direct=False)
        if stage is Stage.HITTING:
            hit = plan.hit
            if t >= plan.segment.t1 - 1e-9:
                q1, qd1, qdd1 = plan.segment.end()
                stroke = STROKES[hit.stroke]
                t0 = plan.segment.t1
                if c.backswing == "hit":
                    seg = self._follow_through(t0, q1, qd1)[0]
                else:
                    finish = stroke.finish
                    if c.adapt_lateral:
                        finish = self._lateral(finish, hit.q_hit[0] - stroke.comfort[0])
                    seg, _ = self._fit_rest(t0, q1, qd1, qdd1, finish, c.finishing_duration)
                return Stage.FINISHING, replace(plan, segment=seg, t_stage_start=t0)
            if (prediction is not None and prediction[0] - t > c.replan_cutoff
                    and moved(prediction, (hit.t_hit, hit.p_WHit, hit.v_WHit), c)
                    and (plan.failed_replan is None
                         or moved(prediction, plan.failed_replan, c))):
                t_hit, p_hit, v_hit = prediction
                # After a failed re-plan the own target alone; beyond miss_tolerance from the plan
                # (and the last such search), every draw and posture: the old plan would miss.
                full = plan.failed_replan is not None and all(
                    np.linalg.norm(p_hit - p0) > c.miss_tolerance
                    for p0 in (hit.p_WHit,) + ((plan.searched,) if plan.searched is not None
                                               else ()))
                planned = first_acceptable(
                    self.planner.candidates(t_hit, p_hit, v_hit, hit.ball_index, hit.q_hit,
                                            stroke=hit.stroke, near=self._near(hit.q_hit),
                                            window=False, target=hit.target,
                                            branches=full and c.prepare_by_time,
                                            runway=self.runway, warm=hit,
                                            attempts=(None if full else c.replan_attempts
                                                      if plan.failed_replan is None else 0)),
                    lambda h: self._hit_check(
                        self._hitting_segment(t, plan.t_stage_start, q, qd, qdd, h,
                                              direct=plan.direct), h))
                if isinstance(planned, Refusal):
                    # Keep the old plan; do not retry until the prediction moves again.
                    return stage, replace(plan, failed_replan=prediction,
                                          searched=p_hit if full else plan.searched,
                                          last_reason=f"re-plan kept the old plan: "
                                                      f"{planned.reason}")
                seg = self._hitting_segment(t, plan.t_stage_start, q, qd, qdd, planned,
                                            direct=plan.direct)
                return stage, replace(plan, segment=seg, hit=planned, replans=plan.replans + 1,
                                      failed_replan=None, searched=None)
            return stage, plan
        # Finishing
        if t >= plan.segment.t1 - 1e-9:
            return Stage.AWAITING, self._to_rest(t, replace(plan, hit=None), "")
        return stage, plan

    def _prepare(self, t: float, q, qd, qdd, stroke, prediction, ball_index: int,
                 t_end: float, cruise: bool = False) -> tuple:
        """(backswing segment, '' or why none is feasible, the hit posture it aims at or None) at
        the first prediction: towards the first strategy draw that plans (adapt_lateral), else the
        stroke's own. prepare_by_time: the first of its postures (HitPlanner.branch_plans) whose
        backswing ends by t_end, the hitting stage's start, and whose hit then passes its checks.
        cruise: backswings may cruise (`_clear_backswing`)."""
        c = self.config
        first, q_early = None, None   # the first draw's backswing (segment, why), fitted once
        if c.adapt_lateral:
            t_hit, p_hit, v_hit = prediction
            early = self.planner.plan(t_hit, p_hit, v_hit, ball_index, stroke=stroke.kind)
            if isinstance(early, PlannedHit):
                q_early = early.q_hit
                first = self._clear_backswing(t, q, qd, qdd, [self._backswing(stroke, early)],
                                              t_end - t, cruise)
                hits = (itertools.chain([early], self.planner.branch_plans(early, self.runway))
                        if c.prepare_by_time else ())
                for hit in hits:
                    seg, why = first if hit is early else self._clear_backswing(
                        t, q, qd, qdd, [self._backswing(stroke, hit)], t_end - t, cruise)
                    if why or seg.t1 > t_end + c.period:
                        continue
                    start = max(seg.t1, t_end)
                    if not self._hit_check(self._hitting_segment(
                            start, start, seg.end()[0], 0.0, 0.0, hit), hit):
                        return seg, "", hit.q_hit
        if first is None or first[1]:
            first = self._clear_backswing(t, q, qd, qdd, [stroke.backswing], t_end - t, cruise)
        return first[0], first[1], q_early

    def _readapt(self, t: float, plan: Plan, prediction, q, qd, qdd) -> Plan:
        """While preparing: the backswing turned about J1 towards the latest prediction's hit
        (StageMachineConfig.readapt_period apart, when the prediction moved by more than
        readapt_position), refitted from the present desired state; the plan unchanged if the new
        backswing cannot be reached within the limits."""
        c = self.config
        if not (c.adapt_lateral and c.readapt_period > 0.0 and plan.adapted is not None):
            return plan
        t_last, last, q_last = plan.adapted
        if t - t_last < c.readapt_period - _EPS or (
                np.max(np.abs(prediction[1] - last[1])) <= c.readapt_position):
            return plan
        t_hit, p_hit, v_hit = prediction
        stroke = stroke_for(p_hit, prefer=plan.stroke)
        early = first_acceptable(self.planner.candidates(
            t_hit, p_hit, v_hit, plan.ball_index, q_last, stroke=stroke.kind,
            attempts=c.readapt_attempts))
        if not isinstance(early, PlannedHit):
            return replace(plan, adapted=(t, prediction, q_last))
        backswing = self._backswing(stroke, early)
        t_end = max(t_hit - c.hitting_duration_max, t + c.period)
        seg, why = self._clear_backswing(t, q, qd, qdd, [backswing], t_end - t)
        if why or (c.prepare_by_time and seg.t1 > max(t_end + c.period, plan.segment.t1)):
            # prepare_by_time: a re-aim never makes a backswing late, nor a late one later.
            return replace(plan, adapted=(t, prediction, q_last))
        return replace(plan, segment=seg, adapted=(t, prediction, early.q_hit), stroke=stroke.kind)

    def _clear_backswing(self, t, q, qd, qdd, backswings, duration, cruise: bool = False
                         ) -> tuple[Segment, str]:
        """The first of `backswings` reached within the limits in `duration` with the arm and the
        blade clear of the table and the blade of the links all the way (the backswing is checked
        before it runs), or (the last tried, why none is). cruise: a quintic late (or failing) is
        fitted with the hitting stage's cruise too (quintic.with_cruise), kept if sooner."""
        seg, why = None, "no backswing"
        for backswing in backswings:
            seg, why = self._fit_rest(t, q, qd, qdd, backswing, duration)
            if cruise and (why or seg.t1 > t + duration + self.config.period):
                alt, no = fit_rest(self.feasibility, t, q, qd, qdd, backswing, duration,
                                   lambda s: self.shapes(s)[-1])
                if not no and (why or alt.t1 < seg.t1):
                    seg, why = alt, no
            why = why or self.clearance.segment_violation(seg)
            if not why:
                return seg, ""
        return seg, why

    def _follow_through(self, t0: float, q1, qd1) -> tuple[Segment, str]:
        """After the hit: planning/rest.follow_through with StageMachineConfig.follow_through."""
        return follow_through(t0, q1, qd1, self.config.follow_through,
                              feasibility=self.feasibility, clearance=self.clearance,
                              period=self.config.period)

    def _can_stop(self, hit: PlannedHit) -> str:
        """'' if the arm can come to rest after the hit inside its limits and clear of the table
        (`_follow_through`), else why."""
        why = self._follow_through(hit.t_hit, hit.q_hit, hit.qd_hit)[1]
        return f"the follow-through: {why}" if why else ""

    def _backswing(self, stroke, early: PlannedHit) -> np.ndarray:
        """The backswing towards a predicted hit (StageMachineConfig.backswing): 'stroke', the
        stroke's fixed backswing turned about J1 by the hit's J1 offset from the stroke's comfort
        posture (the thesis's lateral displacement); 'hit', back from the hit along its joint
        velocity by what a constant acceleration from rest covers in the hitting stage (qd_hit t_hs
        / 2), inside the limits: J1 (2.39 rad/s) is too slow for a fixed posture's offset."""
        if self.config.backswing == "stroke":
            return self._lateral(stroke.backswing, early.q_hit[0] - stroke.comfort[0])
        T = self.config.hitting_duration_max
        return np.clip(early.q_hit - 0.5 * T * early.qd_hit, self.limits.q_lo, self.limits.q_hi)

    def _near(self, q):
        """HitPlanner.candidates' near: where the arm is ('hit' backswings; None with strokes)."""
        return np.asarray(q, dtype=float) if self.config.backswing == "hit" else None

    def _hit_check(self, seg: Segment, hit: PlannedHit) -> str:
        """'' if the hitting segment is within the limits and clear of the table and, with the
        follow-through from the hit ('hit' backswings), the arm can stop after it; else why."""
        why = self._too_fast(seg)
        if why or self.config.backswing != "hit":
            return why
        clash = self.clearance.segment_violation(seg)
        return f"the hitting trajectory: {clash}" if clash else self._can_stop(hit)

    def _direct(self, t: float, plan: Plan, prediction, q, qd, qdd, ball_index: int):
        """(Stage.HITTING, plan) with one quintic from now to the hit if that is within the limits
        (StageMachineConfig.direct_when_late: the backswing cannot be reached before the hitting
        stage would start), else the plan, with plan.failed_direct the prediction searched for.
        It is searched again once the ball is predicted more than miss_tolerance from there (or
        50 ms sooner or later): repeated each frame, failing searches made a serve take 10-12 s."""
        t_hit, p_hit, v_hit = prediction
        f = plan.failed_direct
        if f is not None and abs(t_hit - f[0]) <= _NEW_T_HIT and (
                np.linalg.norm(p_hit - f[1]) <= self.config.miss_tolerance):
            return plan
        q_early = plan.adapted[2] if plan.adapted else None
        planned = first_acceptable(
            self.planner.candidates(t_hit, p_hit, v_hit, ball_index, q_early, stroke=plan.stroke,
                                    near=self._near(q), branches=self.config.prepare_by_time,
                                    runway=self.runway),
            lambda h: self._hit_check(self._hitting_segment(t, t, q, qd, qdd, h, direct=True), h))
        if isinstance(planned, Refusal):
            return replace(plan, failed_direct=prediction)
        seg = self._hitting_segment(t, t, q, qd, qdd, planned, direct=True)
        return Stage.HITTING, replace(plan, segment=seg, t_stage_start=t, hit=planned,
                                      ball_index=ball_index, last_reason="", direct=True)

    def _hitting_segment(self, t: float, t_start: float, q, qd, qdd, hit: PlannedHit,
                         direct: bool = False) -> Segment:
        """The hitting quintic from the desired state at t to the hit: ending at t_start + the
        hitting stage's duration (t_hp clamped, thesis), or at the hit itself when direct. The last
        one is kept: the hit a search accepts is built again from the same objects at once."""
        key = (t, t_start, direct, q, qd, qdd, hit)
        last = self._last_hitting
        if last and last[0][:3] == key[:3] and all(map(operator.is_, last[0][3:], key[3:])):
            return last[1]
        t_end = (hit.t_hit if direct else
                 t_start + self.config.hitting_duration(hit.t_hit - t_start))
        a_f = min_peak_final_acceleration(t_end - t, q, qd, hit.q_hit, hit.qd_hit, a_i=qdd)
        seg = self.shapes(Segment.make(t, t_end, q, qd, qdd, hit.q_hit, hit.qd_hit, a_f))[-1]
        self._last_hitting = (key, seg)
        return seg

    def shapes(self, seg: Segment) -> list:
        """The quintic, and with a cruise if it runs a joint too fast (quintic.speed_shapes)."""
        return speed_shapes(seg, self.feasibility.config.speed_fraction * self.limits.v_max,
                            self.config.cruise_ramp)

    def _lateral(self, q, shift: float) -> np.ndarray:
        """Posture q with the base joint J1 turned by `shift`, kept inside the planner's J1 limits."""
        return np.r_[np.clip(q[0] + shift, self.limits.q_lo[0], self.limits.q_hi[0]), q[1:]]

    def _too_fast(self, seg: Segment) -> str:
        """'' if the hitting quintic stays inside the arm's limits all along (positions, speeds, the
        torques that run it), else why."""
        why = self.feasibility.check(seg)
        return f"the hitting trajectory: {why}" if why else ""

    def _fit_rest(self, t0: float, q, qd, qdd, goal, nominal: float) -> tuple[Segment, str]:
        """planning/rest.fit_rest (to `goal` at rest, no quicker than `nominal`) in the limits."""
        return fit_rest(self.feasibility, t0, q, qd, qdd, goal, nominal)

    def _to_rest(self, t: float, plan: Plan, reason: str) -> Plan:
        """Back to the waiting posture from the desired state at t. If no way there fits the limits
        and the motion under way ends at rest (a backswing), that motion is kept: it was checked
        whole before it ran, and from its end the awaiting stage sets off for the waiting posture
        (a backswing refused with J6 near its limit at speed can stop in no other way)."""
        q, qd, qdd = plan.segment.at(t)
        ends_at_rest = t < plan.segment.t1 and np.allclose(plan.segment.end()[1], 0.0, atol=1e-9)
        seg = self._rest_motion(t, q, qd, qdd, self.rest, self.config.return_duration,
                                fallback=plan.segment if ends_at_rest else None)
        return replace(plan, segment=seg, t_stage_start=t, hit=None,
                       last_reason=reason or plan.last_reason)

    def _rest_motion(self, t0: float, q, qd, qdd, goal, nominal: float, fallback=None):
        """The quickest motion from (q, qd, qdd) at t0 to `goal` at rest within the limits and clear
        of the table (planning/rest.py); `fallback` if none is (None: the direct quintic)."""
        return rest_motion(t0, q, qd, qdd, goal, nominal, feasibility=self.feasibility,
                           clearance=self.clearance, period=self.config.period,
                           fallback=fallback)

    def guard(self, t: float, stage: Stage, plan: Plan) -> tuple[Stage, Plan]:
        """The safety stop (thesis 3.3.1; planning/safety.py) on the plan about to run."""
        return safety_stop(t, stage, plan, config=self.config, clearance=self.clearance,
                           rest=self.rest, rest_motion=self._rest_motion)

    def _refuse(self, t: float, plan: Plan, t_hit: float, reason: str, stage: Stage) -> Plan:
        plan = replace(plan, refused_t_hit=t_hit, refusals=plan.refusals + 1,
                       last_reason=f"refused: {reason}",
                       refused=(plan.refused + ((t, reason),))[-32:])
        if stage is Stage.PREPARATION:
            return self._to_rest(t, plan, plan.last_reason)
        return plan
