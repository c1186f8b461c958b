"""The way back to rest: the quickest motion from a desired state to a posture at rest that stays
within the arm's limits (planning/limits.py) and keeps the arm and the blade clear of the table and of
each other (planning/clearance.py). The stage machine's returns to the waiting posture, its stops and
the lifts of its safety stop all come from here.

Tried in this order, each from the present desired acceleration and then, if none fits, from zero
acceleration (a step in torque that the limits check like any other: a short re-fitted segment can
leave an acceleration that a slow quintic to rest carries into a swing far past its goal; serve 160 of
the biomimetic 1000-serve run turned J1 at 1.63x its limit on a 4 s return that way):

1. the direct quintic to the goal, time-scaled to fit (`Feasibility.fit_rest_segment`);
2. by way of a posture with the blade lifted (ClearanceConfig.rise, then twice that);
3. a stop where the arm is: first where a steady braking over the stop's duration T ends
   (q + qd T / 2; a fixed goal overshoots by more the longer the stop, so next to a position limit no
   duration of it may fit), then 0.05-0.2 s on along the motion.

If nothing fits, the caller's fallback (the motion under way, when it ends at rest), else the direct
quintic (the stage machine's safety stop still watches it).
"""

from __future__ import annotations

import numpy as np

from tabletennis.planning.clearance import TableClearance
from tabletennis.planning.limits import Feasibility
from tabletennis.quintic import Segment, Segments


def rest_motion(t0: float, q, qd, qdd, goal, nominal: float, *, feasibility: Feasibility,
                clearance: TableClearance, period: float, fallback=None):
    """The first option of the module docstring that fits, from (q, qd, qdd) at t0 to `goal` at
    rest, no quicker than `nominal` [s] (a stop: than `period`); if none, `fallback` when given."""
    seg, ok = _first_option(t0, q, qd, qdd, goal, nominal, feasibility, clearance, period)
    return seg if ok or fallback is None else fallback


def _first_option(t0, q, qd, qdd, goal, nominal, feasibility, clearance, period):
    """(the first option that fits, True), or (the direct quintic, False) if none does."""
    first = None
    # From zero acceleration only once: a follow-through's stop starts with none already.
    for a0 in ((qdd, 0.0) if np.any(qdd) else (0.0,)):
        seg, ok = _ladder(t0, q, qd, a0, goal, nominal, feasibility, clearance, period)
        if ok:
            return seg, True
        first = first or seg
    return first, False


def fit_rest(feasibility: Feasibility, t0: float, q, qd, qdd, goal, nominal: float, shape=None):
    """The quickest feasible quintic from (q, qd, qdd) at t0 to `goal` at rest, no quicker than
    `nominal` (planning/limits.py); (segment, '') or (the longest tried, why it fails). shape: if
    given, each tried quintic is replaced by shape(quintic) (a cruise where it runs too fast)."""
    shape = shape or (lambda seg: seg)
    return feasibility.fit_rest_segment(
        lambda a, b: shape(Segment.make(a, b, q, qd, qdd, goal, 0.0, 0.0)), t0, nominal)


def _ladder(t0, q, qd, qdd, goal, nominal, feasibility, clearance, period):
    """(segment, True) for the first feasible, clear option from (q, qd, qdd), or (the direct
    quintic, False)."""
    direct, why = fit_rest(feasibility, t0, q, qd, qdd, goal, nominal)
    if not why and not clearance.segment_violation(direct):
        return direct, True
    rise = clearance.config.rise
    for r in (rise, 2.0 * rise):
        via = clearance.lift(q, r)
        up, why_up = fit_rest(feasibility, t0, q, qd, qdd, via, 0.5 * nominal)
        if why_up or clearance.segment_violation(up):
            continue
        down, why_down = fit_rest(feasibility, up.t1, via, 0.0, 0.0, goal, nominal)
        if not why_down and not clearance.segment_violation(down):
            return Segments((up, down)), True
    qd = np.asarray(qd, dtype=float)
    lo, hi = feasibility.limits.q_lo, feasibility.limits.q_hi
    stop, why_stop = feasibility.fit_rest_segment(
        lambda a, b: Segment.make(a, b, q, qd, qdd, np.clip(q + 0.5 * (b - a) * qd, lo, hi),
                                  0.0, 0.0), t0, period)
    if not why_stop and not clearance.segment_violation(stop):
        return stop, True
    for f in (0.05, 0.1, 0.2):
        stop, why_stop = fit_rest(feasibility, t0, q, qd, qdd, np.clip(q + f * qd, lo, hi), period)
        if not why_stop and not clearance.segment_violation(stop):
            return stop, True
    return direct, False


def follow_through(t0: float, q1, qd1, duration: float, *, feasibility: Feasibility,
                   clearance: TableClearance, period: float):
    """(segment, '' or why it is not feasible): after a hit at (q1, qd1), on along the hitting
    velocity for `duration` [s] (less if that does not fit inside the limits or clear of the table)
    and to rest, time-scaled to be feasible; failing all, a stop with the blade lifted
    (`rest_motion`'s options); why is '' if one of these fits (the stop is checked like the rest),
    else the last way's reason, and the segment the unchecked direct stop. It starts
    from the hit's position and velocity with no acceleration: the stroke's final acceleration
    (Eq. 5.9's, chosen for the stroke's own peak) carried into a slower stop would swing the arm far
    past the hit."""
    lo, hi = feasibility.limits.q_lo, feasibility.limits.q_hi
    why = ""
    for f in (duration, 0.5 * duration, 0.0):
        finish = np.clip(q1 + f * qd1, lo, hi)
        seg, why = fit_rest(feasibility, t0, q1, qd1, 0.0, finish, 2.0 * max(f, 0.5 * duration))
        why = why or clearance.segment_violation(seg)
        if not why:
            return seg, ""
    seg, ok = _first_option(t0, q1, qd1, 0.0, clearance.lift(q1), duration, feasibility, clearance,
                            period)
    return seg, ("" if ok else why)
