"""Per-frame cost of the ball filter and the hitting-plane predictor (the 60 Hz perception budget).

Seeded serves are flown with the reference model and measured by the camera model (default noise,
dropouts and outliers); every frame of each flight is then run through

  * the BallEstimator's update, called as Drake calls it (a forced discrete update of the system
    alone on fixed input ports: filterpy predict through Eq. 2.1 + bounce with the analytic
    Jacobian, gate, filterpy update), and
  * the HittingPlanePredictor's update on the estimate (the spin-free RK4 rollout to the plane at
    PredictorConfig.max_step, through the bounce), while the ball is before the plane.

    python benchmarks/perception_latency.py [--quick] [--serves N] [--scenario FILE.yaml] [--seed S]

The scenario's world, launcher (on the chapter-3 area, 1.1 m x 0.3 m, unless a scenario file is given)
and perception configs are used; --seed seeds the launcher and the camera (as in earlier versions, so
that figures compare across them).

Prints mean / median / p90 per frame; last line JSON {"ekf_us": ..., "predictor_us": ..., ...}
(means). Goal: ekf_us + predictor_us under 1000 (one 60 Hz frame has 16 667 us).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time

import numpy as np
from pydrake.systems.framework import DiscreteValues

from tabletennis.ball.model import BallModel
from tabletennis.perception.config import CAMERA_PERIOD, VisionConfig
from tabletennis.perception.estimator import BallEstimator
from tabletennis.perception.predictor import HittingPlanePredictor
from tabletennis.perception.vision import MeasurementKind, frame_rng, measure
from tabletennis.scenario import Scenario, add_scenario_argument, load_scenario
from tabletennis.world.launcher import Launcher


def _flight_frames(serve, model: BallModel, camera: VisionConfig, seed: int):
    """(t, z or None) per camera frame from the launch until the ball leaves the view."""
    state, frames = serve.launch, []
    for k in range(120):
        t = serve.t_launch + k * CAMERA_PERIOD
        state = model.simulate(state, t).final
        z, kind = measure(state.p, frame_rng(seed, k), camera)
        if kind is MeasurementKind.OUT_OF_VIEW:
            break
        frames.append((t, None if kind is MeasurementKind.DROPOUT else z))
    return frames


def _timed_update(system, context, values: DiscreteValues) -> float:
    t0 = time.perf_counter()
    system.CalcForcedDiscreteVariableUpdate(context, values)
    dt = time.perf_counter() - t0
    context.SetDiscreteState(values.get_vector(0).get_value())
    return dt


def run(*, quick: bool = False, serves: int | None = None, seed: int = 0,
        predictor_step: float | None = None, scenario: Scenario | None = None,
        verbose: bool = True) -> dict:
    n = serves or (3 if quick else 12)
    if scenario is None:
        scenario = Scenario()
        scenario = dataclasses.replace(
            scenario, launcher=dataclasses.replace(scenario.launcher, target_size=(1.1, 0.3)))
    world_model = BallModel.from_world(scenario.world)
    model = world_model.variant(max_step=1e-3)
    camera = dataclasses.replace(scenario.perception.vision, seed=seed)
    launcher = Launcher(dataclasses.replace(scenario.launcher, seed=seed), model=world_model)
    pconfig = scenario.perception.predictor
    if predictor_step is not None:
        pconfig = dataclasses.replace(pconfig, max_step=predictor_step)
    plane = scenario.planner.plane
    ekf_t, pred_t = [], []
    for s in launcher.serves(n):
        est = BallEstimator(scenario.perception.estimator, model=world_model)
        pred = HittingPlanePredictor(pconfig, model=world_model, plane=plane)
        ec, pc = est.CreateDefaultContext(), pred.CreateDefaultContext()
        ev, pv = est.AllocateDiscreteVariables(), pred.AllocateDiscreteVariables()
        for t, z in _flight_frames(s, model, camera, seed + s.index):
            est.GetInputPort("p_WBall_measured").FixValue(ec, np.full(3, np.nan) if z is None else z)
            est.GetInputPort("t_measured").FixValue(ec, [t])
            est.GetInputPort("measurement_valid").FixValue(ec, [0.0 if z is None else 1.0])
            ec.SetTime(t + est.config.delay)
            ekf_t.append(_timed_update(est, ec, ev))
            x = est.GetOutputPort("x_hat").Eval(ec)
            if est.GetOutputPort("has_track").Eval(ec)[0] < 0.5 or x[1] > plane.y:
                continue
            for name in ("x_hat", "has_track", "t_estimate", "track_id"):
                pred.GetInputPort(name).FixValue(pc, est.GetOutputPort(name).Eval(ec))
            pc.SetTime(t + 2 * est.config.delay)
            pred_t.append(_timed_update(pred, pc, pv))
    e, p = 1e6 * np.array(ekf_t), 1e6 * np.array(pred_t)
    out = {"ekf_us": round(float(e.mean()), 1), "predictor_us": round(float(p.mean()), 1),
           "ekf_us_median": round(float(np.median(e)), 1),
           "ekf_us_p90": round(float(np.percentile(e, 90)), 1),
           "predictor_us_median": round(float(np.median(p)), 1),
           "predictor_us_p90": round(float(np.percentile(p, 90)), 1),
           "predictor_max_step_s": pconfig.max_step,
           "frames": len(ekf_t), "predictions": len(pred_t), "serves": n}
    out["total_us"] = round(out["ekf_us"] + out["predictor_us"], 1)
    if verbose:
        print(f"{n} serves, {len(ekf_t)} filter frames, {len(pred_t)} predictions "
              f"(RK4 step {pconfig.max_step * 1e3:.0f} ms)")
        print(f"filter    mean {out['ekf_us']:7.1f} us  median {out['ekf_us_median']:7.1f}  "
              f"p90 {out['ekf_us_p90']:7.1f}")
        print(f"predictor mean {out['predictor_us']:7.1f} us  median "
              f"{out['predictor_us_median']:7.1f}  p90 {out['predictor_us_p90']:7.1f}")
        print(f"together  {out['total_us']:.1f} us per frame (goal < 1000)")
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a run of a few seconds")
    parser.add_argument("--serves", type=int, default=None)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--predictor-step", type=float, default=None,
                        help="the rollout's RK4 step [s] (default PredictorConfig.max_step)")
    add_scenario_argument(parser)
    args = parser.parse_args()
    scenario = load_scenario(args.scenario) if args.scenario is not None else None
    print(json.dumps(run(quick=args.quick, serves=args.serves, seed=args.seed,
                         predictor_step=args.predictor_step, scenario=scenario)))


if __name__ == "__main__":
    main()
