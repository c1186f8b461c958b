"""The safety stop (thesis section 3.3.1), the backstop behind every checked plan: each update, on
the plan a stage machine is about to run.

If the next desired posture puts a joint past the model's position limits (checked every update), or
the one `safety_lookahead` ahead brings the arm's shapes within `safety_margin` of the table (every
`safety_period`; StageMachineConfig), the arm stops, lifts the blade and returns to rest: the
finishing stage, so that no new stroke starts until it is there. The lookahead leaves the stop time
to brake. A stroke is looked at up to its end only: the follow-through (planned clear of the table)
runs after it, not the stroke's extrapolation (serve 704 of a biomimetic run: a false stop).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from tabletennis.planning.stages import Plan, Stage, state_at
from tabletennis.quintic import Segments


def safety_stop(t: float, stage: Stage, plan: Plan, *, config, clearance, rest, rest_motion
                ) -> tuple[Stage, Plan]:
    """(stage, plan) unchanged, or the stop of the module docstring. config: the machine's
    StageMachineConfig; clearance: its TableClearance (whose limits are the model's own, not the
    planner's shrunk ones); rest: the waiting posture; rest_motion(t0, q, qd, qdd, goal, nominal):
    the machine's quickest feasible motion to a posture at rest (planning/rest.py)."""
    c = config
    if t < plan.stop_until:
        return stage, plan
    k = round(t / c.period)   # on the update grid the next update's time is Drake's (k + 1) period
    t_next = (k + 1) * c.period if abs(t - k * c.period) < 1e-9 else t + c.period
    q_next = state_at(plan.segment, t_next)[0]
    lim = clearance.limits
    why = ""
    past = np.maximum(lim.q_lo - q_next, q_next - lim.q_hi)   # > 0: beyond a limit by that
    if past.max() > 1e-6:
        j = int(np.argmax(past))
        why = f"joint {j + 1} would pass its position limit ({q_next[j]:+.3f} rad)"
    elif k % max(1, round(c.safety_period / c.period)) == 0:
        ahead = t + c.safety_lookahead
        q_ahead = plan.segment.at(min(ahead, plan.segment.t1) if stage is Stage.HITTING
                                  else ahead)[0]
        distance = clearance.distance(q_ahead, within=c.safety_margin)
        if distance < c.safety_margin:
            why = (f"the arm would come within {1000 * distance:.0f} mm of the table "
                   f"(margin {1000 * c.safety_margin:.0f} mm)")
    if not why:
        return stage, plan
    q, qd, qdd = plan.segment.at(t)
    reason = f"safety stop at t = {t:.3f} s: {why}"
    up = rest_motion(t, q, qd, qdd, clearance.lift(q), c.period)
    back = rest_motion(up.t1, *up.end(), rest, c.return_duration)
    seg = Segments(tuple(getattr(up, "parts", (up,))) + tuple(getattr(back, "parts", (back,))))
    return Stage.FINISHING, replace(plan, segment=seg, t_stage_start=t, hit=None,
                                    safety_stops=plan.safety_stops + 1, stop_until=seg.t1,
                                    last_reason=reason,
                                    refused=(plan.refused + ((t, reason),))[-32:])
