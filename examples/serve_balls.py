"""Serve balls at an idle arm: where each ball bounced, and a Meshcat recording as one HTML file.

    python examples/serve_balls.py --serves 6 --out out/serve_balls.html [--mode compliant]
                                   [--scenario scenarios/thesis_chapter2.yaml] [--seed S]

The arm holds its ready posture under inverse-dynamics control while the launcher serves seeded random
balls over the thesis's 2 m x 0.75 m area at the robot's end of the table. For each serve the script
prints the bounce the launcher asked for and the one the world produced, and the crossing of the
robot's end plane; the recording is a self-contained HTML file that plays offline in a browser.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from pathlib import Path

import numpy as np
from pydrake.geometry import Meshcat

from tabletennis.ball.model import BallState, PlaneCrossing
from tabletennis.control.controller import add_arm_controller, hold_posture
from tabletennis.planning.strokes import READY
from tabletennis.scenario import Scenario, load_scenario
from tabletennis.world.config import ImpactMode
from tabletennis.world.launcher import Launcher
from tabletennis.world.world import World

AFTER_LAST = 1.2   # s simulated after the last ball crosses the robot's end


def build(scenario: Scenario, meshcat: Meshcat | None = None) -> World:
    """The closed loop: the world, and the controller holding the arm at READY."""
    world = World(scenario.world, meshcat=meshcat)
    hold_posture(world.builder, add_arm_controller(world.builder, world, scenario.controller),
                 READY)
    world.finalize()
    world.set_arm_state(READY)
    return world


def run(*, serves: int = 6, mode: str | None = None, seed: int | None = None,
        scenario: Scenario | None = None, out: Path | None = None, verbose: bool = True) -> dict:
    """Simulates `serves` serves of `scenario` (the thesis's chapter-2 defaults if None), its impact
    mode and seed replaced by `mode` and `seed` if given; returns a summary dict (and writes the
    recording to `out`)."""
    if serves < 1:
        raise ValueError(f"serves must be at least 1, got {serves}")
    scenario = scenario or Scenario()
    if seed is not None:
        scenario = scenario.with_seed(seed)
    if mode is not None:
        scenario = dataclasses.replace(
            scenario, world=dataclasses.replace(scenario.world, mode=ImpactMode(mode)))
    config = scenario.world
    mode, seed = config.mode.value, scenario.seed
    meshcat = Meshcat() if out is not None else None
    if meshcat is not None:
        # From beside and behind the robot, looking down the table towards the launcher.
        meshcat.SetCameraPose(np.array([2.2, 1.4, 0.4]), np.array([0.0, -1.2, -0.9]))
    world = build(scenario, meshcat)

    launcher = Launcher(scenario.launcher, model=world.ball_model)
    plan = launcher.serves(serves)
    for s in plan:
        world.schedule_launch(s.launch)
    if world.visualizer is not None:
        world.visualizer.StartRecording()

    end_plane = PlaneCrossing("robot_end", 1, config.scene.y_robot_end)
    model = world.ball_model
    rows = []
    wall0 = time.perf_counter()
    for k, s in enumerate(plan):
        t_next = plan[k + 1].t_launch if k + 1 < len(plan) else s.t_cross + AFTER_LAST
        world.advance_to(t_next - 1e-6)
        impacts = [i for i in world.impacts if s.t_launch - 1e-9 <= i.t < t_next]
        bounce = next((i for i in impacts if i.surface == "table"), None)
        row = {"serve": k, "t_launch": round(s.t_launch, 4),
               "asked_bounce": np.round(s.p_WBounce, 4).tolist(),
               "bounce": None if bounce is None else np.round(bounce.p, 4).tolist(),
               "bounce_error_mm": None, "crossing": None,
               "impacts": [i.surface for i in impacts]}
        if bounce is not None:
            row["bounce_error_mm"] = round(1e3 * float(np.linalg.norm(bounce.p - s.p_WBounce)), 3)
            after = BallState.make(bounce.t, bounce.p, bounce.v_after, bounce.w_after)
            cross = model.simulate(after, after.t + 1.0, planes=(end_plane,),
                                   stop_on=("robot_end",), max_impacts=1).crossings
            if cross:
                row["crossing"] = np.round(cross[0].p, 4).tolist()
        rows.append(row)
        if verbose:
            where = ("no bounce" if bounce is None else
                     f"bounced at ({bounce.p[0]:+.3f}, {bounce.p[1]:+.3f}) m, "
                     f"{row['bounce_error_mm']:.2f} mm from the launcher's prediction")
            print(f"serve {k + 1}/{len(plan)} at t = {s.t_launch:5.2f} s: {where}; "
                  f"impacts: {', '.join(row['impacts']) or 'none'}", flush=True)
    wall = time.perf_counter() - wall0

    summary = {"mode": mode, "seed": seed, "serves": len(plan),
               "bounced_on_robot_half": sum(
                   1 for r in rows if r["bounce"] is not None
                   and config.scene.on_robot_half(np.array(r["bounce"]))),
               "max_bounce_error_mm": max((r["bounce_error_mm"] or 0.0) for r in rows),
               "simulated_s": round(world.time, 3), "wall_s": round(wall, 3),
               "rows": rows}
    if out is not None:
        world.visualizer.StopRecording()
        world.visualizer.PublishRecording()
        out = Path(out)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(meshcat.StaticHtml())
        summary["recording"] = str(out)
    if verbose:
        print(f"{summary['bounced_on_robot_half']}/{summary['serves']} serves bounced on the "
              f"robot's half; largest bounce error {summary['max_bounce_error_mm']:.2f} mm; "
              f"{summary['simulated_s']:.1f} s simulated in {summary['wall_s']:.1f} s ({mode} mode)")
        if out is not None:
            print(f"recording: {out} (open it in a browser)")
    return summary


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--serves", type=int, default=6)
    parser.add_argument("--scenario", type=Path, default=None,
                        help="a scenario YAML file (default: the thesis's chapter-2 setup)")
    parser.add_argument("--mode", choices=[m.value for m in ImpactMode], default=None,
                        help="the impact mode (default: the scenario's)")
    parser.add_argument("--seed", type=int, default=None, help="the seed (default: the scenario's)")
    parser.add_argument("--out", type=Path, default=Path("out/serve_balls.html"),
                        help="where to write the HTML recording")
    parser.add_argument("--no-recording", action="store_true")
    args = parser.parse_args()
    scenario = load_scenario(args.scenario) if args.scenario is not None else None
    summary = run(serves=args.serves, mode=args.mode, seed=args.seed, scenario=scenario,
                  out=None if args.no_recording else args.out)
    print(json.dumps({k: v for k, v in summary.items() if k != "rows"}))


if __name__ == "__main__":
    main()
