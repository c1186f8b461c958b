"""The thesis's Table 2.2 in simulation: how far the spin-free ball model is off 200 ms after a bounce.

Thesis section 2.4.2: "we first estimated the velocity of the ball at the bouncing point using the
EKF. The trajectory of the ball was then precomputed for 200 ms using the dynamics model", and the
RMSE against the observed ball 200 ms after the bounce is reported per axis for human games and
launcher serves with extreme top-, side- and underspin (Table 2.2).

Here: a world with Magnus lift ON, launcher serves of each spin kind (none, top, back, side) at
`--spin-rate` rad/s (default 150 rad/s, about 24 rev/s: a ball gun's heavy spin), the perception
chain (60 Hz camera with its default noise, the EKF, whose model is spin-free by design). For each
serve the EKF estimate of the last frame before the bounce is flown with the spin-free reference
model (thesis Eq. 2.1 + the bounce law) to 200 ms after the world's bounce and compared with the
plant's ball then (the ground truth the thesis did not have; it compared with vision). The arm holds
a posture clear of the balls.

Two impact laws in the world (WorldConfig.impacts.law): `thesis` (the world's default: the bounce
leaves spin untouched, so only Magnus lift in flight separates the world from the filter's model)
and `rigid_sphere` (spin couples into the bounce through friction, as on a real table, which is
where the thesis's large topspin error comes from). The spin-free hit-point check is reported
too: the prediction 300 ms before the ball reaches the hitting plane against the plant's crossing,
in the spin-free world (no Magnus); the design goal is a worst hit-point error under 2 cm and a
worst t_hit error under 10 ms.

    python benchmarks/prediction_accuracy.py [--quick] [--serves N] [--spin-rate W] [--seed S]

Last line JSON: {"rmse_cm": {kind: {"x", "y", "z"}}, "rmse_cm_rigid_sphere": {...} (full run only),
"hit_point_error_cm_300ms": mean, "hit_point_error_cm_300ms_max", "hit_time_error_ms_300ms_max",
...}.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time

import numpy as np

from tabletennis.ball.model import BallState, PlaneCrossing
from tabletennis.ball.params import ImpactLaw
from tabletennis.ball.spin import SpinKind
from tabletennis.control.controller import add_arm_controller, hold_posture
from tabletennis.evaluation.calibration import ARM_ASIDE, true_plane_crossing
from tabletennis.perception.pipeline import add_perception
from tabletennis.planning.strokes import READY
from tabletennis.scenario import Scenario, add_scenario_argument, scenario_or_default
from tabletennis.world.launcher import Launcher
from tabletennis.world.world import World

#: Thesis Table 2.2 (cm, RMSE 200 ms after the bounce). Its caption calls y the side direction and x
#: the long side, but its text puts the sidespin error "in the x direction, that is, the direction
#: along the net" and the topspin error in y: that reading is our frame's (x along the net).
THESIS_TABLE_2_2 = {
    "human (cooperative)": (3.43, 3.59, 3.19),
    "human (competitive)": (4.03, 10.54, 2.58),
    "top": (2.01, 38.58, 6.22),
    "side": (17.79, 4.63, 2.79),
    "back": (1.17, 9.84, 4.90),
}
KINDS = (SpinKind.NONE, SpinKind.TOP, SpinKind.BACK, SpinKind.SIDE)
AFTER_BOUNCE = 0.2      # s
LEAD = 0.3              # s before the hitting plane


def _world(scenario: Scenario, posture):
    world = World(scenario.world)
    hold_posture(world.builder, add_arm_controller(world.builder, world, scenario.controller),
                 posture)
    # The camera's noise as in earlier versions of this benchmark (VisionConfig's seed 0), so that
    # its figures compare across them.
    perception = dataclasses.replace(scenario.perception, vision=dataclasses.replace(
        scenario.perception.vision, seed=0))
    chain = add_perception(world.builder, world, perception, plane=scenario.planner.plane)
    world.finalize()
    world.set_arm_state(posture)
    return world, chain


def _launcher(scenario: Scenario, world: World, seed: int, kind: SpinKind,
              rate: float) -> Launcher:
    """The scenario's launcher with this benchmark's serves (the chapter-3 area, 1.6-2 s apart)."""
    config = dataclasses.replace(scenario.launcher, seed=seed, spin=kind,
                                 spin_rate=0.0 if kind is SpinKind.NONE else rate,
                                 target_size=(1.1, 0.3), serve_interval=(1.6, 2.0))
    return Launcher(config, model=world.ball_model)


def _with_world(scenario: Scenario, **changes) -> Scenario:
    return dataclasses.replace(scenario, world=dataclasses.replace(scenario.world, **changes))


def after_bounce_errors(*, scenario: Scenario, kind: SpinKind, law: ImpactLaw, serves: int,
                        rate: float, seed: int) -> np.ndarray:
    """(serves, 3) errors [m] of the spin-free model's position 200 ms after the bounce."""
    w = scenario.world
    scenario = _with_world(scenario, ball=dataclasses.replace(w.ball, magnus=True),
                           impacts=dataclasses.replace(w.impacts, law=law))
    world, chain = _world(scenario, ARM_ASIDE)
    # The filter's own model: spin-free flight, the thesis's bounce law.
    model = world.ball_model.variant(max_step=1e-3, magnus=False)
    model = type(model)(model.ball, dataclasses.replace(model.impacts, law=ImpactLaw.THESIS),
                        model.scene, max_step=1e-3)
    est = chain.estimator
    ec = est.GetMyContextFromRoot(world.simulator.get_context())
    plan = _launcher(scenario, world, seed, kind, rate).serves(serves)
    for s in plan:
        world.schedule_launch(s.launch)
    errors = []
    for s in plan:
        world.advance_to(s.t_bounce - 1e-3)     # the launcher's prediction of the world's bounce
        x = est.GetOutputPort("x_hat").Eval(ec).copy()
        t_est = est.GetOutputPort("t_estimate").Eval(ec)[0]
        has = est.GetOutputPort("has_track").Eval(ec)[0] > 0.5
        world.advance_to(s.t_bounce + 0.05)
        bounce = next((i for i in world.impacts
                       if i.surface == "table" and i.t > s.t_launch), None)
        if bounce is None or not has or t_est >= bounce.t:
            continue
        world.advance_to(bounce.t + AFTER_BOUNCE)
        truth = world.ball_state_at_now()
        pred = model.simulate(BallState.make(t_est, x[:3], x[3:]), truth.t)
        errors.append(pred.final.p - truth.p)
    return np.array(errors)


def hit_point_errors(*, scenario: Scenario, serves: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Spin-free world: |hit point error| [m] and |t_hit error| [s] 300 ms before the plane."""
    plane = scenario.planner.plane
    world, chain = _world(scenario, READY)
    root = world.simulator.get_context()
    pred = chain.predictor
    pc = pred.GetMyContextFromRoot(root)
    reference = world.ball_model.variant(max_step=1e-3)
    plan = _launcher(scenario, world, seed, SpinKind.NONE, 0.0).serves(serves)
    for s in plan:
        world.schedule_launch(s.launch)
    dp, dt = [], []
    for s in plan:
        t_plane = reference.simulate(s.launch, s.t_launch + 3.0,
                                     planes=(PlaneCrossing("hp", 1, plane.y),),
                                     stop_on=("hp", "floor")).final.t
        world.advance_to(t_plane - LEAD)
        if pred.GetOutputPort("valid").Eval(pc)[0] < 0.5:
            dp.append(np.inf)
            dt.append(np.inf)
            continue
        t_hit = pred.GetOutputPort("t_hit").Eval(pc)[0]
        p_hit = pred.GetOutputPort("p_WHit").Eval(pc).copy()
        t_cross, p_cross = true_plane_crossing(world, plane.y)
        dp.append(float(np.linalg.norm(p_cross - p_hit)))
        dt.append(abs(t_cross - t_hit))
    return np.array(dp), np.array(dt)


def _rmse_cm(errors: np.ndarray) -> dict:
    if len(errors) == 0:
        return {"x": None, "y": None, "z": None, "n": 0}
    r = 100.0 * np.sqrt(np.mean(np.square(errors), axis=0))
    return {"x": round(float(r[0]), 2), "y": round(float(r[1]), 2), "z": round(float(r[2]), 2),
            "n": int(len(errors))}


def _print_table(title: str, rmse: dict) -> None:
    print(f"\n{title}")
    print(f"{'':22s} {'ours x':>8s} {'y':>7s} {'z':>7s}   {'thesis x':>8s} {'y':>7s} {'z':>7s}")
    for name, r in rmse.items():
        th = THESIS_TABLE_2_2.get(name)
        ours = (f"{r['x']:8.2f} {r['y']:7.2f} {r['z']:7.2f}" if r["n"] else f"{'-':>8s}")
        theirs = f"{th[0]:8.2f} {th[1]:7.2f} {th[2]:7.2f}" if th else f"{'-':>8s}"
        print(f"{name + ' (n=' + str(r['n']) + ')':22s} {ours}   {theirs}")
    for name in ("human (cooperative)", "human (competitive)"):
        th = THESIS_TABLE_2_2[name]
        print(f"{name:22s} {'-':>8s} {'':7s} {'':7s}   {th[0]:8.2f} {th[1]:7.2f} {th[2]:7.2f}")


def run(*, quick: bool = False, serves: int | None = None, spin_rate: float = 150.0,
        seed: int = 0, scenario: Scenario | None = None, verbose: bool = True) -> dict:
    """seed: the launcher's (as in earlier versions of this benchmark; the camera's is 0)."""
    n = serves or (3 if quick else 10)
    scenario = scenario or Scenario()
    wall0 = time.perf_counter()
    laws = (ImpactLaw.THESIS,) if quick else (ImpactLaw.THESIS, ImpactLaw.RIGID_SPHERE)
    tables = {}
    for law in laws:
        tables[law] = {k.value: _rmse_cm(after_bounce_errors(scenario=scenario, kind=k, law=law,
                                                              serves=n, rate=spin_rate,
                                                              seed=seed))
                       for k in KINDS}
        if verbose:
            _print_table(f"RMSE [cm] 200 ms after the bounce, world impact law '{law.value}', "
                         f"Magnus on, spin {spin_rate:g} rad/s", tables[law])
    dp, dt = hit_point_errors(scenario=scenario, serves=n if quick else 2 * n, seed=seed)
    out = {"rmse_cm": tables[ImpactLaw.THESIS],
           "hit_point_error_cm_300ms": round(100.0 * float(np.mean(dp)), 3),
           "hit_point_error_cm_300ms_max": round(100.0 * float(np.max(dp)), 3),
           "hit_time_error_ms_300ms_max": round(1e3 * float(np.max(dt)), 3),
           "hit_serves": int(len(dp)), "spin_rate_rad_s": spin_rate, "seed": seed,
           "wall_s": round(time.perf_counter() - wall0, 1)}
    if ImpactLaw.RIGID_SPHERE in tables:
        out["rmse_cm_rigid_sphere"] = tables[ImpactLaw.RIGID_SPHERE]
    if verbose:
        print(f"\nspin-free world, {len(dp)} serves, prediction {LEAD * 1e3:.0f} ms before the "
              f"hitting plane: hit point error mean {out['hit_point_error_cm_300ms']:.2f} cm, max "
              f"{out['hit_point_error_cm_300ms_max']:.2f} cm (goal 2); t_hit error max "
              f"{out['hit_time_error_ms_300ms_max']:.2f} ms (goal 10)")
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="3 serves per kind, thesis law only")
    parser.add_argument("--serves", type=int, default=None, help="serves per spin kind")
    parser.add_argument("--spin-rate", type=float, default=150.0, help="rad/s")
    parser.add_argument("--seed", type=int, default=0, help="the launcher's seed")
    add_scenario_argument(parser)
    args = parser.parse_args()
    print(json.dumps(run(quick=args.quick, serves=args.serves, spin_rate=args.spin_rate,
                         seed=args.seed, scenario=scenario_or_default(args.scenario))))


if __name__ == "__main__":
    main()
