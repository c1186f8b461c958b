"""Simulation speed of the world in each impact mode, with the arm stroking and balls being hit.

The arm tracks a repeated forehand-like stroke (a C2 cubic spline through ready, backswing, hit and
finish postures) under inverse-dynamics control on its own arm-only plant. One ball per stroke is
launched so that it meets the racket at the stroke's hitting time: a first run with the ball parked
finds where the racket actually is at each hitting time (tracking error included), and each ball is
flown backwards from just in front of the blade there with the reference model. The timed run then
simulates the same strokes with the balls.

    python benchmarks/sim_speed.py [--quick] [--strokes N]

Prints per mode: simulated seconds, wall seconds, real-time factor, racket hits; last line JSON
{"event_rtf": ..., "compliant_rtf": ..., ...}. Each figure is timed `--repeats` times (3): `*_rtf` is
the best run (the machine is shared and noisy; the fastest run is the least disturbed one), and
`*_rtf_median` the median beside it (what a run typically gets). Goals (one core): event >= 20x,
compliant >= 2x.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time

import numpy as np
from pydrake.trajectories import PiecewisePolynomial

from tabletennis.ball.flight import fly
from tabletennis.ball.model import BallState
from tabletennis.control.controller import add_arm_controller, track_trajectory
from tabletennis.planning.strokes import READY
from tabletennis.scenario import add_scenario_argument, scenario_or_default
from tabletennis.world.config import ImpactMode, WorldConfig
from tabletennis.world.world import World

# Postures from InverseKinematics (racket centre / normal targets), chosen so that the arm stays
# behind the table's end line: the racket meets the ball as it passes the robot's end of the table.
# Postures from InverseKinematics (racket centre / normal targets, joint limits shrunk by 0.35 rad,
# each solve started from the previous posture), chosen so that the arm stays behind the table's end
# line: the racket meets the ball as it passes the robot's end of the table.
Q_READY = READY                                                           # racket (0.18, -0.07, -0.53)
Q_BACK = np.array([-0.8, 0.15, -0.72, 1.82, -3.53, -0.81, -0.61])       # racket (0.53, 0.03, -0.57)
Q_HIT = np.array([-0.55, -0.2, -0.31, 1.87, -3.49, -1.18, -0.73])       # racket (0.32, -0.13, -0.63)
Q_FINISH = np.array([-0.12, 0.06, 0.1, 2.11, -3.02, -1.21, -0.64])      # racket (-0.03, -0.28, -0.47)
PERIOD = 1.5                      # s per stroke
KNOTS = (0.0, 0.35, 0.65, 0.95)   # ready, backswing, hit, finish within a period
LEAD = 0.4                        # s of ball flight before the hit
START = 0.3                       # s of rest before the first stroke


def stroke_trajectory(strokes: int) -> tuple[PiecewisePolynomial, list[float]]:
    times, knots = [], []
    for k in range(strokes):
        t0 = START + k * PERIOD
        for dt, q in zip(KNOTS, (Q_READY, Q_BACK, Q_HIT, Q_FINISH)):
            times.append(t0 + dt)
            knots.append(q)
    times = [0.0] + times + [START + strokes * PERIOD, START + strokes * PERIOD + 0.5]
    knots = [Q_READY] + knots + [Q_READY, Q_READY]
    traj = PiecewisePolynomial.CubicWithContinuousSecondDerivatives(
        times, np.array(knots).T, np.zeros(7), np.zeros(7))
    hit_times = [START + k * PERIOD + KNOTS[2] for k in range(strokes)]
    return traj, hit_times


def build_world(base: WorldConfig, mode: ImpactMode, traj: PiecewisePolynomial) -> World:
    world = World(dataclasses.replace(base, mode=mode))
    track_trajectory(world.builder, add_arm_controller(world.builder, world), traj)
    world.finalize()
    world.set_arm_state(Q_READY)
    return world


def fly_back_through_bounce(p, v, duration: float, cfg: WorldConfig, h: float = 1e-3):
    """The state `duration` seconds earlier of a ball now at (p, v), undoing one table bounce."""
    z_contact = cfg.scene.table_top_z + cfg.ball.radius
    e_t = cfg.impacts.table.tangential_factor
    e_n = cfg.impacts.table.normal_restitution
    t, bounced = 0.0, False
    while t < duration - 1e-12:
        step = min(h, duration - t)
        p1, v1 = fly(p, v, np.zeros(3), -step, cfg.ball, max_step=step)
        if not bounced and p1[2] < z_contact:
            lo, hi = 0.0, step             # backwards time to the contact
            for _ in range(50):
                mid = 0.5 * (lo + hi)
                if fly(p, v, np.zeros(3), -mid, cfg.ball, max_step=step)[0][2] > z_contact:
                    lo = mid
                else:
                    hi = mid
            pc, vc = fly(p, v, np.zeros(3), -lo, cfg.ball, max_step=step)
            v_before = np.array([vc[0] / e_t, vc[1] / e_t, -vc[2] / e_n])   # the thesis law undone
            p, v, t, bounced = pc, v_before, t + lo, True
            continue
        p, v, t = p1, v1, t + step
    return p, v


def aimed_balls(base: WorldConfig, mode: ImpactMode, traj,
                hit_times) -> tuple[list[BallState], float]:
    """Launch states meeting the racket face at each hitting time, and the peak racket speed."""
    probe = build_world(base, mode, traj)
    cfg = probe.config
    launches, peak = [], 0.0
    for t_hit in hit_times:
        probe.advance_to(t_hit)
        X = probe.racket_pose_now()
        v_racket = probe.racket_velocity_now().translational()
        peak = max(peak, float(np.linalg.norm(v_racket)))
        n = X.rotation().matrix()[:, 2]
        if n @ np.array([0.0, -1.0, 0.0]) < 0:   # the face turned towards the opponent
            n = -n
        p_aim = X.translation() + n * (cfg.ball.radius + 0.5 * probe.blade.thickness)
        v_aim = np.array([0.0, 3.5, 1.5])         # rising after its bounce on the robot's half
        p0, v0 = fly_back_through_bounce(p_aim, v_aim, LEAD, cfg)
        launches.append(BallState.make(t_hit - LEAD, p0, v0))
    return launches, peak


def measure_floor(base: WorldConfig, strokes: int, repeats: int) -> float:
    """Event-mode world with the same strokes and no ball in play: the plant + controller alone.

    Its real-time factor is the ceiling of the event mode on this machine; the ratio of the two says
    what the ball's event handling costs, independently of how fast the machine is today.
    """
    traj, _ = stroke_trajectory(strokes)
    t_end = START + strokes * PERIOD
    walls = []
    for _ in range(repeats):
        world = build_world(base, ImpactMode.EVENT, traj)
        wall0 = time.perf_counter()
        world.advance_to(t_end)
        walls.append(time.perf_counter() - wall0)
    return t_end / min(walls), t_end / float(np.median(walls))


def measure(base: WorldConfig, mode: ImpactMode, strokes: int, repeats: int) -> dict:
    """Times `repeats` identical runs: the fastest (`rtf`, the machine is noisy) and the median."""
    traj, hit_times = stroke_trajectory(strokes)
    launches, peak = aimed_balls(base, mode, traj, hit_times)
    t_end = START + strokes * PERIOD
    walls, hits = [], []
    for _ in range(repeats):
        world = build_world(base, mode, traj)
        for s in launches:
            world.schedule_launch(s)
        wall0 = time.perf_counter()
        world.advance_to(t_end)
        walls.append(time.perf_counter() - wall0)
        hits.append(sum(1 for i in world.impacts if i.surface == "racket"))
    if len(set(hits)) != 1:
        raise RuntimeError(f"repeated runs differ in their racket hits: {hits}")
    wall = min(walls)
    return {"sim_s": t_end, "wall_s": wall, "rtf": t_end / wall,
            "rtf_median": t_end / float(np.median(walls)), "racket_hits": hits[0],
            "balls": len(launches), "peak_racket_speed": peak}


def run(*, quick: bool = False, strokes: int | None = None, repeats: int = 3,
        world: WorldConfig | None = None) -> dict:
    """world: the scenario's world (its impact mode is set per measurement)."""
    base = world or WorldConfig()
    strokes = strokes or (2 if quick else 8)
    results = {}
    for mode in (ImpactMode.EVENT, ImpactMode.COMPLIANT):
        r = measure(base, mode, strokes, repeats)
        results[mode.value] = r
        print(f"{mode.value:9s}: {r['sim_s']:.2f} s simulated in {r['wall_s']:.2f} s wall = "
              f"{r['rtf']:.1f}x real time (best of {repeats}; median {r['rtf_median']:.1f}x); "
              f"{r['racket_hits']}/{r['balls']} balls hit "
              f"(peak racket speed {r['peak_racket_speed']:.1f} m/s)", flush=True)
    floor, floor_median = measure_floor(base, strokes, repeats)
    event = results["event"]
    print(f"no ball  : {floor:.1f}x real time (best of {repeats}; median {floor_median:.1f}x; the "
          f"plant and controller alone: event mode's ceiling; event mode reaches "
          f"{event['rtf'] / floor:.0%} of it, {event['rtf_median'] / floor_median:.0%} by the "
          f"medians)", flush=True)
    return {"event_rtf": round(results["event"]["rtf"], 2),
            "event_rtf_median": round(results["event"]["rtf_median"], 2),
            "compliant_rtf": round(results["compliant"]["rtf"], 2),
            "compliant_rtf_median": round(results["compliant"]["rtf_median"], 2),
            "event_hits": results["event"]["racket_hits"],
            "compliant_hits": results["compliant"]["racket_hits"],
            "balls": results["event"]["balls"],
            "no_ball_rtf": round(floor, 2),
            "no_ball_rtf_median": round(floor_median, 2),
            "event_over_no_ball": round(results["event"]["rtf"] / floor, 3),
            "event_over_no_ball_median": round(results["event"]["rtf_median"] / floor_median, 3),
            "repeats": repeats}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a run of well under a minute")
    parser.add_argument("--strokes", type=int, default=None, help="strokes (balls) per mode")
    parser.add_argument("--repeats", type=int, default=3,
                        help="timed runs per mode (best and median reported)")
    add_scenario_argument(parser)
    args = parser.parse_args()
    print(json.dumps(run(quick=args.quick, strokes=args.strokes, repeats=args.repeats,
                         world=scenario_or_default(args.scenario).world)))


if __name__ == "__main__":
    main()
