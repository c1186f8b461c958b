"""The planner's configuration: one typed config for the biomimetic player's planning (thesis 2.3).

    PlannerConfig
      plane      HittingPlaneConfig   the virtual hitting plane (frames.py)
      hit        HitConfig            the hitting-point solver (hitting_point.py)
      ik         IKConfig             the comfort-posture IK (ik.py)
      clearance  ClearanceConfig      how far above the table the arm and blade stay (clearance.py)
      strategy   StrategyConfig       where returns are aimed (strategy.py)
      stages     StageMachineConfig   the four stages' timing and re-planning (stage_machine.py)
      adaptive   AdaptiveConfig       where the adaptive player may meet the ball (adaptive.py)
      target_attempts                 strategy draws tried for one ball before it is refused
"""

from __future__ import annotations

from dataclasses import dataclass, field

from tabletennis.config import require_integer, require_nonnegative, require_positive
from tabletennis.errors import ConfigError
from tabletennis.frames import HittingPlaneConfig
from tabletennis.planning.clearance import ClearanceConfig
from tabletennis.planning.hitting_point import HitConfig
from tabletennis.planning.ik import IKConfig
from tabletennis.planning.limits import FeasibilityConfig
from tabletennis.planning.strategy import StrategyConfig


@dataclass(frozen=True)
class StageMachineConfig:
    """Timing of the stages [s] (thesis 2.3.5) and re-planning thresholds.

    period: update period, the world's 2 ms plant step.
    preparation_duration: the backswing's time before the hitting stage: t_as of thesis Algorithm 1
        (section 2.3.5), which leaves the awaiting for the preparation stage once the time to hit
        t_hp <= t_as + t_hs (section 2.3.5 names t_as with the stage durations t_as, t_ps, t_hs,
        t_fs; Algorithm 1 uses it as this lead of the preparation stage).
    hitting_duration_min / _max: the hitting stage lasts t_hp clamped to these (250 / 350 ms, thesis).
    finishing_duration, return_duration: finish posture after the hit, back to rest after that.
    replan_cutoff: no re-planning closer than this to the predicted impact (100 ms, thesis 2.3.1).
    replan_position / replan_time / replan_velocity: a prediction that moved by more than these
        (m, s, m/s) counts as changed: 5 mm, 5 ms, 0.05 m/s (biomimetic, 200 serves of seed 0: the
        same outcomes as with 2 mm, 2 ms, 0.02 m/s, returns 4.7 cm from their targets against
        4.5 cm, 10 % less wall time: the re-plans at nearly every 60 Hz frame were half of it).
    replan_attempts: the strategy draws a re-plan tries after the stroke's own target; after a
        re-plan failed, the next ones (one a 60 Hz frame) try the own target only (serve 130 of
        a biomimetic run: 60 re-plans of 4 failing hit solves each took 4.7 s of wall time).
    miss_tolerance: a re-plan after a failed one tries every draw and IK branch, not the own
        target alone, when the ball is predicted more than this [m] from the stroke's planned
        hitting point (and from where such a search last failed): the old plan would miss it; the
        blade's sweet spot is a few cm.
    adapt_lateral: turn the stroke's backswing and finish about the base joint J1 by as much as the
        predicted hit's J1 differs from the comfort posture's (the thesis's preparation stage: "the
        amplitude of the lateral displacements ... depends on the ball's flight direction", section
        2.2.4). The WAM's J1 turns at most 2.39 rad/s, too slow to cover a fixed backswing's offset
        from a hit at the edge of the stroke's region in the 0.25-0.35 s hitting stage.
    prepare_early: leave the awaiting stage at the first prediction of a hit, so that the
        backswing, time-scaled to what the arm can do, has as long as the ball allows (the WAM needs
        1.2 s to turn from READY to the forehand's backswing at J1's speed limit); False keeps the
        thesis's rule, at t_hp <= preparation_duration + hitting_duration_max.
    waiting: the waiting posture the arm rests at between balls ('central' or 'ready':
        strokes.WAITING_POSTURES).
    backswing: 'hit' (the backswing from the predicted hit's posture and joint velocity, re-aimed
        while preparing) or 'stroke' (the thesis's fixed backswing of each stroke, turned about J1:
        stage_machine.StageMachine._backswing).
    direct_when_late: when the backswing cannot be reached before the hitting stage would start,
        hit with one quintic from where the arm is, if that is within the limits ('hit' backswings).
    follow_through: after the hit the arm's motion goes on for this long [s] at its hitting
        velocity, decelerated to rest and time-scaled ('hit' backswings and the adaptive player;
        the thesis's strokes go to their fixed finishing postures).
    prepare_by_time: the preparation aims its backswing at the first of the hit's postures (the
        arm's IK branches from every stroke's comfort posture: HitPlanner.branch_plans) whose
        backswing is reached by the hitting stage's start and from which the hit passes the
        hitting stage's checks, else at the first draw's as without; a re-aim never makes a
        backswing late, nor a late one later; the hitting stage's and the direct hit's searches
        try those postures too. False: the stroke's own posture only (the thesis's).
    runway_from_hitting_stage: a hit whose trajectory fails is also planned with the IK leaving
        each joint the room the hitting stage's run-up from a backswing at rest needs
        (IKConfig.runway_time raised to hitting_duration_max: HitPlanner.runway_plan), tried
        after the other postures. False: IKConfig.runway_time only.
    prediction_dropout: the preparation stage goes on through a gap in the predictions this long
        (the predictor withholds a frame now and then) before it returns to rest.
    readapt_period, readapt_position: while preparing, the backswing is turned towards the latest
        prediction's hit again at most this often [s], when the predicted hitting point moved by
        more than this [m] (0 period: only at the first prediction, the thesis's preparation).
    readapt_attempts: the strategy draws a re-aim tries (the hitting stage's own plan, made when
        it starts, tries them all). A re-aim that fails keeps the backswing; for a ball out of
        reach each failing draw spent up to five cold IK solves, and re-aims on the filter's
        moving prediction every 50 ms made one refused serve plan for 4 s (biomimetic serve 17).
    cruise_ramp: a hitting quintic (the biomimetic hitting stage, the adaptive approach and
        stroke) that runs a joint past its speed limit gets, for that joint, a ramp over this
        share of the span at either end and a cruise between (quintic.with_cruise: its peak speed
        1.33x the joint's mean against the quintic's 1.875x, for 1.4x the peak acceleration); the
        biomimetic hitting stage runs it, the adaptive search tries both shapes.
        The WAM's J1 (2.39 rad/s) bound most refusals of both players; with 0.25, of the first 200
        serves of seed 0 the adaptive player hit 190 against 181 with quintics only. 0: the
        thesis's quintics only.
    rest_cruise: when the backswing's quintic ends after the hitting stage would start (or fails)
        and no direct stroke fits either, the preparation is planned again with backswings fitted
        with the hitting stage's cruise (cruise_ramp) where a quintic runs a joint too fast: from
        rest to rest a joint then peaks at 1.33x its mean speed, not 1.875x (a far-left ball's
        backswing, J1 1.0 rad from the waiting posture, took 0.99 s as a quintic, 0.54 s so).
        Fitting every backswing so lost as many hits as it won: the postures chosen changed, and a
        late quintic's direct stroke had been the better answer. False: the thesis's quintics.
    feasibility: what every segment is checked against before it runs (planning/limits.py).
    safety_margin, safety_lookahead: the safety stop (thesis 3.3.1): when the desired posture
        safety_lookahead [s] ahead would bring the arm's shapes closer than safety_margin [m] to
        the table, or the next one put a joint beyond the model's position
        limits, the machine stops the arm, lifts the blade and returns to rest. The lookahead
        leaves the stop time to brake (every plan is checked beforehand; this is the backstop).
        The table is checked every safety_period [s], the joint limits every update.
    """

    period: float = 0.002
    preparation_duration: float = 0.35
    hitting_duration_min: float = 0.25
    hitting_duration_max: float = 0.35
    finishing_duration: float = 0.35
    return_duration: float = 0.6
    replan_cutoff: float = 0.1
    replan_position: float = 0.005
    replan_time: float = 0.005
    replan_velocity: float = 0.05
    replan_attempts: int = 3
    miss_tolerance: float = 0.03
    adapt_lateral: bool = True
    prepare_early: bool = True
    waiting: str = "central"
    backswing: str = "hit"
    direct_when_late: bool = True
    follow_through: float = 0.12
    cruise_ramp: float = 0.25
    rest_cruise: bool = True
    prepare_by_time: bool = True
    runway_from_hitting_stage: bool = True
    prediction_dropout: float = 0.1
    readapt_period: float = 0.05
    readapt_position: float = 0.02
    readapt_attempts: int = 1
    feasibility: FeasibilityConfig = field(default_factory=FeasibilityConfig)
    safety_margin: float = 0.005
    safety_lookahead: float = 0.03
    safety_period: float = 0.01

    def __post_init__(self) -> None:
        require_nonnegative("StageMachineConfig", safety_margin=self.safety_margin,
                            safety_lookahead=self.safety_lookahead,
                            prediction_dropout=self.prediction_dropout,
                            readapt_period=self.readapt_period,
                            readapt_position=self.readapt_position,
                            miss_tolerance=self.miss_tolerance)
        require_positive("StageMachineConfig", safety_period=self.safety_period)
        require_positive("StageMachineConfig", period=self.period,
                         preparation_duration=self.preparation_duration,
                         hitting_duration_min=self.hitting_duration_min,
                         hitting_duration_max=self.hitting_duration_max,
                         finishing_duration=self.finishing_duration,
                         return_duration=self.return_duration, replan_cutoff=self.replan_cutoff,
                         follow_through=self.follow_through,
                         replan_position=self.replan_position, replan_time=self.replan_time,
                         replan_velocity=self.replan_velocity)
        require_integer("StageMachineConfig", "replan_attempts", self.replan_attempts, 0)
        require_integer("StageMachineConfig", "readapt_attempts", self.readapt_attempts, 1)
        if not 0.0 <= self.cruise_ramp < 0.5:
            raise ConfigError(f"StageMachineConfig.cruise_ramp must lie in [0, 0.5), got "
                              f"{self.cruise_ramp!r}")
        if self.waiting not in ("central", "ready"):
            raise ConfigError(f"StageMachineConfig.waiting must be 'central' or 'ready', got "
                              f"{self.waiting!r}")
        if self.backswing not in ("hit", "stroke"):
            raise ConfigError(f"StageMachineConfig.backswing must be 'hit' or 'stroke', got "
                              f"{self.backswing!r}")
        if self.hitting_duration_min > self.hitting_duration_max:
            raise ConfigError(f"StageMachineConfig.hitting_duration_min "
                              f"({self.hitting_duration_min}) exceeds hitting_duration_max "
                              f"({self.hitting_duration_max})")

    def hitting_duration(self, t_hp: float) -> float:
        """t_hp clamped to [hitting_duration_min, hitting_duration_max]."""
        return float(min(max(t_hp, self.hitting_duration_min), self.hitting_duration_max))


@dataclass(frozen=True)
class AdaptiveConfig:
    """Where and when the adaptive player may meet the ball. Lengths m (world frame), times s.

    y_range, x_range: the region of the ball's centre at the hit (behind and around the robot's end
        of the table: the reachable region of the WAM's workspace, y -0.8 .. 0.1);
    z_clearance: the ball's centre at least this far above the table's top at the hit, over the
        table and up to end_clearance beyond its end; further back, at least z_below_end below the
        top (the blade can meet a ball that has dropped past the table's end);
    z_max: and at most this high (world z);
    min_lead: the earliest hit after now;
    coarse_step, fine_step: the search's spacing of candidate hitting times;
    stroke_duration: the stroke from rest to the hit (the thesis's hitting stage, 0.25-0.35 s);
        before it the arm approaches the stroke's start posture and waits there at rest;
    min_stroke: the shortest stroke: one whose start from rest would lie beyond a joint's limit
        is also tried shortened, down to this (planning/adaptive.stroke_durations);
    min_approach: with less time than this before the stroke, the stroke starts from where the arm
        is (one quintic to the hit);
    retry_period: a refused ball is tried again (with the strategy's first draw only) on the first
        prediction this long after the refusal (until none of its path is left to meet);
    miss_tolerance: when a re-plan near the planned hitting time fails and the ball predicted then
        is this far from the planned hitting point, the whole path is searched again (the blade's
        sweet spot is a few cm; the racket-ball offset goal is 3 cm).
    replan_share: a stroke under way is re-planned at most once every this share of the time left
        to its hit (and at most once a camera frame): a hit 2 s ahead every 0.2 s, one 0.3 s ahead
        every frame. Far from the hit the prediction still moves by centimetres a frame; a slow
        lob (serve 6 of the default scenario, hit 2.4 s after the first prediction) was searched
        98 times, 23-27 s of planning for one serve. 0: on every moved prediction (the earlier
        rule).
    target_attempts: the strategy's draws the first search of a ball tries, a target already tried
        skipped, before the ball is refused (8; PlannerConfig.target_attempts, 3, is the
        biomimetic's). Some low balls can be returned to only a few of the 18 targets and net
        heights: of 20 serves refused with 3 draws in the 1000-serve run, 3 are hit with 8 (and
        with 24 no more), at about 1 s more a refused serve.
    """

    y_range: tuple[float, float] = (-0.8, 0.1)
    x_range: tuple[float, float] = (-0.95, 0.95)
    z_clearance: float = 0.06
    end_clearance: float = 0.1
    z_below_end: float = 0.25
    z_max: float = -0.1
    min_lead: float = 0.12
    coarse_step: float = 0.04
    fine_step: float = 0.01
    stroke_duration: float = 0.3
    min_stroke: float = 0.12
    min_approach: float = 0.1
    retry_period: float = 0.1
    miss_tolerance: float = 0.02
    replan_share: float = 0.1
    target_attempts: int = 8

    def __post_init__(self) -> None:
        require_integer("AdaptiveConfig", "target_attempts", self.target_attempts, 1)
        require_nonnegative("AdaptiveConfig", end_clearance=self.end_clearance,
                            z_below_end=self.z_below_end, replan_share=self.replan_share)
        require_positive("AdaptiveConfig", min_stroke=self.min_stroke, min_lead=self.min_lead,
                         coarse_step=self.coarse_step, fine_step=self.fine_step,
                         z_clearance=self.z_clearance, stroke_duration=self.stroke_duration,
                         min_approach=self.min_approach, miss_tolerance=self.miss_tolerance,
                         retry_period=self.retry_period)
        for name in ("y_range", "x_range"):
            lo, hi = getattr(self, name)
            if not lo < hi:
                raise ConfigError(f"AdaptiveConfig.{name} must be (min, max) with min < max, got "
                                  f"{(lo, hi)!r}")


@dataclass(frozen=True)
class PlannerConfig:
    """Everything the biomimetic planner plans with (module docstring)."""

    plane: HittingPlaneConfig = field(default_factory=HittingPlaneConfig)
    hit: HitConfig = field(default_factory=HitConfig)
    ik: IKConfig = field(default_factory=IKConfig)
    clearance: ClearanceConfig = field(default_factory=ClearanceConfig)
    strategy: StrategyConfig = field(default_factory=StrategyConfig)
    stages: StageMachineConfig = field(default_factory=StageMachineConfig)
    adaptive: AdaptiveConfig = field(default_factory=AdaptiveConfig)
    # If the strategy's target cannot be played, up to target_attempts - 1 fresh draws for the same
    # ball are tried before it is refused (a player aims elsewhere rather than let a ball go). 8:
    # of the first 200 serves of seed 0, high balls the biomimetic player refused with 3 draws
    # (no return, or IK joint speeds) were hit with 8 (with the IK branches: 130 -> 137 hits).
    target_attempts: int = 8

    def __post_init__(self) -> None:
        require_integer("PlannerConfig", "target_attempts", self.target_attempts, 1)
