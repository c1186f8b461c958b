"""A batch's figures beside the thesis's: `summary(rows)` (the keys of summary.json) and `table`.

Rates are fractions of all serves (error rows included in the count, so an error is never a silent
success). Means are over the serves they apply to: target error over returns that landed on the table,
racket-ball offset and the estimates' corrections over hits. The thesis's figures (section 2.4.1,
the biomimetic player on the real WAM against a ball launcher): 95.5 % of serves hit, 85 % returned
to the opponent's court, 4.5 % refused ("could not be reached"), 13 cm mean distance between the
bounce and the target, about 3 cm between the racket's centre and the ball at contact, hitting-point
estimates corrected by about 2.5 cm and the hitting time by about 20 ms between the first plan and the
hit; with the true ball state in simulation, 96 % on court.
"""

from __future__ import annotations

import re
from collections import Counter

import numpy as np

#: The thesis's figures (section 2.4.1), under this module's summary keys.
THESIS = {
    "hit_rate": 0.955,
    "on_court_rate": 0.85,
    "refused_rate": 0.045,
    "mean_target_error_m": 0.13,
    "mean_racket_ball_offset_m": 0.03,
    "hit_point_correction_m": 0.025,
    "hit_time_correction_s": 0.020,
}
#: With the true ball state (simulation, section 2.4.1).
THESIS_TRUE_STATE_ON_COURT = 0.96

#: Refusal reasons grouped by what limited the player (first matching pattern wins).
REASON_KINDS = (
    ("safety stop", r"safety stop"),
    ("arm would meet the table", r"inside the table's|in or under the table"),
    ("joint speed limit", r"speed limit|speed .* exceeds"),
    ("joint position limit", r"position limit"),
    ("motor torque", r"N m at t ="),
    ("too little time (t_hp)", r"t_hp"),
    ("outside the hitting plane", r"outside the hitting plane"),
    ("no return trajectory", r"no return"),
    ("IK infeasible", r"IK refused|SNOPT|constraint violated|joint limits"),
    ("prediction lost", r"prediction lost"),
    ("no prediction of a crossing", r"no prediction"),
)


def reason_kind(reason: str | None) -> str:
    """The group of a refusal reason (REASON_KINDS), 'other' if none matches. A learned player's
    reason that goes on with its shorter strokes ('; so do N shorter strokes, ...') is grouped by
    its first, the stroke of the mixture's own duration."""
    if not reason:
        return "other"
    reason = reason.split("; so do ", 1)[0]
    for kind, pattern in REASON_KINDS:
        if re.search(pattern, reason):
            return kind
    return "other"


def _mean(values) -> float | None:
    v = [x for x in values if x is not None and np.isfinite(x)]
    return float(np.mean(v)) if v else None


def summary(rows: list[dict], *, wall_s: float | None = None, workers: int = 1) -> dict:
    """The batch's figures (module docstring). wall_s: the batch's wall time, for the per-serve
    figure (else the episodes' own wall times are summed)."""
    n = len(rows)
    by = Counter(r["result"] for r in rows)
    hits = [r for r in rows if r["result"] == "hit"]
    refused = [r for r in rows if r["result"] == "refused"]
    ok = [r for r in rows if r["result"] != "error"]
    if wall_s is None:
        wall_s = sum(r.get("wall_s", 0.0) for r in ok) / max(workers, 1)
    out = {
        "serves": n,
        "hit_rate": by["hit"] / n if n else 0.0,
        "on_court_rate": sum(bool(r.get("on_court")) for r in rows) / n if n else 0.0,
        "refused_rate": by["refused"] / n if n else 0.0,
        "missed_rate": by["missed"] / n if n else 0.0,
        "error_rows": by["error"],
        "mean_target_error_m": _mean(r.get("target_error_m") for r in hits
                                     if r.get("landing") == "opponent_court"),
        "mean_racket_ball_offset_m": _mean(r.get("racket_ball_offset_m") for r in hits),
        "hit_point_correction_m": _mean(r.get("hit_point_correction_m") for r in hits),
        "hit_time_correction_s": _mean(r.get("hit_time_correction_s") for r in hits),
        "max_joint_speed_ratio": max((r.get("max_joint_speed_ratio", 0.0) for r in ok),
                                     default=0.0),
        "max_joint_torque_ratio": max((r.get("max_joint_torque_ratio", 0.0) for r in ok),
                                      default=0.0),
        "max_arm_table_depth_m": max((r.get("arm_table_depth_m", 0.0) for r in ok), default=0.0),
        "serves_touching_table": sum(r.get("arm_table_depth_m", 0.0) > 1e-4 for r in ok),
        "max_racket_link_depth_m": max((r.get("racket_link_depth_m", 0.0) for r in ok),
                                       default=0.0),
        "safety_stops": sum(r.get("safety_stops", 0) for r in ok),
        # The reachability audit (audit.py) of the serves not hit: the share of all serves no motion
        # within the limits could have returned, and of those not hit that a motion could have.
        "unreachable_rate": (sum(bool(r.get("audit")) and not r["audit"]["reachable"]
                                 for r in ok) / n) if n else 0.0,
        "not_hit_but_reachable_rate": (sum(bool(r.get("audit")) and r["audit"]["reachable"]
                                           for r in ok) / n) if n else 0.0,
        "unreachable_binding": dict(Counter(r["audit"]["binding"] for r in ok
                                            if r.get("audit") and not r["audit"]["reachable"])),
        # The same on the fixed hitting plane (the biomimetic player's rows only).
        "unreachable_at_plane_rate": (sum(bool(r.get("audit_plane"))
                                          and not r["audit_plane"]["reachable"] for r in ok) / n
                                      if n and any("audit_plane" in r for r in ok) else None),
        "unreachable_at_plane_binding": dict(Counter(
            r["audit_plane"]["binding"] for r in ok
            if r.get("audit_plane") and not r["audit_plane"]["reachable"])),
        "wall_s_per_serve": wall_s / n if n else None,
        "refusal_reasons": dict(Counter(reason_kind(r.get("reason")) for r in refused)),
        "first_touch": dict(Counter(r.get("first_touch") for r in hits)),
    }
    return out


def table(s: dict, *, true_state: bool = False) -> str:
    """The summary beside the thesis's figures, as text."""
    def pct(x):
        return "-" if x is None else f"{100 * x:.1f} %"

    def cm(x):
        return "-" if x is None else f"{100 * x:.1f} cm"

    def ms(x):
        return "-" if x is None else f"{1e3 * x:.0f} ms"

    thesis_court = THESIS_TRUE_STATE_ON_COURT if true_state else THESIS["on_court_rate"]
    lines = [f"{'':34s} {'ours':>10s} {'thesis':>10s}",
             f"{'serves':34s} {s['serves']:>10d}",
             f"{'hit':34s} {pct(s['hit_rate']):>10s} {pct(THESIS['hit_rate']):>10s}",
             f"{'returned to the opponent court':34s} {pct(s['on_court_rate']):>10s} "
             f"{pct(thesis_court):>10s}",
             f"{'refused':34s} {pct(s['refused_rate']):>10s} {pct(THESIS['refused_rate']):>10s}",
             f"{'missed':34s} {pct(s['missed_rate']):>10s}",
             f"{'mean distance to target':34s} {cm(s['mean_target_error_m']):>10s} "
             f"{cm(THESIS['mean_target_error_m']):>10s}",
             f"{'racket centre to ball at contact':34s} {cm(s['mean_racket_ball_offset_m']):>10s} "
             f"{cm(THESIS['mean_racket_ball_offset_m']):>10s}",
             f"{'hitting point correction':34s} {cm(s['hit_point_correction_m']):>10s} "
             f"{cm(THESIS['hit_point_correction_m']):>10s}",
             f"{'hitting time correction':34s} {ms(s['hit_time_correction_s']):>10s} "
             f"{ms(THESIS['hit_time_correction_s']):>10s}",
             f"{'largest joint speed / limit':34s} {s['max_joint_speed_ratio']:>10.2f} "
             f"{'<= 1':>10s}",
             f"{'largest joint torque / limit':34s} {s['max_joint_torque_ratio']:>10.2f} "
             f"{'<= 1':>10s}",
             f"{'serves touching the table':34s} {s.get('serves_touching_table', 0):>10d} "
             f"{'0':>10s}",
             f"{'safety stops':34s} {s.get('safety_stops', 0):>10d}",
             f"{'no motion could return (audit)':34s} {pct(s.get('unreachable_rate')):>10s}",
             f"{'not hit, reachable (ours to fix)':34s} "
             f"{pct(s.get('not_hit_but_reachable_rate')):>10s}"]
    if s.get("unreachable_at_plane_rate") is not None:
        lines.append(f"{'none could, on the fixed plane':34s} "
                     f"{pct(s['unreachable_at_plane_rate']):>10s}")
    if s.get("error_rows"):
        lines.append(f"{'error rows':34s} {s['error_rows']:>10d}")
    if s.get("wall_s_per_serve") is not None:
        lines.append(f"{'wall time per serve':34s} {s['wall_s_per_serve']:>9.2f}s")
    if s.get("refusal_reasons"):
        lines.append("refusals: " + ", ".join(f"{k} {v}" for k, v in
                                              sorted(s["refusal_reasons"].items(),
                                                     key=lambda kv: -kv[1])))
    return "\n".join(lines)
