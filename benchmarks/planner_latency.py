"""Latency and accuracy of the biomimetic planner's hit solve over the hitting plane.

A seeded grid of hitting points covering the hitting plane (HittingPlaneConfig: x in [-0.9, 0.9],
z in [-0.85, -0.15] at y = -0.15), each with a seeded incoming velocity (vx U[-0.5, 0.5], vy U[3.5, 5.5],
vz U[-1.5, 0.5] m/s: balls after their bounce, flying towards the robot) and a target and net height from
the default UniformStrategy. Per point:

  * vhp: the virtual hitting point solve (ballistic system + shooting with the full ball model), timed;
    its return is flown again with the reference model (table and net as surfaces) and the landing and
    net-height errors measured there;
  * ik: the comfort-posture IK of the region's stroke, first cold (from the comfort posture, then the
    other strokes' comfort postures if SNOPT fails, as the planner does), then
    warm-started from that solution for the hitting point moved by 1 cm (the stage machine's re-plan);
    the warm solves are the timed figure (the design goal: median under 3 ms with SNOPT);
  * reachability: whether ANY posture puts the blade there with that normal inside the joint limits and
    clear of the table (the same IK without the comfort cost's influence, from 20 seeded random
    starts); ik_success_rate = successes of the planner's IK / reachable points;
  * the hit's joint speeds (weighted pseudo-inverse) against the WAM's limits: reported as
    velocity_refused (points whose IK succeeded but whose racket speed the arm cannot reach).

With `--serves N` (default 20, 6 with --quick; 0 skips it) it also runs the closed loop: the world
in event mode, the inverse-dynamics controller and the StageMachine, fed by the OraclePredictor (the
reference model's crossing of the hitting plane, shown from launch: no perception error), for N
seeded launcher serves over the thesis's 2 m x 0.75 m serve area; it counts racket hits, returns
(the first impact after the hit is the table on the opponent's half) and refusals (a ball crossing
outside the hitting plane's accepted area is refused), and the landing error of the returns against
their planned targets; rates are given per serve crossing inside that area. `--perception` runs the
same batch a second time with tabletennis.perception's camera, EKF and HittingPlanePredictor in the
loop (`add_perception`; the prediction then arrives later, is noisy and moves at 60 Hz, and the
stage machine re-plans on it), under "closed_loop_perception".

    .venv/bin/python benchmarks/planner_latency.py [--quick] [--nx NX] [--nz NZ] [--seed S]
                                                   [--serves N] [--perception]
                                                   [--scenario FILE.yaml]

Last line JSON: {"vhp_ms", "ik_median_ms", "ik_p90_ms", "ik_success_rate", "landing_error_cm",
"net_error_cm", ..., "closed_loop": {...}}; vhp_ms is the median solve time, the errors are the
largest over the grid.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time

import numpy as np

from tabletennis.ball.model import BallModel, BallState, PlaneCrossing
from tabletennis.errors import NoHitSolution
from tabletennis.planning.hitting_point import solve_hit
from tabletennis.planning.ik import HittingIK
from tabletennis.planning.planner import restart_guesses
from tabletennis.planning.strategy import UniformStrategy
from tabletennis.planning.strokes import stroke_for
from tabletennis.scenario import Scenario, add_scenario_argument, scenario_or_default


def _reachable(ik: HittingIK, p, n, rng, starts: int = 20) -> bool:
    for _ in range(starts):
        guess = rng.uniform(ik.q_lo, ik.q_hi)
        if ik.solve(p, n, guess, guess).success:   # comfort = the guess: any posture will do
            return True
    return False


def run(*, nx: int = 13, nz: int = 8, seed: int = 0, scenario: Scenario | None = None,
        verbose: bool = True) -> dict:
    """seed: the grid's velocities and the strategy's draws (as in earlier versions)."""
    scenario = scenario or Scenario()
    plane = scenario.planner.plane
    model = BallModel.from_world(scenario.world)
    scene = model.scene
    ik = HittingIK(scenario.planner.ik, scene=scene)
    strategy = UniformStrategy(dataclasses.replace(scenario.planner.strategy, seed=seed),
                               scene=scene)
    rng = np.random.default_rng(seed)
    vhp_ms, cold_ms, warm_ms, land_err, net_err = [], [], [], [], []
    reachable = successes = velocity_refused = no_return = 0
    k = 0
    for x in np.linspace(*plane.x_range, nx):
        for z in np.linspace(*plane.z_range, nz):
            k += 1
            p = np.array([x, plane.y, z])
            i = np.array([rng.uniform(-0.5, 0.5), rng.uniform(3.5, 5.5), rng.uniform(-1.5, 0.5)])
            target = strategy.choose(k)
            t0 = time.perf_counter()
            try:
                sol = solve_hit(p, i, target, model, scenario.planner.hit)
            except NoHitSolution:
                no_return += 1
                continue
            vhp_ms.append(1e3 * (time.perf_counter() - t0))
            res = model.simulate(BallState.make(0.0, p, sol.v_WOut), 2.0,
                                 surfaces=("table", "net"),
                                 planes=(PlaneCrossing("net", 1, scene.y_net),), max_impacts=1)
            land_err.append(np.linalg.norm(res.impacts[0].p[:2] - target.p_WTarget[:2])
                            if res.impacts and res.impacts[0].surface == "table" else np.inf)
            net_err.append(abs(res.crossings[0].p[2] - target.z_net) if res.crossings else np.inf)

            stroke = stroke_for(p)
            n = sol.n_WRacket
            t0 = time.perf_counter()
            cold = ik.solve_from(p, n, stroke.comfort, restart_guesses(stroke.kind))
            cold_ms.append(1e3 * (time.perf_counter() - t0))
            ok = cold.success
            if ok:
                p2 = p + np.array([0.01, 0.0, 0.01 if z < plane.z_range[1] - 0.01 else -0.01])
                t0 = time.perf_counter()
                warm = ik.solve(p2, n, stroke.comfort, cold.q)
                warm_ms.append(1e3 * (time.perf_counter() - t0))
                ok = warm.success
                if ok and not ik.check(cold.q, p, n, sol.v_WRacket).success:
                    velocity_refused += 1
            is_reachable = ok or _reachable(ik, p, n, rng)
            reachable += is_reachable
            successes += ok and is_reachable
            if verbose and not ok:
                print(f"  IK failed at x={x:+.2f} z={z:+.2f} (reachable: {is_reachable}): "
                      f"{cold.reason}")
    out = {
        "vhp_ms": float(np.median(vhp_ms)),
        "vhp_p90_ms": float(np.percentile(vhp_ms, 90)),
        "ik_median_ms": float(np.median(warm_ms)),
        "ik_p90_ms": float(np.percentile(warm_ms, 90)),
        "ik_cold_median_ms": float(np.median(cold_ms)),
        "ik_success_rate": successes / max(reachable, 1),
        "landing_error_cm": 100.0 * float(np.max(land_err)),
        "net_error_cm": 100.0 * float(np.max(net_err)),
        "points": nx * nz,
        "no_return": no_return,
        "reachable": reachable,
        "velocity_refused": velocity_refused,
    }
    if verbose:
        print(f"{nx * nz} hitting points, {no_return} without a return, {reachable} reachable; "
              f"vhp median {out['vhp_ms']:.1f} ms; IK warm median {out['ik_median_ms']:.2f} ms "
              f"(p90 {out['ik_p90_ms']:.2f}), cold median {out['ik_cold_median_ms']:.2f} ms; "
              f"IK success {out['ik_success_rate']:.3f}; {velocity_refused} refused for joint "
              f"speed; worst landing {out['landing_error_cm']:.2f} cm, net "
              f"{out['net_error_cm']:.2f} cm")
    return out


def closed_loop(*, serves: int = 20, seed: int = 0, perception: bool = False,
                scenario: Scenario | None = None, verbose: bool = True) -> dict:
    """The closed-loop batch of the module docstring (perception: the camera, EKF and predictor of
    tabletennis.perception feed the stage machine instead of the oracle). seed: the launcher's; the
    camera's and the strategy's are 0 (as in earlier versions of this benchmark)."""
    from pydrake.systems.primitives import LogVectorOutput

    from tabletennis.control.controller import add_arm_controller
    from tabletennis.planning.strokes import READY
    from tabletennis.planning.oracle import OraclePredictor, predict_crossing
    from tabletennis.planning.planner import PLANNED_HIT_LAYOUT, HitPlanner
    from tabletennis.planning.stage_machine import StageMachine
    from tabletennis.world.launcher import Launcher
    from tabletennis.world.world import World

    scenario = scenario or Scenario()
    scene = scenario.world.scene
    plane = scenario.planner.plane
    world = World(scenario.world)
    model = world.ball_model
    plan = Launcher(dataclasses.replace(scenario.launcher, seed=seed),
                    model=model).serves(serves)
    windows = [predict_crossing(s.launch, model, plane) for s in plan]
    windows = [w for w in windows if w is not None]
    b = world.builder
    ctrl = add_arm_controller(b, world, scenario.controller)
    if perception:
        from tabletennis.perception.pipeline import add_perception

        p_config = dataclasses.replace(scenario.perception, vision=dataclasses.replace(
            scenario.perception.vision, seed=0))
        source = add_perception(b, world, p_config, plane=plane).predictor
    else:
        source = b.AddSystem(OraclePredictor(windows))
    planner_config = dataclasses.replace(scenario.planner, strategy=dataclasses.replace(
        scenario.planner.strategy, seed=0))
    sm = b.AddSystem(StageMachine(HitPlanner(planner_config, model=model),
                                  planner_config.stages))
    for name in ("valid", "t_hit", "p_WHit", "v_WHit"):
        b.Connect(source.GetOutputPort(name), sm.GetInputPort(name))
    b.Connect(world.arm_state_output, sm.arm_state_input)
    b.Connect(sm.desired_state_output, ctrl.desired_state_input)
    b.Connect(sm.desired_acceleration_output, ctrl.desired_acceleration_input)
    log = LogVectorOutput(sm.planned_hit_output, b, publish_period=0.002)
    world.finalize(READY)
    for s in plan:
        world.schedule_launch(s.launch)
    t0 = time.perf_counter()
    world.advance_to(max(w.t_hit for w in windows) + 1.0)
    wall = time.perf_counter() - t0
    data = log.FindLog(world.simulator.get_context())
    times, planned = data.sample_times(), data.data()
    impacts = world.impacts
    hits = returns = 0
    landing = []
    for w in windows:
        ks = [k for k, imp in enumerate(impacts)
              if imp.surface == "racket" and abs(imp.t - w.t_hit) < 0.05]
        if not ks:
            if verbose and plane.contains(w.p_WHit):
                print(f"  no hit of the ball crossing at {np.round(w.p_WHit, 3)}, t={w.t_hit:.3f} s")
            continue
        hits += 1
        k = ks[0]
        nxt = impacts[k + 1] if k + 1 < len(impacts) else None
        if nxt is not None and nxt.surface == "table" and scene.on_opponent_half(nxt.p):
            returns += 1
            j = int(np.searchsorted(times, impacts[k].t)) - 1
            target = planned[PLANNED_HIT_LAYOUT["p_WTarget"], max(j, 0)]
            landing.append(float(np.linalg.norm(nxt.p[:2] - target[:2])))
    final_plan = sm.plan(sm.GetMyContextFromRoot(world.simulator.get_context()))
    refusals = final_plan.refusals
    if verbose:
        for t, reason in final_plan.refused:
            print(f"  refused at t={t:.3f} s: {reason[:160]}")
    in_plane = int(sum(bool(plane.contains(w.p_WHit)) for w in windows))
    out = {"source": "perception" if perception else "oracle",
           "serves": len(windows), "in_plane": in_plane, "hits": hits, "returns": returns,
           "hit_rate_in_plane": hits / max(in_plane, 1),
           "return_rate_in_plane": returns / max(in_plane, 1),
           "hit_rate": hits / max(len(windows), 1), "return_rate": returns / max(len(windows), 1),
           "landing_error_cm_median": 100 * float(np.median(landing)) if landing else None,
           "landing_error_cm_p90": 100 * float(np.percentile(landing, 90)) if landing else None,
           "refusals": refusals, "replans": final_plan.replans, "wall_s": wall}
    if verbose:
        print(f"closed loop: {len(windows)} serves ({in_plane} cross the hitting plane's accepted "
              f"area), {hits} hit, {returns} returned to the "
              f"opponent's court, {refusals} refusals; landing error median "
              f"{out['landing_error_cm_median']} cm; {wall:.1f} s wall")
    return out


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a 7 x 5 grid (well under a minute)")
    ap.add_argument("--nx", type=int, default=13)
    ap.add_argument("--nz", type=int, default=8)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--serves", type=int, default=None, help="closed-loop serves (0: none)")
    ap.add_argument("--perception", action="store_true",
                    help="also run the closed loop with the perception chain instead of the oracle")
    add_scenario_argument(ap)
    args = ap.parse_args(argv)
    scenario = scenario_or_default(args.scenario)
    nx, nz = (7, 5) if args.quick else (args.nx, args.nz)
    serves = args.serves if args.serves is not None else (6 if args.quick else 20)
    out = run(nx=nx, nz=nz, seed=args.seed, scenario=scenario)
    if serves > 0:
        out["closed_loop"] = closed_loop(serves=serves, seed=args.seed, scenario=scenario)
        if args.perception:
            out["closed_loop_perception"] = closed_loop(serves=serves, seed=args.seed,
                                                        perception=True, scenario=scenario)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
