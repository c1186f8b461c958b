"""How fast `tabletennis evaluate` plays serves: per serve on one worker, a minute's serves on two, the
whole loop's real-time factor, and where one worker's time goes.

    .venv/bin/python benchmarks/evaluate_speed.py [--quick] [--serves N] [--scenario FILE.yaml]
                                                  [--player biomimetic|adaptive|momp]
                                                  [--library FILE.npz]

The episodes are the evaluation's own (evaluation/episode.py, noisy perception unless the scenario says
otherwise). `wall_s_per_serve`: one worker, after its session is built; `serves_per_minute_2_workers`:
a two-worker batch (evaluation/batch.py) from its start, the workers' start-up included;
`loop_real_time_factor`: simulated seconds per wall second on one worker. Shares of one worker's wall
time (cProfile over the same episodes; the profiler's own overhead is spread over the Python parts,
so they read high: for 12 biomimetic serves a sampling profiler, py-spy, gave the stage machine
50 % where cProfile gives 66 %; benchmarks/README.md):
`share_world` (the plant's step and the event engine: Drake's AdvanceTo and tabletennis.world /
tabletennis.ball), `share_perception`, `share_stage_machine` (the stage machine and the planner it
calls; `share_adaptive_stage_machine` for the adaptive player's), `share_controller` (the inverse-dynamics controller, C++ inside the plant's step: its torque
evaluated alone, times one evaluation per plant step), `share_launcher` (solving each serve), and for
the learned player `share_momp` (its stage machine, with the planner and the mixture's checks it
calls) and `share_dmp_source` (the DmpSource's updates); `share_audit`: the reachability audit of
the serves not hit (evaluation/audit.py, after each such serve; EpisodeConfig.audit turns it off).
Goal (issue): 1000 serves with noisy perception in under 3 minutes with 2 workers (>= 333 a minute).

The floor under those figures, what a serve costs before anything is planned:
`world_only_real_time_factor` (the world alone: plant, motors and event engine, no player, the arm
held at the waiting posture by a constant gravity torque, the ball parked) and
`idle_loop_real_time_factor` (the whole closed loop of the player with no ball in play: the stage
machine's 2 ms updates, the controller, the camera and the filter at 60 Hz, the episode's logs);
`serve_floor_s` = `sim_s_per_serve` / the idle loop's factor, and `goal_s_per_serve` the one-worker
time a serve may take for the goal (two workers, 333 a minute).
"""

from __future__ import annotations

import argparse
import cProfile
import dataclasses
import json
import pstats
import tempfile
import time
from pathlib import Path

import numpy as np

from tabletennis.evaluation.batch import run_batch
from tabletennis.evaluation.episode import Session
from tabletennis.scenario import Scenario, add_scenario_argument, scenario_or_default

#: The Drake callbacks (and the launcher's entry point) whose inclusive time is each part's share:
#: (file suffix, function names); the world is the rest (the plant's step, the event engine, Drake).
_ENTRIES = {
    "stage_machine": ("planning/stage_machine.py", {"_update", "_initialize", "_calc_desired_state",
                                                    "_calc_desired_acceleration", "_calc_stage",
                                                    "_calc_planned_hit", "_calc_refusals"}),
    # The adaptive player's stage machine overrides the update (and calls the planner from it).
    "adaptive_stage_machine": ("planning/adaptive.py", {"_update"}),
    "momp": ("planning/momp.py", {"_update", "_initialize"}),
    "dmp_source": ("primitives/dmp_source.py", {"_update"}),
    "perception": ("perception/", {"_update", "calc", "_calc_p", "_calc_t", "_calc_valid",
                                   "_calc_kind"}),
    "launcher": ("world/launcher.py", {"serve"}),
    # The reachability audit of each serve not hit (evaluation/audit.py): the evaluation's own
    # diagnosis, after the serve (EpisodeConfig.audit); counted in the world's share before.
    "audit": ("evaluation/audit.py", {"audit_serve"}),
}


def _shares(stats: pstats.Stats, total: float) -> dict[str, float]:
    """Wall-time shares: each part's entry points' inclusive time over the total (module docstring)."""
    out = {k: 0.0 for k in _ENTRIES}
    for (path, _, name), (_, _, _, ct, _) in stats.stats.items():
        for part, (suffix, names) in _ENTRIES.items():
            if suffix in path and name in names:
                out[part] += ct
    out["world"] = max(0.0, total - sum(out.values()))
    return {k: v / total for k, v in out.items()}


def _controller_us(session: Session) -> float:
    """The controller's torque evaluated alone on the session's context [us per evaluation]."""
    ctrl = session.player.controller.controller
    ctx = ctrl.CreateDefaultContext()
    q = session.player.waiting_posture
    x = np.concatenate([q, np.zeros(7)])
    ctrl.GetInputPort("desired_state").FixValue(ctx, x)
    ctrl.GetInputPort("desired_acceleration").FixValue(ctx, np.zeros(7))
    measured = ctrl.GetInputPort("estimated_state")
    port = ctrl.GetOutputPort("torque")
    n = 2000
    states = [x + 1e-4 * k for k in range(n)]   # a new input each time: no cached result
    t0 = time.perf_counter()
    for xk in states:
        measured.FixValue(ctx, xk)
        port.Eval(ctx)
    return 1e6 * (time.perf_counter() - t0) / n


def _real_time_factors(session: Session, scenario: Scenario, seconds: float = 1.0
                       ) -> tuple[float, float]:
    """(world alone, idle closed loop): simulated seconds per wall second (module docstring)."""
    from pydrake.systems.primitives import ConstantVectorSource

    from tabletennis.world.world import World

    def timed(world) -> float:
        world.advance_to(world.time + 0.1)   # past the start's transients
        t0 = time.perf_counter()
        world.advance_to(world.time + seconds)
        return seconds / (time.perf_counter() - t0)

    q = np.asarray(session.player.waiting_posture, dtype=float)
    world = World(scenario.world)
    ctx = world.plant.CreateDefaultContext()
    world.plant.SetPositions(ctx, world.handles.wam, q)
    tau_g = -world.plant.CalcGravityGeneralizedForces(ctx)
    arm = world.plant.GetVelocitiesFromArray(world.handles.wam, tau_g)
    hold = world.builder.AddSystem(ConstantVectorSource(arm))
    world.builder.Connect(hold.get_output_port(), world.arm_actuation_input)
    world.finalize(q)
    alone = timed(world)
    session.world.reset(q)
    return alone, timed(session.world)


def run(*, serves: int = 40, scenario: Scenario | None = None, player: str = "biomimetic",
        verbose: bool = True) -> dict:
    scenario = scenario or Scenario()
    session = Session(scenario, player=player)
    session.run(0)   # warm up (first solves, caches)
    t0 = time.perf_counter()
    rows = [session.run(k) for k in range(1, serves + 1)]
    wall = time.perf_counter() - t0
    sim = sum(r["sim_s"] for r in rows)
    profile = cProfile.Profile()
    prof_n = max(5, serves // 4)
    t0 = time.perf_counter()
    profile.enable()
    prof_rows = [session.run(k) for k in range(serves + 1, serves + 1 + prof_n)]
    profile.disable()
    prof_wall = time.perf_counter() - t0
    shares = _shares(pstats.Stats(profile), prof_wall)
    steps = sum(r["sim_s"] for r in prof_rows) / session.log_period
    controller = _controller_us(session) * 1e-6 * steps / prof_wall
    shares["world"] = max(0.0, shares["world"] - controller)
    shares["controller"] = controller
    world_rtf, idle_rtf = _real_time_factors(session, scenario)
    with tempfile.TemporaryDirectory() as tmp:
        n2 = serves
        t0 = time.perf_counter()
        run_batch(scenario, balls=n2, workers=2, out=Path(tmp) / "b", player=player)
        wall2 = time.perf_counter() - t0
    out = {"wall_s_per_serve": wall / serves,
           "serves_per_minute_2_workers": 60.0 * n2 / wall2,
           "loop_real_time_factor": sim / wall,
           "sim_s_per_serve": sim / serves,
           **{f"share_{k}": round(v, 3) for k, v in shares.items()},
           "world_only_real_time_factor": world_rtf,
           "idle_loop_real_time_factor": idle_rtf,
           "serve_floor_s": sim / serves / idle_rtf,
           "goal_s_per_serve": 2 * 60.0 / 333.0,
           "serves": serves, "hit_rate": float(np.mean([r["result"] == "hit" for r in rows])),
           "goal_serves_per_minute": 333.0}
    if verbose:
        print(f"{serves} serves on one worker: {out['wall_s_per_serve']:.3f} s each "
              f"({out['sim_s_per_serve']:.2f} s simulated, {out['loop_real_time_factor']:.1f}x "
              f"real time); two workers: {out['serves_per_minute_2_workers']:.0f} serves a minute "
              f"(goal 333)")
        print(f"floor: the world alone {world_rtf:.1f}x real time, the idle loop {idle_rtf:.1f}x: "
              f"{out['serve_floor_s']:.2f} s a serve before any planning, against the goal's "
              f"{out['goal_s_per_serve']:.2f} s")
        print("shares of one worker's time: " + ", ".join(
            f"{k} {100 * v:.0f} %" for k, v in sorted(shares.items(), key=lambda kv: -kv[1])))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="10 serves (under a minute)")
    parser.add_argument("--serves", type=int, default=None)
    parser.add_argument("--player", default="biomimetic")
    parser.add_argument("--library", type=Path, default=None,
                        help="the momp player's movement library (tabletennis record-demos)")
    add_scenario_argument(parser)
    args = parser.parse_args()
    serves = args.serves or (10 if args.quick else 40)
    scenario = scenario_or_default(args.scenario)
    if args.library is not None:
        scenario = dataclasses.replace(scenario, momp=dataclasses.replace(
            scenario.momp, library=str(args.library.resolve())))
    if args.player == "momp" and scenario.momp.library is None:
        parser.error("argument --library: the momp player needs a movement library")
    print(json.dumps(run(serves=serves, scenario=scenario, player=args.player)))


if __name__ == "__main__":
    main()
