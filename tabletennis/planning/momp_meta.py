"""The learned player's meta-parameters delta (thesis Sections 3.2.2 and 3.3.2): where, when and with
which joint state the arm meets the ball, and the augmented state s~ its primitives are mixed for.

Three sources, by `MompConfig.meta_parameters` and `MompConfig.hitting_point`:

  * ANALYTIC, PLANE: the thesis's chapter-2 planner on the virtual hitting plane: the predicted
    crossing (t_hit, p_WHit, v_WHit), the hit for the strategy's target and the comfort-posture IK
    (planner.py). s~ = [p_WHit, v_WHit, t_hit - t] (the time to the hit from the decision at t:
    the demonstrations' is their hitting stroke's duration, primitives/demonstrations.py).
  * ANALYTIC, PATH: the hitting point chosen along the predicted path as the adaptive player chooses
    it (adaptive.py: candidate hitting times, the hit and IK at each, the one whose motion from the
    arm's present state uses the least of the arm's limits). s~ = the ball's predicted position and
    velocity at that time, and the time to it. The arm's WAM motors cap what the fixed plane can return (the thesis's
    player on our limits refuses most balls served wide or fast); the path lets the mixture meet
    the ball where the arm can.
  * CRKR: a draw from Cost-regularised Kernel Regression (crkr.py) on the state s = [p_WHit, v_WHit,
    t_hit - t] of the predicted crossing of the hitting plane, the ball's state "above the net" carried to the
    plane by the (spin-free) flight model, and the time to that crossing: delta = [q_hit (7),
    qd_hit (7), dt (1)], the hit at t_hit + dt; joint positions clipped into their limits, speeds to
    theirs. s~ = s.

Each choice returns the PlannedHit (for the stroke and the evaluation's log) and a `TrialRecord` (what
the learner needs after the trial), or a Refusal saying why the ball is let go.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tabletennis.errors import ConfigError
from tabletennis.planning.adaptive import AdaptiveStageMachine
from tabletennis.planning.config import AdaptiveConfig, StageMachineConfig
from tabletennis.planning.planner import PlannedHit, Refusal, first_acceptable
from tabletennis.planning.strokes import stroke_for
from tabletennis.primitives.momp_config import HittingPoint, MetaParameters, MompConfig


@dataclass(frozen=True, eq=False)
class TrialRecord:
    """One ball's decision: its index, the augmented state s~ (S,), delta = [q_hit, qd_hit, dt]
    (15,) with CrKR's mean and variance (None when analytic), the responsibilities c (L,) (None if
    no mixture was formed: the ball was refused before), whether the stroke ran, and why not."""

    ball_index: int
    augmented: np.ndarray
    delta: np.ndarray
    delta_mean: np.ndarray | None = None
    sigma: float | None = None
    weights: np.ndarray | None = None
    executed: bool = False
    reason: str = ""

    def __deepcopy__(self, memo) -> "TrialRecord":
        return self

    @staticmethod
    def refused(ball_index: int, reason: str) -> "TrialRecord":
        return TrialRecord(ball_index, np.zeros(0), np.zeros(0), reason=reason)


class MetaParameterChooser:
    """The choice of the module docstring for one player (holds the planner and, for PATH, the
    adaptive player's search; no state)."""

    def __init__(self, planner, config: StageMachineConfig, adaptive: AdaptiveConfig,
                 momp: MompConfig, rest=None):
        self.planner, self.momp = planner, momp
        self.limits = planner.limits
        self.search = None
        if self.uses_path:
            # The adaptive player's candidate search, used as a function (never added to a diagram).
            self.search = AdaptiveStageMachine(planner, config, adaptive, rest=rest)

    @property
    def uses_path(self) -> bool:
        """Whether the choice reads the predicted path (else the hitting-plane prediction)."""
        return (self.momp.meta_parameters is MetaParameters.ANALYTIC
                and self.momp.hitting_point is HittingPoint.PATH)

    def first(self, t, arm, prediction, path, ball_index, crkr, seed):
        """The first choice for a ball: (PlannedHit, TrialRecord) or a Refusal. arm: the arm's
        desired (q, qd, qdd) now; prediction: (t_hit, p_WHit, v_WHit) or None; path: a
        PredictedPath or None."""
        if self.uses_path:
            best = self.search.choose(t, *arm, path, ball_index)
            if best.hit is None:
                return Refusal(best.reason)
            return best.hit, self._record(t, best.hit, ball_index)
        t_hit, p, v = prediction
        if self.momp.meta_parameters is MetaParameters.ANALYTIC:
            hit = first_acceptable(self.planner.candidates(t_hit, p, v, ball_index))
            if isinstance(hit, Refusal):
                return hit
            return hit, self._record(t, hit, ball_index)
        return self._draw(t, t_hit, p, v, ball_index, crkr, seed)

    def again(self, t, arm, prediction, path, hit: PlannedHit, trial: TrialRecord):
        """A re-plan of the same ball for a moved prediction: a PlannedHit or a Refusal. CrKR keeps
        its draw and follows the crossing's time; the analytic choices are made again at the
        planned hitting time (PATH: the same target and IK comfort, else the adaptive search near
        that time) or for the new crossing (PLANE), from the present plan."""
        if self.uses_path:
            inside = path.path.t_start <= hit.t_hit <= path.path.t_end
            if inside:
                # The same hitting time, target and IK comfort: one warm-started solve (the
                # mixture, not the adaptive player's quintic, is what runs and is checked).
                p, v = path.path.sample([hit.t_hit])
                planned = self.planner.plan_for(hit.target, hit.t_hit, p[0], v[0], hit.ball_index,
                                                hit.q_hit, comfort=hit.comfort,
                                                weights=hit.weights, warm=hit)
                if isinstance(planned, PlannedHit):
                    return planned
            best = self.search.choose(t, *arm, path, hit.ball_index,
                                      like=hit if inside else None)
            return best.hit if best.hit is not None else Refusal(best.reason)
        t_hit, p, v = prediction
        if self.momp.meta_parameters is MetaParameters.CRKR:
            return PlannedHit(float(t_hit + trial.delta[14]), p.copy(), v.copy(), hit.q_hit,
                              hit.qd_hit, hit.v_WRacket, hit.n_WRacket, hit.v_WOut, hit.target,
                              hit.stroke, hit.ball_index)
        return first_acceptable(self.planner.candidates(t_hit, p, v, hit.ball_index, hit.q_hit))

    def moved(self, prediction, path, hit: PlannedHit, trial: TrialRecord,
              thresholds: StageMachineConfig) -> bool:
        """Whether the prediction of this ball moved beyond the re-planning thresholds."""
        c = thresholds
        if self.uses_path:
            if path is None:
                return False
            if not path.path.t_start <= hit.t_hit <= path.path.t_end:
                return True
            p, v = path.path.sample([hit.t_hit])
            return bool(np.max(np.abs(p[0] - hit.p_WHit)) > c.replan_position
                        or np.max(np.abs(v[0] - hit.v_WHit)) > c.replan_velocity)
        if prediction is None:
            return False
        t_hit, p, v = prediction
        t_ref = hit.t_hit - float(trial.delta[14])   # the crossing the plan was made for
        return bool(abs(t_hit - t_ref) > c.replan_time
                    or np.max(np.abs(p - hit.p_WHit)) > c.replan_position
                    or np.max(np.abs(v - hit.v_WHit)) > c.replan_velocity)

    def _record(self, t: float, hit: PlannedHit, ball_index: int) -> TrialRecord:
        s = np.concatenate([hit.p_WHit, hit.v_WHit, [hit.t_hit - t]])
        return TrialRecord(ball_index, s, np.concatenate([hit.q_hit, hit.qd_hit, [0.0]]))

    def _draw(self, t, t_hit, p, v, ball_index, crkr, seed):
        if crkr is None:
            raise ConfigError("the CRKR meta-parameters need a CrKR policy (set_crkr)")
        s = np.concatenate([p, v, [t_hit - t]])
        rng = np.random.default_rng([int(seed), int(ball_index)])
        delta, mean, var = crkr.sample(s, rng)
        lim = self.limits
        delta = np.concatenate([np.clip(delta[:7], lim.q_lo, lim.q_hi),
                                np.clip(delta[7:14], -lim.v_max, lim.v_max), delta[14:]])
        target = self.planner.strategy.choose(ball_index, 0)
        hit = PlannedHit(float(t_hit + delta[14]), np.array(p, dtype=float),
                         np.array(v, dtype=float), delta[:7].copy(), delta[7:14].copy(),
                         np.zeros(3), np.zeros(3), np.zeros(3), target, stroke_for(p).kind,
                         int(ball_index))
        return hit, TrialRecord(ball_index, s, delta, delta_mean=mean, sigma=var)
