"""The adaptive player's stage machine: it chooses where and when to meet the ball along its predicted
path, and moves towards it from the first prediction on.

The thesis's player meets every ball on one virtual hitting plane, with a backswing and a hitting stage
of fixed timing (stage_machine.py). On the WAM's real limits that fixed geometry and timing cap what it
can return: a serve crossing the plane too high, too low or too far to the side, or too soon for the
arm, is refused although the arm could have met it earlier or later on its path. Koç, Maeda and Peters
("Online optimal trajectory generation for robot table tennis", RAS 2018) let the WAM choose the hitting
time online. This player does so by search:

  * candidate hitting times along the predicted path (perception/path_predictor.py), every
    `AdaptiveConfig.coarse_step` from `min_lead` after now, where the ball has bounced on the robot's
    half and lies in the reachable region (`y_range`, `x_range`, above the table by `z_clearance`,
    below `z_max`);
  * at each: the hit for the strategy's target (HitPlanner: the hitting-point solve and the
    comfort-posture IK, no hitting plane), and the one quintic from the arm's present desired state
    to that hitting state at that time (final acceleration by the thesis's Eq. 5.9, sign corrected);
  * the cost of a candidate is the largest share of a limit its quintic uses (planning/limits.py:
    speed, torque against the motors' envelope, positions; the racket and links kept clear of the
    table); the feasible candidate of least cost is refined at `fine_step` around it;
  * while the ball flies, a new prediction that moved re-plans the same hitting time (and its
    neighbours if that fails), at most once every `replan_share` of the time left to the hit, up
    to `replan_cutoff` before the impact; after the hit the arm follows through and comes to rest,
    time-scaled, then returns to its waiting posture.

Stages: AWAITING until a plan exists, HITTING from then until the planned impact (the approach and the
stroke are one quintic), FINISHING, AWAITING. A ball for which no candidate is feasible is refused with
the best candidate's reason.

Input ports: path (abstract, a PredictedPath or None), arm_state (14). Output ports: as StageMachine's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from pydrake.common.value import AbstractValue

from tabletennis.errors import ConfigError
from tabletennis.planning.config import AdaptiveConfig, StageMachineConfig
from tabletennis.planning.planner import PlannedHit, Refusal, distinct_targets
from tabletennis.planning.stage_machine import Plan, Stage, StageMachine
from tabletennis.quintic import Segment, Segments, thesis_final_acceleration


@dataclass(frozen=True)
class _Choice:
    cost: float
    hit: PlannedHit | None
    segment: Segment | None
    reason: str


def miss_distance(path, hit: PlannedHit) -> float:
    """How far [m] the predicted path passes from the hit's hitting point at its hitting time
    (inf if the path does not reach that time, or there is none)."""
    if path is None or not path.path.t_start <= hit.t_hit <= path.path.t_end:
        return math.inf
    p, _ = path.path.sample([hit.t_hit])
    return float(np.linalg.norm(p[0] - hit.p_WHit))


class AdaptiveStageMachine(StageMachine):
    """The adaptive player's stages (module docstring)."""

    def __init__(self, planner, config: StageMachineConfig, adaptive: AdaptiveConfig, rest=None):
        super().__init__(planner, config, rest=rest)
        if not isinstance(adaptive, AdaptiveConfig):
            raise ConfigError(f"AdaptiveStageMachine needs an AdaptiveConfig, got {adaptive!r}")
        self.adaptive = adaptive
        self.scene = planner.model.scene
        # The IK's weights towards where the arm is: each joint's travel time, 1 / v_max^2.
        self._travel_weights = 1.0 / self.limits.v_max ** 2
        self.path_input = self.DeclareAbstractInputPort("path", AbstractValue.Make(None))

    # Reading the inputs -----------------------------------------------------------------------------
    def _update(self, context, state) -> None:
        t = context.get_time()
        stage, plan = self.stage(context), self.plan(context)
        path = self.path_input.Eval(context) if self.path_input.HasValue(context) else None
        new_stage, new_plan = self.guard(t, *self.step(t, stage, plan, path))
        state.get_mutable_abstract_state(self._stage_index).set_value(new_stage)
        state.get_mutable_abstract_state(self._plan_index).set_value(new_plan)

    # The transition logic ---------------------------------------------------------------------------
    def step(self, t: float, stage: Stage, plan: Plan, path) -> tuple[Stage, Plan]:
        c = self.config
        q, qd, qdd = plan.segment.at(t)
        key = None if path is None else (path.track_id, path.t_estimate)
        if stage is Stage.AWAITING:
            if path is None or key == plan.failed_replan or (
                    path.track_id == plan.refused_t_hit and t < plan.retry_after):
                return stage, plan
            ball_index = plan.ball_index + 1
            retry = path.track_id == plan.refused_t_hit
            best = self.choose(t, q, qd, qdd, path, ball_index, attempts=1 if retry else None)
            if best.hit is None:
                # Tried again for this track (refused_t_hit holds the track here) on a prediction
                # AdaptiveConfig.retry_period later: an early prediction is the least certain.
                plan = self._refuse(t, replace(plan, ball_index=ball_index), path.track_id,
                                    best.reason, stage)
                return Stage.AWAITING, replace(plan, failed_replan=key,
                                               retry_after=t + self.adaptive.retry_period)
            return Stage.HITTING, replace(plan, segment=best.segment, t_stage_start=t,
                                          hit=best.hit, ball_index=ball_index, last_reason="",
                                          failed_replan=key)
        if stage is Stage.HITTING:
            hit = plan.hit
            if t >= plan.segment.t1 - 1e-9:
                q1, qd1, qdd1 = plan.segment.end()
                t0 = plan.segment.t1
                return Stage.FINISHING, replace(plan, segment=self._follow_through(t0, q1, qd1)[0],
                                                t_stage_start=t0)
            inside = (path is not None
                      and path.path.t_start <= hit.t_hit <= path.path.t_end)
            if (path is not None and key != plan.failed_replan and hit.t_hit - t > c.replan_cutoff
                    and t - plan.t_searched >= self.adaptive.replan_share * (hit.t_hit - t) - 1e-9
                    and (not inside or self._moved(path, hit))):
                plan = replace(plan, t_searched=t)
                # The same hitting time while the path still holds it, else a fresh search.
                shape = len(plan.segment.parts) if isinstance(plan.segment, Segments) else None
                best = self.choose(t, q, qd, qdd, path, hit.ball_index,
                                   like=hit if inside else None, shape=shape)
                if (best.hit is None and inside
                        and miss_distance(path, hit) > self.adaptive.miss_tolerance):
                    # Near its old time the ball cannot be met any more, and the old plan would
                    # miss it: search the whole path again.
                    best = self.choose(t, q, qd, qdd, path, hit.ball_index)
                if best.hit is None:
                    return stage, replace(plan, failed_replan=key,
                                          last_reason=f"re-plan kept the old plan: {best.reason}")
                return stage, replace(plan, segment=best.segment, hit=best.hit,
                                      replans=plan.replans + 1, failed_replan=key)
            return stage, plan
        if stage is Stage.FINISHING and t >= plan.segment.t1 - 1e-9:
            return Stage.AWAITING, self._to_rest(t, replace(plan, hit=None), "")
        return stage, plan

    def _moved(self, path, hit: PlannedHit) -> bool:
        """Whether the prediction of the ball at the planned hitting time moved from the plan's by
        more than the re-planning thresholds (StageMachineConfig.replan_position, _velocity)."""
        p, v = path.path.sample([hit.t_hit])
        c = self.config
        return bool(np.max(np.abs(p[0] - hit.p_WHit)) > c.replan_position
                    or np.max(np.abs(v[0] - hit.v_WHit)) > c.replan_velocity)

    # Choosing the hit -------------------------------------------------------------------------------
    def candidate_times(self, t: float, path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Candidate hitting times (N,) with the ball's positions and velocities there (N, 3): after
        its bounce on the robot's half, in the reachable region (AdaptiveConfig)."""
        a = self.adaptive
        fp = path.path
        start = max(t + a.min_lead, fp.t_start)
        if np.isfinite(path.t_bounce):
            start = max(start, path.t_bounce + 1e-3)
        elif not fp.pieces[0][1][0][1] >= self.scene.y_net:
            # No bounce ahead and not yet over the robot's half: it will not bounce there (a
            # ball is played only after its bounce).
            return np.zeros(0), np.zeros((0, 3)), np.zeros((0, 3))
        if start >= fp.t_end:
            return np.zeros(0), np.zeros((0, 3)), np.zeros((0, 3))
        times = np.arange(start, fp.t_end, a.fine_step)
        p, v = fp.sample(times)
        # Over the table (and near its end) the ball's centre must be z_clearance above the top;
        # beyond the end the blade may go lower (z_below_end under the top).
        top = self.scene.table_top_z
        beyond = p[:, 1] > self.scene.y_robot_end + a.end_clearance
        z_lo = np.where(beyond, top - a.z_below_end, top + a.z_clearance)
        ok = ((a.y_range[0] <= p[:, 1]) & (p[:, 1] <= a.y_range[1])
              & (a.x_range[0] <= p[:, 0]) & (p[:, 0] <= a.x_range[1])
              & (p[:, 2] >= z_lo) & (p[:, 2] <= a.z_max) & (v[:, 1] > 0.0))
        return times[ok], p[ok], v[ok]

    def _evaluate(self, t, q, qd, qdd, t_hit, p, v, target, ball_index, q_guess, *,
                  warm=None, like=None, shape=None) -> tuple[list[_Choice], str]:
        """The candidate hits for this time within the arm's limits, least cost first, and the
        reason of the best refused one: the IK pulled towards the stroke's comfort posture and
        towards where the arm is (weighted by each joint's travel time, 1 / v_max^2: the least time
        to the hit), each reached by one quintic or by an approach and a stroke. The table is
        checked later, on the candidates of least cost only (`_first_clear`).

        warm: a nearby plan whose hitting-point solve starts this one's. like: the plan being
        re-planned: only its IK comfort and weights are tried (the hit moves with the prediction,
        not with the arm), from its posture. shape: only motions of that many parts (if given the
        time; else the single quintic)."""
        feasible: list[_Choice] = []
        failed = _Choice(math.inf, None, None, "")
        # (comfort posture, weights, first IK start, number of IK starts)
        if like is not None:
            variants = ((like.comfort, like.weights, like.q_hit, 2),)
        else:
            variants = ((None, None, q_guess, 2), (q, self._travel_weights, q, 1))
        solution = None
        for comfort, weights, guess, starts in variants:
            planned = self.planner.plan_for(target, t_hit, p, v, ball_index, guess,
                                            comfort=comfort, weights=weights, warm=warm,
                                            solution=solution, starts=starts)
            if isinstance(planned, Refusal):
                if not failed.reason:
                    failed = _Choice(math.inf, None, None, planned.reason)
                if planned.solution is None:
                    break   # no return from here for this target, whatever the posture
                solution = planned.solution
                continue
            solution = planned.solution
            motions = self.motions_to(t, q, qd, qdd, planned)
            if shape is not None:
                motions = [m for m in motions if len(m.parts) == shape] or motions[:1]
            for motion in motions:
                ch = self._judge(planned, motion)
                if ch.hit is not None:
                    feasible.append(ch)
                elif ch.cost < failed.cost or not failed.reason:
                    failed = ch
            if feasible and min(c.cost for c in feasible) <= 0.8:
                break   # good enough: spare the second IK
        return sorted(feasible, key=lambda c: c.cost), failed.reason

    def _judge(self, planned: PlannedHit, motion: Segments) -> _Choice:
        """The largest share of a limit the motion's parts use (planning/limits.py), or why one
        exceeds it."""
        cost = 0.0
        names = ("the approach", "the stroke")[-len(motion.parts):]
        for name, seg in zip(names, motion.parts):
            used, why = self.feasibility.usage(seg)
            if used > 1.0:
                return _Choice(used, None, None, f"{name}: {why}")
            cost = max(cost, used)
        return _Choice(cost, planned, motion, "")

    def _first_clear(self, choices: list[_Choice]) -> _Choice:
        """The first of the choices (least cost first) whose motion keeps the arm and the blade
        clear of the table and of each other (planning/clearance.py), and after whose hit the arm
        can stop inside its limits, else why the best is not. The motions to one hit share its
        follow-through: it is checked once (a failing one tries every way to stop, ~45 ms)."""
        reason, stops = "", {}
        for ch in choices:
            names = ("the approach", "the stroke")[-len(ch.segment.parts):]
            clash = next((f"{n}: {w}" for n, w in ((n, self._table_clash(seg)) for n, seg in
                                                   zip(names, ch.segment.parts)) if w), "")
            if not clash:
                if id(ch.hit) not in stops:
                    stops[id(ch.hit)] = self._can_stop(ch.hit)
                clash = stops[id(ch.hit)]
            if not clash:
                return ch
            reason = reason or clash
        return _Choice(math.inf, None, None, reason)

    def motions_to(self, t, q, qd, qdd, hit: PlannedHit) -> list[Segments]:
        """The motions from the present desired state to the hit: one quintic, and (given the time)
        an approach to the stroke's start posture, at rest when the stroke begins, then the stroke
        (AdaptiveConfig.stroke_duration)."""
        a = self.adaptive
        T = hit.t_hit - t
        if T <= 1e-3:
            return []
        a_f = thesis_final_acceleration(duration=T, p_i=q, v_i=qd, p_f=hit.q_hit, v_f=hit.qd_hit)
        single = Segment.make(t, hit.t_hit, q, qd, qdd, hit.q_hit, hit.qd_hit, a_f)
        out = [Segments((p,)) for p in self.shapes(single)]
        for T_s in stroke_durations(hit.q_hit, hit.qd_hit, self.limits.q_lo, self.limits.q_hi,
                                    a.stroke_duration, a.min_stroke):
            t_stroke = hit.t_hit - T_s
            if t_stroke - t < a.min_approach:
                continue
            # The stroke's start: back along the hitting velocity by what a constant acceleration
            # from rest covers in T_s (half of qd T_s), inside the limits.
            q_b = np.clip(hit.q_hit - 0.5 * T_s * hit.qd_hit, self.limits.q_lo, self.limits.q_hi)
            approach = Segment.make(t, t_stroke, q, qd, qdd, q_b, 0.0, 0.0)
            a_f = thesis_final_acceleration(duration=T_s, p_i=q_b, v_i=0.0, p_f=hit.q_hit,
                                            v_f=hit.qd_hit)
            stroke = Segment.make(t_stroke, hit.t_hit, q_b, 0.0, 0.0, hit.q_hit, hit.qd_hit, a_f)
            strokes = self.shapes(stroke)
            out += [Segments((a_, s_)) for a_ in self.shapes(approach) for s_ in strokes]
        return out

    def _table_clash(self, seg: Segment) -> str:
        """'' if the arm and the blade stay clear of the table along the segment
        (planning/clearance.py)."""
        return self.clearance.segment_violation(seg)

    def choose(self, t, q, qd, qdd, path, ball_index, *, like=None, shape=None,
               attempts=None) -> _Choice:
        """The feasible hit of least cost (module docstring). like: the plan being re-planned: only
        its hitting time (in its way (`_evaluate`), then in any) and its neighbours. attempts: at
        most this many of the strategy's draws (AdaptiveConfig.target_attempts if None; a retry of a
        refused ball takes one)."""
        a = self.adaptive
        times, ps, vs = self.candidate_times(t, path)
        if times.size == 0:
            return _Choice(math.inf, None, None,
                           "no point of the predicted path lies in the reachable region after the "
                           "bounce")
        reasons: dict[str, int] = {}
        for target in distinct_targets(self.planner.strategy, ball_index,
                                       attempts or a.target_attempts):

            def tried(k, guess, **kw) -> list[_Choice]:
                choices, why = self._evaluate(t, q, qd, qdd, float(times[k]), ps[k], vs[k],
                                              target, ball_index, guess, **kw)
                if not choices:
                    reasons[why] = reasons.get(why, 0) + 1
                return choices

            if like is not None:
                # Its own hitting time in its own way, then in any way, then its neighbours; a
                # re-plan never searches the whole path (the old plan still runs).
                k0 = int(np.argmin(np.abs(times - like.t_hit)))
                tries = [(k0, dict(like=like, shape=shape)), (k0, {})] + [
                    (k, dict(like=like, shape=shape)) for k in (k0 - 1, k0 + 1, k0 - 2, k0 + 2)
                    if 0 <= k < times.size]
                ch = _Choice(math.inf, None, None, "")
                for k, kw in tries:
                    ch = self._first_clear(tried(k, like.q_hit, warm=like, **kw))
                    if ch.hit is not None:
                        return ch
                    if ch.reason:
                        reasons[ch.reason] = reasons.get(ch.reason, 0) + 1
                return _Choice(math.inf, None, None, _most_common(reasons))
            stride = max(1, int(round(a.coarse_step / a.fine_step)))
            coarse = list(range(0, times.size, stride))
            found: list[tuple[_Choice, int]] = []
            guess, warm = None, None
            for k in coarse:
                choices = tried(k, guess, warm=warm)
                if choices:
                    guess, warm = choices[0].hit.q_hit, choices[0].hit
                    found += [(c, k) for c in choices]
            if not found:
                continue
            best, k_best = min(found, key=lambda ck: ck[0].cost)
            for k in range(max(0, k_best - stride + 1), min(times.size, k_best + stride)):
                if k not in coarse:
                    found += [(c, k) for c in tried(k, best.hit.q_hit, warm=best.hit)]
            ch = self._first_clear(sorted((c for c, _ in found), key=lambda c: c.cost))
            if ch.hit is not None:
                return ch
            reasons[ch.reason] = reasons.get(ch.reason, 0) + 1
        return _Choice(math.inf, None, None, f"no feasible hit along the path ({len(times)} "
                                             f"points; most often: {_most_common(reasons)})")


def stroke_durations(q_hit, qd_hit, q_lo, q_hi, T_s: float, T_min: float) -> list[float]:
    """The stroke's durations to try (s): T_s and, when its start posture (q_hit - 0.5 T_s qd_hit:
    from rest at constant acceleration) would lie beyond a joint's position limit, the longest
    duration that keeps every joint inside, if at least T_min. (With the start clipped to the
    limit, the stroke swings back past it to gather its speed: the hits near a limit and moving
    away from it were all refused.)"""
    qd = np.asarray(qd_hit, dtype=float)
    room = np.where(qd > 0.0, q_hit - q_lo, q_hi - q_hit)
    fast = np.abs(qd) > 1e-9
    T_fit = float(np.min(2.0 * np.maximum(room[fast], 0.0) / np.abs(qd[fast]), initial=np.inf))
    if T_fit >= T_s:
        return [T_s]
    return [T_s] + ([T_fit] if T_fit >= T_min else [])


def _most_common(reasons: dict[str, int]) -> str:
    return max(reasons.items(), key=lambda kv: kv[1])[0] if reasons else "no candidate"
