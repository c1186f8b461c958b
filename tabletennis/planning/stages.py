"""The stage machine's stages and the plan it keeps in its Context (stage_machine.py)."""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from tabletennis.planning.planner import PlannedHit
from tabletennis.quintic import Segment


class Stage(enum.IntEnum):
    AWAITING = 0
    PREPARATION = 1
    HITTING = 2
    FINISHING = 3


@dataclass(frozen=True)
class Plan:
    """What the stage machine keeps in its Context (abstract state 1)."""

    segment: Segment                 # the quintic the arm follows now
    t_stage_start: float = 0.0
    hit: PlannedHit | None = None    # the planned hit of the current stroke
    ball_index: int = 0              # strokes started so far (the strategy's draw index)
    refused_t_hit: float = -np.inf   # t_hit of the last refused ball (not tried again)
    refusals: int = 0
    replans: int = 0
    last_reason: str = ""
    refused: tuple[tuple[float, str], ...] = ()   # (time, reason) of the last 32 refusals
    failed_replan: tuple | None = None   # the prediction of the last failed re-plan (not retried)
    safety_stops: int = 0            # safety stops so far (StageMachineConfig.safety_margin)
    stop_until: float = -np.inf      # the last safety stop's motion runs until then (not re-checked)
    retry_after: float = -np.inf     # a refused ball is tried again from then on (adaptive player)
    t_predicted: float = -np.inf     # when the last prediction came (preparation tolerates gaps)
    adapted: tuple | None = None     # (time, prediction, its hit's q) the backswing aims at
    stroke: object = None            # the StrokeKind chosen for the ball being prepared for
    direct: bool = False             # the hitting quintic runs from where the arm was to the hit
    failed_direct: tuple | None = None   # the prediction a direct hit was last searched for in vain
    searched: np.ndarray | None = None   # p_WHit of a re-plan's last failed full search
    t_searched: float = -np.inf      # the adaptive player's last re-plan (AdaptiveConfig.replan_share)

    def __deepcopy__(self, memo) -> "Plan":
        # Drake clones abstract state (by deepcopy for Python values) before every unrestricted
        # update. A Plan is never mutated (updates build a new one with dataclasses.replace), so
        # sharing it is safe, and saves ~90 us per 2 ms update.
        return self


_RECENT: list = []   # (segment, t, state) of the last few state_at evaluations, newest first


def state_at(segment, t: float):
    """segment.at(t), remembered for the last four (segment, t): in one 2 ms step the machine's two
    desired-state outputs, its update and the safety stop ask for the same state of the same
    segment (the stop's look one step ahead is the next step's own). The arrays are read-only: they
    are shared by every caller."""
    for seg, t_seen, state in _RECENT:
        if seg is segment and t_seen == t:
            return state
    state = segment.at(t)
    for a in state:
        a.setflags(write=False)
    _RECENT.insert(0, (segment, t, state))
    del _RECENT[4:]
    return state


def moved(prediction, reference, config) -> bool:
    """Whether the prediction (t_hit, p_WHit, v_WHit) moved beyond the re-planning thresholds of
    config (StageMachineConfig.replan_time, _position, _velocity) from reference (the same form)."""
    t_hit, p, v = prediction
    t_ref, p_ref, v_ref = reference
    return (abs(t_hit - t_ref) > config.replan_time
            or np.max(np.abs(p - p_ref)) > config.replan_position
            or np.max(np.abs(v - v_ref)) > config.replan_velocity)
