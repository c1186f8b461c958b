"""MompStageMachine: the learned player's stroke (thesis Chapter 3, Algorithm 2) as a LeafSystem. It
decides the meta-parameters delta and the augmented state of each ball, times the mixture of motor
primitives a DmpSource plays, and checks the mixture's motion against the arm's limits and the
table (and the blade against the links) before it runs, like every other segment.

It is the thesis's stage machine (stage_machine.py) with another stroke: its outputs, its waiting
and returning motions, and its safety stop (`guard`) are StageMachine's. Per ball:

  1. delta (the hitting joint state and time) and s~ (planning/momp_meta.py: the planner's hitting
     point on the plane or along the path, or a CrKR draw); s~ goes to the gating
     (`augmented_state`). Along the path, a ball with no hitting point is tried again
     `AdaptiveConfig.retry_period` later (MompConfig.retry), as the adaptive player does, and so is
     one whose stroke is refused in 2. (MompConfig.retry_stroke).
  2. One update later the gating's responsibilities c are back (`mixture_weights`): the mixture's
     start y_0 and duration T follow (primitives/momp.py). The preparation is the quickest feasible
     quintic to y_0 at rest (clear of the table, at least `MompConfig.min_preparation`); the stroke
     gets the time left, the mixture's T or less (the primitives' temporal scaling, not below the
     thesis's shortest hitting stage; with StrokeDuration.FEASIBLE the longest of a few shorter
     durations whose stroke is allowed, `stroke_durations`); the stroke, the mixture's exact
     motion from y_0 to delta, must stay inside the limits (positions, speeds, the torques that
     run it) and keep its margins from the table, the net and (the blade) the links, and from its
     end the follow-through must reach rest within them too. Otherwise the ball is refused, with
     why.
  3. PREPARATION, then HITTING: `dmp_start` rises at the update t_go, and the source's phase is 1
     from that same update on (Drake runs the stage machine's unrestricted update before the
     source's discrete one); the controller reads the source's output one step late (the plant's
     discrete update and the source's run together), so the source's duration input
     t_hit - t_go - h (h the source's step, the stage machine's period) makes the reference the
     controller gets at t_hit the primitive's end. While hitting,
     `use_dmp` hands the controller the source's reference (control/switch.py); the plan's segment
     is then the same motion, replicated exactly (primitives/momp.py's combined primitive, the
     source's steps and its goal changes), for the safety stop's look-ahead and the follow-through.
     The goal follows a moved prediction (noisy perception) up to `replan_cutoff` before the hit,
     at most once every `MompConfig.replan_interval`; the mixture's weights stay those of the first
     plan. A re-plan that fails keeps the old plan, unless the last `MompConfig.abort_after` did
     with the ball passing farther than `abort_distance` from its hitting point: the stroke is
     stopped (the arm to rest) and the ball tried again (retry_stroke).
  4. At t_hit FINISHING: the follow-through from the stroke's end (MompConfig.follow_through, as the
     adaptive player's), `dmp_reset`, then AWAITING back at rest.

Input ports: StageMachine's (valid, t_hit, p_WHit, v_WHit, arm_state); path (abstract, a
    PredictedPath or None); mixture_weights (L).
Output ports: StageMachine's (desired_state, desired_acceleration, stage, planned_hit, refusals);
    augmented_state (S = 7); dmp_goal_position (7), dmp_goal_velocity (7), dmp_duration (1),
    dmp_start (1), dmp_reset (1), dmp_start_position (7) (to the DmpSource); use_dmp (1) (to the
    switch); trial (abstract: the last ball's `TrialRecord`); trials (abstract: a tuple of the
    ball's records, for the learner: the mixtures of its earlier attempts along the path, refused
    (retry_stroke) or run and missed, then `trial`).
Parameters: first_ball_index (StageMachine's); exploration_seed (numeric: CrKR's draws use [seed,
    ball index]); the CrKR policy (abstract, None unless CRKR).
State (abstract): the Stage, and the `MompPlan`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector

from tabletennis.errors import ConfigError
from tabletennis.planning.adaptive import miss_distance
from tabletennis.planning.config import AdaptiveConfig, StageMachineConfig
from tabletennis.planning.momp_meta import MetaParameterChooser, TrialRecord
from tabletennis.planning.planner import PlannedHit, Refusal
from tabletennis.planning.rest import follow_through
from tabletennis.planning.stage_machine import Plan, Stage, StageMachine
from tabletennis.primitives.integration import change_goal, initial_state, rollout
from tabletennis.primitives.momp import MovementLibrary, SampledMotion
from tabletennis.primitives.momp_config import MompConfig, StartPosture, StrokeDuration
from tabletennis.quintic import Segment

_EPS = 1e-9


@dataclass(frozen=True)
class MompPlan(Plan):
    """StageMachine's Plan and the stroke's own (abstract state 1)."""

    refused_track: int = -1            # the last refused ball's track (path), or -1
    pending: bool = False              # delta chosen, waiting for the gating's weights
    augmented: np.ndarray | None = None
    t_go: float = math.inf             # the update at which dmp_start rises (the stroke starts)
    y0: np.ndarray | None = None       # the mixture's start posture
    dmp_duration: float = 1.0
    go: bool = False
    reset: bool = False
    anchor: tuple | None = None        # (t of its update, DmpState, model) of the running motion
    considered: tuple | None = None    # the last prediction a re-plan looked at
    t_replanned: float = -math.inf     # when the last re-plan was tried (MompConfig.replan_interval)
    trial: TrialRecord | None = None
    attempts: tuple = ()               # the ball's earlier mixtures (TrialRecords), see `trials`
    track: int = -1                    # the track of the ball they belong to (path), or -1
    doomed: int = 0                    # failed re-plans in a row that would miss (abort_after)


def _trials(plan: MompPlan) -> tuple:
    """The ball's records, its earlier attempts' then the last (the `trials` output)."""
    return plan.attempts + ((plan.trial,) if plan.trial is not None else ())


@dataclass(frozen=True, eq=False)
class Inputs:
    """One update's inputs: the hitting-plane prediction (t_hit, p_WHit, v_WHit) or None, the
    predicted path or None, the gating's weights (L,) (read while a mixture is pending, else None)."""

    prediction: tuple | None
    path: object
    weights: np.ndarray | None


def stroke_durations(T: float, shortest: float, momp: MompConfig) -> tuple[float, ...]:
    """The stroke's durations to try, longest first: T (the mixture's, or the time left) alone
    (StrokeDuration.MIXTURE), or T, r T, r^2 T, ... above `shortest`, then `shortest` (FEASIBLE,
    r = duration_ratio). The mixture's moving target (Eq. 3.8's quintic) from rest to a goal
    g_f at a velocity g-dot_f over T swings back by about 0.2 g-dot_f T - 0.79 (g_f - y_0) below
    y_0 (near 2/3 of T; exact for a small span), and the stroke with it: a wrist joint meeting
    the ball at 8 rad/s over a demonstrated 1.1 s passes its limit; a shorter stroke swings back
    less and runs faster."""
    if momp.duration is StrokeDuration.MIXTURE or T <= shortest + _EPS:
        return (T,)
    out = [T]
    while out[-1] * momp.duration_ratio > shortest + _EPS:
        out.append(out[-1] * momp.duration_ratio)
    return (*out, shortest)


class MompStageMachine(StageMachine):
    """The learned player's stages (module docstring)."""

    def __init__(self, planner, library: MovementLibrary, config: StageMachineConfig,
                 momp: MompConfig, adaptive: AdaptiveConfig | None = None, rest=None):
        super().__init__(planner, config, rest=rest)
        if not isinstance(momp, MompConfig):
            raise ConfigError(f"MompStageMachine needs a MompConfig, got {momp!r}")
        if not isinstance(library, MovementLibrary) or library.n_dofs != 7:
            raise ConfigError(f"MompStageMachine needs a MovementLibrary of 7-joint primitives, "
                              f"got {library!r}")
        if abs(momp.dmp_time_step - config.period) > 1e-12:
            raise ConfigError(f"MompConfig.dmp_time_step ({momp.dmp_time_step} s) must equal the "
                              f"stage machine's period ({config.period} s)")
        self.momp, self.library, self.h = momp, library, momp.dmp_time_step
        self.adaptive = adaptive or AdaptiveConfig()
        self.chooser = MetaParameterChooser(planner, config, self.adaptive, momp,
                                            rest=self.rest)
        L, S = library.size, library.states.shape[1]
        self._default_augmented = library.states.mean(axis=0)
        self.mixture_weights_input = self.DeclareVectorInputPort("mixture_weights", L)
        self.path_input = self.DeclareAbstractInputPort("path", AbstractValue.Make(None))
        plan_only = {self.abstract_state_ticket(self._plan_index)}
        outputs = {
            "augmented_state": (S, lambda p, st: p.augmented if p.augmented is not None
                                else self._default_augmented),
            "dmp_goal_position": (7, lambda p, st: p.hit.q_hit if p.hit else self.rest),
            "dmp_goal_velocity": (7, lambda p, st: p.hit.qd_hit if p.hit else np.zeros(7)),
            "dmp_duration": (1, lambda p, st: [p.dmp_duration]),
            "dmp_start": (1, lambda p, st: [1.0 if p.go else 0.0]),
            "dmp_reset": (1, lambda p, st: [1.0 if p.reset else 0.0]),
            "dmp_start_position": (7, lambda p, st: p.y0 if p.y0 is not None else self.rest),
            "use_dmp": (1, lambda p, st: [1.0 if st is Stage.HITTING and p.go else 0.0])}
        for name, (size, f) in outputs.items():
            port = self.DeclareVectorOutputPort(
                name, size, lambda c, o, f=f: o.SetFromVector(f(self.plan(c), self.stage(c))),
                prerequisites_of_calc=plan_only | {self.abstract_state_ticket(self._stage_index)})
            setattr(self, f"{name}_output", port)
        self.trial_output = self.DeclareAbstractOutputPort(
            "trial", lambda: AbstractValue.Make(None),
            lambda c, o: o.set_value(self.plan(c).trial), prerequisites_of_calc=plan_only)
        self.trials_output = self.DeclareAbstractOutputPort(
            "trials", lambda: AbstractValue.Make(()),
            lambda c, o: o.set_value(_trials(self.plan(c))),
            prerequisites_of_calc=plan_only)
        self._seed_index = self.DeclareNumericParameter(BasicVector([0.0]))
        self._crkr_index = self.DeclareAbstractParameter(AbstractValue.Make(None))

    # Parameters ----------------------------------------------------------------------------------
    def set_exploration_seed(self, context, seed: int) -> None:
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not (
                0 <= seed < 2**53):
            raise ConfigError(f"exploration seed must be an integer in [0, 2^53), got {seed!r}")
        context.get_mutable_numeric_parameter(self._seed_index).SetAtIndex(0, float(seed))

    def set_crkr(self, context, policy) -> None:
        """Sets the CrKR policy (crkr.Crkr) the CRKR meta-parameters are drawn from."""
        context.get_mutable_abstract_parameter(self._crkr_index).set_value(policy)

    # Updates -------------------------------------------------------------------------------------
    def _initialize(self, context, state) -> None:
        super()._initialize(context, state)
        plan = state.get_abstract_state(self._plan_index).get_value()
        state.get_mutable_abstract_state(self._plan_index).set_value(
            MompPlan(plan.segment, t_stage_start=plan.t_stage_start, ball_index=plan.ball_index))

    def _update(self, context, state) -> None:
        t = context.get_time()
        prediction = None
        if self.valid_input.HasValue(context) and self.valid_input.Eval(context)[0] > 0.5:
            prediction = (float(self.t_hit_input.Eval(context)[0]),
                          np.array(self.p_WHit_input.Eval(context)),
                          np.array(self.v_WHit_input.Eval(context)))
        path = self.path_input.Eval(context) if self.path_input.HasValue(context) else None
        stage, plan = self.stage(context), self.plan(context)
        weights = (np.array(self.mixture_weights_input.Eval(context))
                   if stage is Stage.AWAITING and plan.pending else None)   # read when used
        seed = int(context.get_numeric_parameter(self._seed_index).GetAtIndex(0))
        crkr = context.get_abstract_parameter(self._crkr_index).get_value()
        stage, plan = self.guard(t, *self.step(t, stage, plan, Inputs(prediction, path, weights),
                                               crkr=crkr, seed=seed))
        if plan.go and stage is not Stage.HITTING:   # a safety stop ended the stroke
            plan = replace(plan, go=False, reset=True, anchor=None)
        state.get_mutable_abstract_state(self._stage_index).set_value(stage)
        state.get_mutable_abstract_state(self._plan_index).set_value(plan)

    # The transition logic (no Drake in here) -----------------------------------------------------
    def step(self, t, stage, plan: MompPlan, inputs: Inputs, *, crkr=None, seed=0):
        """One update (module docstring): (stage, plan) at time t given the `Inputs`."""
        c = self.config
        if stage is Stage.AWAITING:
            if plan.pending:
                return self._start_preparation(t, plan, inputs)
            if not self._fresh(t, plan, inputs):
                return stage, replace(plan, reset=False)
            track = inputs.path.track_id if self.chooser.uses_path else -1
            earlier = ()
            if track == plan.track and track >= 0 and plan.trial is not None:   # the same ball
                formed = plan.trial.weights is not None
                earlier = plan.attempts + ((plan.trial,) if formed else ())
            plan = replace(plan, ball_index=plan.ball_index + 1, reset=False, attempts=earlier,
                           track=track)
            if not self.chooser.uses_path:
                t_hp = inputs.prediction[0] - t
                if t_hp < c.hitting_duration_min - _EPS:
                    return stage, self._refuse_ball(
                        t, plan, inputs, f"t_hp {t_hp:.3f} s < {c.hitting_duration_min} s")
            chosen = self.chooser.first(t, plan.segment.at(t), inputs.prediction, inputs.path,
                                        plan.ball_index, crkr, seed)
            if isinstance(chosen, Refusal):
                return stage, self._refuse_ball(t, plan, inputs, chosen.reason,
                                                retry=self.momp.retry)
            hit, trial = chosen
            return stage, replace(plan, pending=True, hit=hit, augmented=trial.augmented,
                                  trial=trial, replans=0, failed_replan=None, considered=None,
                                  doomed=0,
                                  last_reason="")
        if stage is Stage.PREPARATION:
            if t >= plan.t_go - _EPS:
                return Stage.HITTING, self._start_stroke(t, plan)
            return self._replanned(t, stage, plan, inputs)
        if stage is Stage.HITTING:
            if t >= plan.hit.t_hit - _EPS:
                q1, qd1, _ = plan.segment.at(t)
                return Stage.FINISHING, replace(plan, segment=self._follow_through(t, q1, qd1)[0],
                                                t_stage_start=t, go=False, reset=True,
                                                anchor=None)
            return self._replanned(t, stage, plan, inputs)
        if t >= plan.segment.t1 - _EPS:   # FINISHING done
            rested = self._to_rest(t, replace(plan, hit=None, reset=False), "")
            return Stage.AWAITING, replace(rested, y0=None, augmented=None, t_go=math.inf)
        return stage, replace(plan, reset=False)

    def _fresh(self, t, plan: MompPlan, inputs: Inputs) -> bool:
        """Whether the inputs show a ball not refused yet, or one to try again (MompConfig.retry)."""
        if self.chooser.uses_path:
            return inputs.path is not None and (inputs.path.track_id != plan.refused_track
                                                or t >= plan.retry_after - _EPS)
        return (inputs.prediction is not None
                and abs(inputs.prediction[0] - plan.refused_t_hit) > 0.05)

    # The mixture's stroke --------------------------------------------------------------------
    def _plan_stroke(self, t, q, qd, qdd, hit: PlannedHit, weights):
        """(prep segment, y0, T, t_go, '') or (.., reason): the quickest feasible preparation to the
        mixture's start y0, then the stroke in the time left (module docstring, 2.)."""
        lib, h, c = self.library, self.h, self.config
        relative = self.momp.start is StartPosture.RELATIVE
        y0 = np.clip(lib.start(weights, hit.q_hit, relative=relative), self.limits.q_lo,
                     self.limits.q_hi)
        prep, why = self._fit_rest(t, q, qd, qdd, y0, self.momp.min_preparation)
        why = why or self.clearance.segment_violation(prep)
        if why:
            return prep, y0, 0.0, math.inf, f"the preparation: {why}"
        T = min(lib.duration(weights), hit.t_hit - prep.t1)
        if T < c.hitting_duration_min - _EPS:
            return prep, y0, T, hit.t_hit - T, (
                f"too late for the mixture's stroke: the preparation needs {prep.t1 - t:.3f} s "
                f"within the limits, {hit.t_hit - t:.3f} s are left to the hit")
        first, tried = "", stroke_durations(T, c.hitting_duration_min, self.momp)
        for T in tried:
            _, why = self._stroke(weights, y0, hit, hit.t_hit - T, T - h)
            if not why:
                return prep, y0, T, hit.t_hit - T, ""
            first = first or why
        if len(tried) > 1:   # the shortest can fail for another reason (a torque, a speed)
            first += (f"; so do {len(tried) - 1} shorter strokes, down to {tried[-1]:.3f} s "
                      f"({why.removeprefix('the ')})")
        return prep, y0, T, hit.t_hit - T, first

    def _stroke(self, weights, y0, hit: PlannedHit, t_s: float, duration: float, anchor=None,
                check: bool = True):
        """The stroke's motion as the controller will get it and '' or why it is not allowed.
        From rest at y0 at the update t_s over `duration` (the source's input), or from anchor =
        (t_a, DmpState): the source's state after its update t_a. Sample k of the motion is the
        source's state k steps after its anchor, which the controller gets at t_a + (k + 1) h.
        check=False: the motion alone (a stroke planned and checked already)."""
        h, lib = self.h, self.library
        model = lib.combined(weights, y0, hit.q_hit)
        if anchor is None:
            rest = np.zeros(7)
            state = initial_state(model, start_position=y0, start_velocity=rest,
                                  start_acceleration=rest, goal_position=hit.q_hit,
                                  goal_velocity=hit.qd_hit, duration=duration)
            t_a = t_s
        else:
            t_a, state = anchor[0], anchor[1]
        n = max(1, math.ceil((hit.t_hit - t_a - h) / h - 1e-9))
        run = rollout(model, state, t_end=n * h, dt=h)
        motion = SampledMotion(t_a + h, run, anchor=(t_a, state, model))
        if not check:   # the stroke as planned and checked (_start_stroke)
            return motion, ""
        why = self.feasibility.check(motion)
        why = why or self.clearance.segment_violation(motion)
        if why:
            return motion, f"the mixture's stroke: {why}"
        t_f = math.ceil((hit.t_hit - _EPS) / h) * h   # the update that starts FINISHING
        why = self._follow_through(t_f, *motion.at(t_f)[:2])[1]
        return motion, (f"the follow-through: {why}" if why else "")

    def _start_preparation(self, t, plan: MompPlan, inputs: Inputs):
        q, qd, qdd = plan.segment.at(t)
        weights = self.library.weights(inputs.weights)
        trial = replace(plan.trial, weights=weights)
        prep, y0, T, t_go, why = self._plan_stroke(t, q, qd, qdd, plan.hit, weights)
        if why:
            plan = replace(plan, pending=False, trial=replace(trial, reason=why))
            return Stage.AWAITING, self._refuse_ball(t, plan, inputs, why, to_rest=True,
                                                     retry=self.momp.retry_stroke)
        return Stage.PREPARATION, replace(plan, pending=False, segment=prep, t_stage_start=t,
                                          y0=y0, t_go=t_go, dmp_duration=T - self.h,
                                          trial=replace(trial, executed=True))

    def _start_stroke(self, t, plan: MompPlan) -> MompPlan:
        """HITTING from the update t (t_go on the update grid): the stroke's exact motion."""
        duration = plan.hit.t_hit - t - self.h
        motion, _ = self._stroke(plan.trial.weights, plan.y0, plan.hit, t, duration, check=False)
        return replace(plan, go=True, t_stage_start=t, t_go=t, dmp_duration=duration,
                       segment=motion, anchor=motion.anchor)

    def _replanned(self, t, stage, plan: MompPlan, inputs: Inputs):
        """(stage, plan) after `_replan`; a stroke whose last MompConfig.abort_after re-plans
        failed with its ball passing farther than abort_distance from its hitting point is
        stopped and its ball tried again (with retry_stroke, along the path)."""
        new = self._replan(t, plan, inputs)
        m = self.momp
        if (new.failed_replan is None or new.t_replanned != t or not m.retry_stroke
                or m.abort_distance <= 0.0 or not self.chooser.uses_path):
            return stage, new
        miss = miss_distance(inputs.path, new.hit)
        new = replace(new, doomed=new.doomed + 1 if miss > m.abort_distance else 0)
        if new.doomed < m.abort_after:
            return stage, new
        failed = new.last_reason.removeprefix("re-plan kept the old plan: ")
        why = f"the stroke would pass {miss:.2f} m from the ball, and its re-plan: {failed}"
        new = replace(new, trial=replace(new.trial, reason=why))
        return Stage.AWAITING, self._refuse_ball(t, new, inputs, why, to_rest=True, retry=True)

    def _replan(self, t, plan: MompPlan, inputs: Inputs) -> MompPlan:
        """A new goal (and duration) when the prediction moved (module docstring, 3.)."""
        c, hit = self.config, plan.hit
        key = self._key(inputs)
        if (key is None or key == plan.considered or hit.t_hit - t <= c.replan_cutoff
                or t < plan.t_replanned + self.momp.replan_interval - _EPS):
            return plan
        plan = replace(plan, considered=key)   # each prediction is considered once
        if not self.chooser.moved(inputs.prediction, inputs.path, hit, plan.trial, c):
            return plan
        new = self.chooser.again(t, plan.segment.at(t), inputs.prediction, inputs.path, hit,
                                 plan.trial)
        plan = replace(plan, t_replanned=t)
        if isinstance(new, Refusal):
            return replace(plan, failed_replan=key,
                           last_reason=f"re-plan kept the old plan: {new.reason}")
        w = plan.trial.weights
        if plan.go:
            # The source sees the new goal at this very update, from its state after the last one.
            t_a, state, model = plan.anchor
            k = int(round((t - self.h - t_a) / self.h))
            run = rollout(model, state, t_end=k * self.h, dt=self.h) if k > 0 else None
            if run is not None:
                state = state.replace(phase=float(run.phase[-1]), position=run.position[-1],
                                      velocity=run.velocity[-1],
                                      acceleration=run.acceleration[-1])
            duration = new.t_hit - plan.t_go - self.h
            changed = change_goal(self.library.combined(w, plan.y0, new.q_hit), state,
                                  goal_position=new.q_hit, goal_velocity=new.qd_hit,
                                  duration=duration)
            motion, why = self._stroke(w, plan.y0, new, plan.t_go, duration,
                                       anchor=(t - self.h, changed))
            if why:
                return replace(plan, failed_replan=key,
                               last_reason=f"re-plan kept the old plan: {why}")
            return replace(plan, hit=new, dmp_duration=duration, segment=motion,
                           anchor=motion.anchor, replans=plan.replans + 1, failed_replan=None,
                           doomed=0)
        q, qd, qdd = plan.segment.at(t)
        prep, y0, T, t_go, why = self._plan_stroke(t, q, qd, qdd, new, w)
        if why:
            return replace(plan, failed_replan=key,
                           last_reason=f"re-plan kept the old plan: {why}")
        return replace(plan, hit=new, segment=prep, y0=y0, t_go=t_go, dmp_duration=T - self.h,
                       replans=plan.replans + 1, failed_replan=None, doomed=0)

    def _key(self, inputs: Inputs):
        """What identifies one prediction (each is considered for a re-plan once)."""
        if self.chooser.uses_path:
            return None if inputs.path is None else (inputs.path.track_id,
                                                     inputs.path.t_estimate)
        if inputs.prediction is None:
            return None
        t_hit, p, v = inputs.prediction
        return (t_hit, *p, *v)

    def _follow_through(self, t0: float, q1, qd1) -> tuple[Segment, str]:
        """After the hit: planning/rest.follow_through with MompConfig.follow_through. Every stroke
        is checked to have one from its own end state (`_stroke`), not only from the planner's
        hitting state: a re-planned goal or the mixture's end can differ from the state the
        hitting-point search checked (serves 462 and 531 of the chapter-2 run, whose
        follow-throughs had no feasible way to rest and pressed the forearm into the table)."""
        return follow_through(t0, q1, qd1, self.momp.follow_through,
                              feasibility=self.feasibility, clearance=self.clearance,
                              period=self.config.period)

    def _refuse_ball(self, t, plan: MompPlan, inputs: Inputs, reason: str,
                     to_rest: bool = False, retry: bool = False) -> MompPlan:
        """The ball let go (its crossing time or its track is kept); not tried again unless
        `retry` (MompConfig.retry for no hitting point, retry_stroke for a refused stroke; along
        the path only)."""
        t_hit = (inputs.prediction[0] if inputs.prediction is not None
                 else plan.hit.t_hit if plan.hit is not None else plan.refused_t_hit)
        track = inputs.path.track_id if inputs.path is not None else plan.refused_track
        again = t + self.adaptive.retry_period if retry else math.inf
        plan = replace(plan, refused_t_hit=t_hit, refused_track=track, retry_after=again,
                       refusals=plan.refusals + 1, pending=False, last_reason=f"refused: {reason}",
                       refused=(plan.refused + ((t, reason),))[-32:])
        if plan.trial is None or plan.trial.ball_index != plan.ball_index:
            plan = replace(plan, trial=TrialRecord.refused(plan.ball_index, reason))
        if to_rest:
            plan = self._to_rest(t, plan, plan.last_reason)
        return replace(plan, hit=None, augmented=None, y0=None)
