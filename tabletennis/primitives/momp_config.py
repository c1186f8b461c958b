"""The learned player's configuration (`Scenario.momp`): its movement library, how its meta-parameters
are found, the gating network's and CrKR's constants, and the timing its strokes keep.

    MompConfig
      library           str | None        the movement library (library.py) or demonstrations file
                                          (demonstrations.py) the player mixes
      state             str | None        a learned state (gating posterior, CrKR trials) to start from
                                          (learned_state.py); None: the prior
      meta_parameters   MetaParameters    ANALYTIC: the planner's hitting point and IK; CRKR: drawn
                                          from Cost-regularised Kernel Regression (crkr.py)
      hitting_point     HittingPoint      ANALYTIC's hitting point: on the virtual plane, or chosen
                                          along the predicted path (planning/momp_meta.py)
      start             StartPosture      where the mixture's stroke starts (primitives/momp.py)
      duration          StrokeDuration    how long the mixture's stroke takes (planning/momp.py)
      gating            GatingConfig      gating.py
      crkr              CrkrConfig        crkr.py
      ...               the timing below
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

from tabletennis.config import (require_in_range, require_integer, require_nonnegative,
                               require_positive)
from tabletennis.errors import ConfigError
from tabletennis.primitives.crkr import CrkrConfig
from tabletennis.primitives.gating import GatingConfig


class HittingPoint(enum.Enum):
    """Where the analytic meta-parameters meet the ball (planning/momp_meta.py)."""

    PLANE = "plane"   # on the thesis's virtual hitting plane
    PATH = "path"     # where along the predicted path the arm reaches it best (adaptive.py)


class StartPosture(enum.Enum):
    """Where the mixture's stroke starts (primitives/momp.py)."""

    DEMONSTRATED = "demonstrated"   # the demonstrations' start postures mixed
    RELATIVE = "relative"           # the hitting posture minus the demonstrations' amplitudes mixed


class StrokeDuration(enum.Enum):
    """How long the mixture's stroke takes (planning/momp.py)."""

    MIXTURE = "mixture"     # sum_i c_i T_i, the demonstrations' durations mixed (or the time
                            # left): the thesis's
    FEASIBLE = "feasible"   # the longest of MIXTURE's and shorter ones (duration_ratio steps
                            # down to the shortest hitting stage) whose stroke keeps the limits


class MetaParameters(enum.Enum):
    """Where the hitting joint state and time (the meta-parameters delta) come from."""

    ANALYTIC = "analytic"   # the planner's hitting point on the virtual plane and the comfort IK
    CRKR = "crkr"           # drawn from CrKR on the predicted ball state (Appendix B)


@dataclass(frozen=True)
class MompConfig:
    """The learned player (module docstring). Times in s.

    dmp_time_step: the DmpSource's update period: the world's 2 ms plant step (the controller reads
        the reference once a step; a finer DMP step only costs time).
    min_preparation: the least time the preparation may take to bring the arm to the mixture's start.
    follow_through: after the hit the arm goes on for this long at its hitting velocity (decelerated
        to rest, time-scaled to be feasible; the adaptive player's finish).
    replan_interval: the least time between two re-plans of one stroke's goal: the filter's estimate
        moves the predicted hit by more than the stage machine's thresholds at nearly every 60 Hz
        frame, and each re-plan (a hit solve, an IK, the mixture's motion checked again) costs
        about 15 ms.
    retry: with the hitting point chosen along the path, a ball for which no hitting point is found
        is tried again on the first prediction `AdaptiveConfig.retry_period` later, as the adaptive
        player does (an early prediction is the least certain). False: let go at the first refusal
        (the earlier rule).
    retry_stroke: likewise, a ball whose mixture's stroke was refused (a limit, the table, no
        follow-through) is tried again `retry_period` later, from a new hitting point and the
        gating's weights there (on 16 balls of the chapter-2 run refused for J6's range, 14 were
        then returned; benchmarks/README.md). The learner updates the gating once per attempt,
        the refused mixture with a miss's reward (evaluation/learning.py), so a refused mixture is
        learned from though its ball is returned later. False: the refusal stands (the earlier
        rule, and the thesis's robot, which struck once per ball).
    abort_distance, abort_after: with retry_stroke, a stroke whose last `abort_after` re-plans
        failed (the old plan is kept) while the predicted path passed farther than
        `abort_distance` [m] from its hitting point at its hitting time is stopped (the arm sent
        to rest) and its ball tried again `retry_period` later from where the arm is: it would
        miss. In the chapter-2 run the learned player's missed strokes had reached their goals
        to 1-4 mm and passed a median 18 cm from the ball, after every re-plan on the filter's
        moving prediction had left the limits; the blade's radius is 8 cm. Stopping after one
        such re-plan (0.02 s after the first prediction) also stopped strokes that later
        re-plans would have saved (2 of 80 serves; benchmarks/README.md). abort_distance 0: run
        the kept plan to its end (the earlier rule).
    duration_ratio: with StrokeDuration.FEASIBLE, each shorter duration tried is this share of the
        one before (the last tried is the stage machine's shortest hitting stage).
    crkr_output_scale: the exploration's standard deviations where CrKR knows nothing (Sigma = 1):
        hitting joint positions [rad], joint velocities [rad/s], the hitting time's offset [s]; the
        draw's spread shrinks near cheap trials (crkr.py).
    """

    library: str | None = None
    state: str | None = None
    meta_parameters: MetaParameters = MetaParameters.ANALYTIC
    hitting_point: HittingPoint = HittingPoint.PATH
    start: StartPosture = StartPosture.DEMONSTRATED
    duration: StrokeDuration = StrokeDuration.FEASIBLE
    duration_ratio: float = 0.8
    gating: GatingConfig = field(default_factory=GatingConfig)
    crkr: CrkrConfig = field(default_factory=CrkrConfig)
    crkr_output_scale: tuple[float, float, float] = (0.05, 0.3, 0.005)
    dmp_time_step: float = 0.002
    min_preparation: float = 0.1
    follow_through: float = 0.12
    replan_interval: float = 0.03
    retry: bool = True
    retry_stroke: bool = True
    abort_distance: float = 0.1
    abort_after: int = 3

    def __post_init__(self) -> None:
        require_nonnegative("MompConfig", abort_distance=self.abort_distance)
        require_positive("MompConfig", dmp_time_step=self.dmp_time_step,
                         min_preparation=self.min_preparation, follow_through=self.follow_through,
                         replan_interval=self.replan_interval)
        for name, kind in (("meta_parameters", MetaParameters), ("hitting_point", HittingPoint),
                           ("start", StartPosture), ("duration", StrokeDuration)):
            if not isinstance(getattr(self, name), kind):
                raise ConfigError(f"MompConfig.{name} must be one of {[m.value for m in kind]}, "
                                  f"got {getattr(self, name)!r}")
        require_in_range("MompConfig", "duration_ratio", self.duration_ratio, 0.3, 0.95)
        require_integer("MompConfig", "abort_after", self.abort_after, 1)
        for name in ("retry", "retry_stroke"):
            if not isinstance(getattr(self, name), bool):
                raise ConfigError(f"MompConfig.{name} must be true or false, got "
                                  f"{getattr(self, name)!r}")
        require_positive("MompConfig.crkr_output_scale",
                         **dict(zip(("q", "qd", "t"), self.crkr_output_scale)))
        for name in ("library", "state"):
            v = getattr(self, name)
            if v is not None and (not isinstance(v, str) or not v):
                raise ConfigError(f"MompConfig.{name} must be a file path or null, got {v!r}")
