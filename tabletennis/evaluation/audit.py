"""Could any motion have returned this serve? An optimistic bound per serve, to tell a refusal the
arm's limits force from one that is ours to fix.

For the serve's true flight (the world's ball model, the spin it was launched with), every candidate
hitting point after its bounce on the robot's half, AuditConfig.step apart, inside a region larger than
any player's (`y_range`, above the table by `z_clearance` or past its end by `end_clearance`, down to
`z_below_end` under its top there), is tried, the latest first, against every target of the strategy's
set at its middle net height:

  1. the return's outgoing velocity (the hitting-point solve, planning/hitting_point.py);
  2. the hitting posture: the comfort-posture IK from every stroke's comfort posture and the waiting
     posture (HitPlanner.plan_for), which also checks the joint speeds at the hit and the arm's and
     blade's clearance from the table (planning/clearance.py);
  3. time: per joint, the least time from rest at the waiting posture to the hit's angle and speed
     under the speed limit and the largest acceleration the effort limit gives that joint alone
     (tau_max / M_jj at the better of the two postures, gravity ignored): the bang-bang bound of
     `min_time`. The candidate is reachable when every joint's bound is within the time from the
     first prediction (`first_prediction` after the launch) to the hit.

Joints are bounded independently and the path between is not collision-checked, so a serve found
reachable may still be out of reach; one found unreachable is out of reach of every motion (up to the
candidates' spacing). `audit_serve` returns {"reachable": bool, "binding": what stopped the best
candidate ("no bounce on the robot's half", "outside the region", "no return", "IK / workspace",
"table", "joint speed at the hit", "time: Jn"), "candidates": n, "slack_s": the margin (time
available - needed) of the latest reachable candidate, else of the best}.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tabletennis.ball.model import PlaneCrossing
from tabletennis.config import require_positive
from tabletennis.frames import HittingPlaneConfig
from tabletennis.planning.planner import HitPlanner, PlannedHit
from tabletennis.planning.strategy import Target
from tabletennis.planning.strokes import STROKES


@dataclass(frozen=True)
class AuditConfig:
    """Lengths m (world frame), times s. first_prediction: when the first prediction arrives after
    the launch (measured in the closed loop: 0.10 s); step: spacing of the candidate hitting times."""

    y_range: tuple[float, float] = (-1.0, 0.3)
    z_clearance: float = 0.03
    end_clearance: float = 0.05
    z_below_end: float = 0.4
    first_prediction: float = 0.10
    step: float = 0.02

    def __post_init__(self) -> None:
        require_positive("AuditConfig", first_prediction=self.first_prediction, step=self.step)


def _rest_to_rest(D: np.ndarray, V: np.ndarray, A: np.ndarray) -> np.ndarray:
    """The bang-bang time from rest to rest over D >= 0 under |v| <= V, |a| <= A."""
    return np.where(D <= V * V / A, 2.0 * np.sqrt(np.maximum(D, 0.0) / A), D / V + V / A)


def min_time(d: np.ndarray, v1: np.ndarray, v_max: np.ndarray, a_max: np.ndarray) -> np.ndarray:
    """Per joint, the least time from rest to displacement d with velocity v1 under |v| <= v_max,
    |a| <= a_max (all (n,)), the double integrator's time-optimal (bang-bang) profile:

    - v1 along d and reachable within it: accelerate, cruise at v_max if reached, change to v1;
    - v1 against d: on past d to rest, then back, accelerating to |v1| over the last
      v1^2 / 2 a_max (the swing a stroke's run-up needs when the hit turns a joint back the way it
      came);
    - v1 along d but too fast to reach within it: back first, by what the run-up to v1 lacks.

    (Before 2026-12-21 the last two cases took max(|v1| / a_max, sqrt(|d| / a_max)), which ignores
    the speed limit: J1's 1.3 rad to a backhand hit came out at 0.09 s against the 0.55 s its
    2.39 rad/s allow, and the audit called such serves reachable.)"""
    d, v1 = np.asarray(d, float), np.asarray(v1, float)
    s = np.where(d != 0.0, np.sign(d), np.sign(v1))
    s = np.where(s == 0.0, 1.0, s)
    D, w = s * d, s * v1                      # distance >= 0 along the motion; w: final velocity
    A, V = a_max, v_max
    run_up = w * w / (2.0 * A)                # distance to reach |w| from rest
    ok = (w >= 0.0) & (D >= run_up)
    vp = np.sqrt(np.maximum(A * D + 0.5 * w * w, 0.0))
    t_peak = vp / A + (vp - w) / A
    cruise = V / A + (V - w) / A + (D - (V * V / (2.0 * A) + (V * V - w * w) / (2.0 * A))) / V
    t_ok = np.where(vp <= V, t_peak, cruise)
    back = _rest_to_rest(np.where(w >= 0.0, run_up - D, D + run_up), V, A) + np.abs(w) / A
    return np.where(ok, t_ok, back)


def _targets(planner: HitPlanner) -> list[Target]:
    cfg = planner.config.strategy
    z_net = float(np.median(cfg.net_heights))
    top = planner.model.scene.table_top_z
    return [Target(np.array([x, y, top]), z_net) for x, y in cfg.targets_xy]


def audit_serve(serve, planner: HitPlanner, waiting_posture, config: AuditConfig | None = None,
                plane: HittingPlaneConfig | None = None) -> dict:
    """The bound of the module docstring for one `Serve` (world/launcher.py). plane: the bound for
    a player that meets every ball on this fixed hitting plane (the biomimetic): the one candidate
    is where the ball first crosses it after its bounce (located by the flight's own events), and
    a crossing outside the plane's accepted part is out of that player's reach ("outside the
    plane's window")."""
    config = config or AuditConfig()
    model, scene = planner.model, planner.model.scene
    planes = () if plane is None else (PlaneCrossing("plane", 1, plane.y),)
    res = model.simulate(serve.launch, serve.launch.t + 3.0, planes=planes, record=True,
                         stop_on=("floor",))
    bounces = [i for i in res.impacts if i.surface == "table" and scene.on_robot_half(i.p)]
    out = {"reachable": False, "binding": "no bounce on the robot's half", "candidates": 0,
           "slack_s": None}
    if not bounces or res.path is None:
        return out
    t_b = bounces[0].t
    later = [i.t for i in res.impacts if i.t > t_b + 1e-6]
    t_end = min([res.path.t_end] + later)
    if plane is None:
        times = np.arange(t_b + 1e-3, t_end, config.step)
    else:
        cross = [c for c in res.crossings if t_b < c.t < t_end and c.v[1] > 0.0][:1]
        if cross and not plane.contains(cross[0].p):
            out["binding"] = "outside the plane's window"
            return out
        times = np.array([c.t for c in cross])
    if times.size == 0:
        out["binding"] = "outside the region"
        return out
    p, v = res.path.sample(times)
    top = scene.table_top_z
    beyond = p[:, 1] > scene.y_robot_end + config.end_clearance
    z_lo = np.where(beyond, top - config.z_below_end, top + config.z_clearance)
    keep = ((config.y_range[0] <= p[:, 1]) & (p[:, 1] <= config.y_range[1])
            & (p[:, 2] >= z_lo) & (v[:, 1] > 0.0))
    # Latest first: the most time to get there (a reachable serve is found in fewer solves: 1688
    # against 2867 over serves 1-60 of the default scenario; the verdict is the same either way).
    times, p, v = times[keep][::-1], p[keep][::-1], v[keep][::-1]
    out["candidates"] = int(times.size)
    if times.size == 0:
        out["binding"] = "outside the region"
        return out
    q0 = np.asarray(waiting_posture, dtype=float)
    lim = planner.limits
    M0 = _mass_diagonal(planner, q0)
    t_first = serve.launch.t + config.first_prediction
    order = ["no return", "IK / workspace", "table", "joint speed at the hit", "time"]
    worst = -1
    best_slack, best_binding = -np.inf, "no return"
    starts = [s.comfort for s in STROKES.values()] + [q0]
    for t_hit, p_hit, v_hit in zip(times, p, v):
        for target in _targets(planner):
            planned, solution = None, None
            for guess in starts:   # the hit's solve is the same from every start: done once
                planned = planner.plan_for(target, float(t_hit), p_hit, v_hit, 0, guess,
                                           starts=1, solution=solution)
                if isinstance(planned, PlannedHit) or planned.reason.startswith("no return"):
                    break
                solution = planned.solution
            if not isinstance(planned, PlannedHit):
                why = planned.reason
                kind = ("no return" if why.startswith("no return") else
                        "table" if "table" in why else
                        "joint speed at the hit" if "speed" in why else "IK / workspace")
                worst = max(worst, order.index(kind))
                continue
            M = np.minimum(M0, _mass_diagonal(planner, planned.q_hit))
            need = min_time(planned.q_hit - q0, planned.qd_hit, lim.v_max, lim.tau_max / M)
            slack = (t_hit - t_first) - float(np.max(need))
            if slack >= 0.0:
                return {"reachable": True, "binding": "", "candidates": int(times.size),
                        "slack_s": round(float(slack), 4), "t_hit_after_launch":
                        round(float(t_hit - serve.launch.t), 4),
                        "p_WHit": [round(float(x), 4) for x in p_hit],
                        "p_WTarget": [round(float(x), 4) for x in target.p_WTarget]}
            worst = max(worst, order.index("time"))
            if slack > best_slack:
                best_slack = slack
                best_binding = f"time: J{int(np.argmax(need)) + 1}"
    out["binding"] = best_binding if worst == order.index("time") else order[max(worst, 0)]
    out["slack_s"] = None if not np.isfinite(best_slack) else round(float(best_slack), 4)
    return out


def _mass_diagonal(planner: HitPlanner, q) -> np.ndarray:
    ik = planner.ik
    ik.plant.SetPositions(ik.context, np.asarray(q, dtype=float))
    return np.diag(ik.plant.CalcMassMatrix(ik.context)).copy()
