"""Our hitting DMP (thesis Eq. 3.8) against movement_primitives' DMPWithFinalVelocity, side by side.

Both learn from the same synthetic 7-DoF striking demonstrations (joint positions only, 1 kHz, so each
estimates velocities and accelerations itself), with the same number of basis functions, and both are
run at the same integration step (movement_primitives: dt = int_dt, its Euler step; ours: RK4). For
the demonstrated goal, Fig. 3.4's change (+0.15 rad, +0.4 rad/s) and Table 3.2's random shifts
(pos[-1,1]+vel[-2,2]) we print the final position / velocity errors at T_f (means over joints and
rollouts), the peak |acceleration| over the rollout, and the wall time per rollout (median; goal set
and whole rollout). The last line is one JSON object.

Rows: "ours" is the thesis's form with its LWR fit (Algorithm 4, our default); "ours_ls" the same form
fitted by one global least-squares regression, the kind of fit movement_primitives uses, to separate the
formulation and integrator from the regression; "mp" is movement_primitives at T_f; "mp@T-dt" is it one
step earlier, against the target g_f - dt g-dot_f, with the last step's acceleration left out. (Its
moving target drops its velocity to zero once t > T_f, and its accumulated time 0.5000000000000003 is
past T_f on the last step, so that one step adds a large acceleration and most of its final velocity
error.) Ours is compared with both movement_primitives rows: `ours_lower_errors_than` names, per
row of theirs, whether our position and velocity errors are both lower; `ours_lower_errors_than_both`
and the top-level `..._everywhere` flags need both rows beaten. (Without its last step,
movement_primitives' velocity error is below our LWR fit's at 1 ms steps and at 2 ms for the
demonstrated and Fig. 3.4 goals; its position error stays 10-100x above ours everywhere, and our
least-squares fit is below both of its rows everywhere.)

movement_primitives is a benchmark-only extra (`pip install movement_primitives`, the `bench` extra of
pyproject.toml; version 0.9.1 also needs pytransform3d at import time). Without it the script says so
and prints {"available": false, ...}.

    .venv/bin/python benchmarks/dmp_vs_movement_primitives.py [--quick] [--seed 0]
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from typing import Callable

import numpy as np

from tabletennis.primitives.demos import demonstration_library
from tabletennis.primitives.dmp import DmpConfig, Regression, initial_state, learn_primitive, rollout

RATE_HZ = 1000.0
FIG_3_4_CHANGE = (0.15, 0.4)            # rad, rad/s
RANDOM_POSITION, RANDOM_VELOCITY = (-1.0, 1.0), (-2.0, 2.0)   # Table 3.2's pos[-1,1]+vel[-2,2]
#: movement_primitives at T_f, and one step before it (its last-step artefact left out).
THEIR_ROWS = ("mp", "mp@T-dt")


def _import_movement_primitives():
    try:
        import movement_primitives
        from movement_primitives.dmp import DMPWithFinalVelocity
    except ImportError as e:                        # absent, or a missing dependency of it
        return None, None, str(e)
    return DMPWithFinalVelocity, getattr(movement_primitives, "__version__", "?"), None


class _Theirs:
    """movement_primitives' DMP, driven through its public API only."""

    def __init__(self, cls, demo, n_basis: int, dt: float):
        self.dmp = cls(n_dims=demo.n_dofs, execution_time=demo.duration, dt=dt, int_dt=dt,
                       n_weights_per_dim=n_basis)
        self.dmp.imitate(demo.t, demo.position)
        self.duration, self.dt = demo.duration, dt

    def run(self, goal_position, goal_velocity):
        """Position, velocity (D,) at T_f and at T_f - dt, and the peak |acceleration| with and
        without the last step, of one rollout, stepping its `step` (open_loop returns positions only)."""
        d = self.dmp
        d.configure(goal_y=goal_position, goal_yd=goal_velocity)
        d.reset()
        y, yd = d.start_y.copy(), d.start_yd.copy()
        accelerations = []
        n = int(round(self.duration / self.dt))
        for k in range(n):
            if k == n - 1:
                before = (y.copy(), yd.copy())
            last = yd
            y, yd = d.step(y, yd)
            accelerations.append(float(np.abs((yd - last) / self.dt).max()))   # its Euler step's
        return (y, yd, max(accelerations)), (before[0], before[1], max(accelerations[:-1]))

    def time_rollout(self, goal_position, goal_velocity):
        d = self.dmp
        t0 = time.perf_counter()
        d.configure(goal_y=goal_position, goal_yd=goal_velocity)
        d.open_loop()                                # its fastest whole-rollout call
        return time.perf_counter() - t0


class _Ours:
    def __init__(self, demo, n_basis: int, dt: float, regression: Regression = Regression.LWR):
        self.p = learn_primitive(demo.t, demo.position, config=DmpConfig(
            n_basis=n_basis, time_step=dt, regression=regression))
        self.dt = dt

    def run(self, goal_position, goal_velocity):
        r = rollout(self.p, initial_state(self.p, goal_position=goal_position,
                                          goal_velocity=goal_velocity), dt=self.dt)
        return r.position[-1], r.velocity[-1], float(np.abs(r.acceleration).max())

    def time_rollout(self, goal_position, goal_velocity):
        t0 = time.perf_counter()
        rollout(self.p, initial_state(self.p, goal_position=goal_position, goal_velocity=goal_velocity),
                dt=self.dt)
        return time.perf_counter() - t0


def _cases(demos, rng, n_random: int):
    """(case name, demo index, goal position, goal velocity) with the demonstrated (true) goal values."""
    dg, dgd = FIG_3_4_CHANGE
    out = []
    for i, d in enumerate(demos):
        g, gd = d.position[-1], d.velocity[-1]
        out.append(("demonstrated_goal", i, g, gd))
        out.append(("fig_3_4", i, g + dg, gd + dgd))
        for _ in range(n_random):
            out.append(("table_3_2_random", i, g + rng.uniform(*RANDOM_POSITION, d.n_dofs),
                        gd + rng.uniform(*RANDOM_VELOCITY, d.n_dofs)))
    return out


def run_comparison(*, quick: bool = False, seed: int = 0, log: Callable[[str], None] = print) -> dict:
    cls, version, why = _import_movement_primitives()
    if cls is None:
        log(f"movement_primitives is not available ({why}); install the benchmark extra with "
            f"`.venv/bin/pip install movement_primitives pytransform3d` to run this comparison.")
        return {"benchmark": "dmp_vs_movement_primitives", "available": False, "reason": why}
    n_demos, n_random, n_timing = (2, 3, 5) if quick else (5, 20, 20)
    steps = (0.001, 0.002) if quick else (0.001, 0.002, 0.005)
    n_basis = DmpConfig().n_basis
    demos = demonstration_library(n_demos, seed=seed, rate_hz=RATE_HZ)
    results = []
    log(f"movement_primitives {version} DMPWithFinalVelocity (mp) vs ours (thesis Eq. 3.8), "
        f"{n_demos} demonstrations, {n_basis} basis functions; errors at T_f, mean over joints/rollouts")
    log(f"{'step s':>7s} {'case':18s} {'':8s} {'pos err rad':>12s} {'vel err rad/s':>14s} "
        f"{'peak acc':>9s} {'ms/rollout':>11s}")
    for dt in steps:
        rng = np.random.default_rng(seed + 1)
        cases = _cases(demos, rng, n_random)
        models = {"ours": [_Ours(d, n_basis, dt) for d in demos],
                  "ours_ls": [_Ours(d, n_basis, dt, Regression.LEAST_SQUARES) for d in demos],
                  "mp": [_Theirs(cls, d, n_basis, dt) for d in demos]}
        for case in ("demonstrated_goal", "fig_3_4", "table_3_2_random"):
            selected = [c for c in cases if c[0] == case]
            row = {"dt_s": dt, "case": case}
            for name, per_demo in models.items():
                errors = {name: ([], [], [])} if name != "mp" else {"mp": ([], [], []),
                                                                   "mp@T-dt": ([], [], [])}
                for _, i, g, gd in selected:
                    runs = per_demo[i].run(g, gd)
                    if name != "mp":
                        runs = (runs,)
                    for key, (y, yd, a), target in zip(errors, runs, (g, g - dt * gd)):
                        errors[key][0].append(np.abs(y - target).mean())
                        errors[key][1].append(np.abs(yd - gd).mean())
                        errors[key][2].append(a)
                _, i, g, gd = selected[0]
                per_demo[i].time_rollout(g, gd)                       # warm-up
                ms = 1e3 * statistics.median(per_demo[i].time_rollout(g, gd) for _ in range(n_timing))
                for key, (pos, vel, peak) in errors.items():
                    row[key] = {"pos_err_rad": float(np.mean(pos)), "vel_err_rad_s": float(np.mean(vel)),
                                "peak_acc_rad_s2": float(np.mean(peak)), "rollout_ms": ms,
                                "n_rollouts": len(pos)}
                    log(f"{dt:7.3f} {case:18s} {key:8s} {np.mean(pos):12.2e} {np.mean(vel):14.2e} "
                        f"{np.mean(peak):9.1f} {ms:11.2f}")
            for name in ("ours", "ours_ls"):
                row[f"{name}_lower_errors_than"] = {
                    theirs: _lower(row[name], row[theirs]) for theirs in THEIR_ROWS}
            row["ours_lower_errors_than_both"] = all(row["ours_lower_errors_than"].values())
            row["ours_at_least_as_fast"] = bool(row["ours"]["rollout_ms"] <= row["mp"]["rollout_ms"])
            results.append(row)
    log("(peak acc: mean over rollouts of max |acceleration|, rad/s^2, movement_primitives' from its "
        "Euler steps; mp@T-dt: one step before T_f, see the module docstring)")
    everywhere = {f"ours_lower_errors_than_{theirs}_everywhere":
                  all(r["ours_lower_errors_than"][theirs] for r in results) for theirs in THEIR_ROWS}
    for theirs in THEIR_ROWS:
        beaten = [f"{r['dt_s']:.3f} s {r['case']}" for r in results
                  if not r["ours_lower_errors_than"][theirs]]
        log(f"ours below {theirs} in position and velocity error: "
            + ("everywhere" if not beaten else f"not at {', '.join(beaten)}"))
    return {"benchmark": "dmp_vs_movement_primitives", "available": True,
            "movement_primitives_version": version, "quick": quick, "seed": seed,
            "n_demonstrations": n_demos, "n_basis": n_basis, "results": results, **everywhere,
            "ours_lower_errors_than_both_everywhere": all(r["ours_lower_errors_than_both"]
                                                         for r in results),
            "ours_at_least_as_fast_everywhere": all(r["ours_at_least_as_fast"] for r in results)}


def _lower(ours: dict, theirs: dict) -> bool:
    """Whether both our position and our velocity error at T_f are below theirs."""
    return bool(ours["pos_err_rad"] < theirs["pos_err_rad"]
                and ours["vel_err_rad_s"] < theirs["vel_err_rad_s"])


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer demonstrations, steps and rollouts")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    print(json.dumps(run_comparison(quick=args.quick, seed=args.seed)))


if __name__ == "__main__":
    main()
