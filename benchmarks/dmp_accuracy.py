"""Accuracy of the hitting primitives (thesis Section 3.2.3) on synthetic 7-DoF striking demonstrations.

Prints the reproduction error of imitation learning, the Fig. 3.4 goal change (+0.15 rad, +0.4 rad/s)
for the three formulations, the Fig. 3.5 peak accelerations for a near-zero amplitude, and the Table
3.2 reproduction (goal shifts drawn uniformly per joint; mean errors at T_f over joints and rollouts),
next to the thesis's numbers. The last line is one JSON object; its "table_3_2" maps each perturbation
configuration to pos_err_rad and vel_err_rad_s (means at T_f).

What is measured. pos_err_rad / vel_err_rad_s (and the reproduction's final errors) are the DMP's own
output at T_f against the goal: the *desired* final state, which is what the thesis's Table 3.2
reports ("mean errors ... in the desired position and velocity"); no robot is in them. Beside them,
the *executed* errors: the same rollouts played through the world (the WAM with its motors'
torque-speed envelope) as the inverse-dynamics controller's reference, the joints' state at T_f
against the goal (evaluation/accuracy.py StrokeExecutor), over the first `executed_n` rollouts of
each configuration, with how many of those are strokes the arm can run at all (planning/limits.py)
and the largest share of a stroke a motor spent at its torque limit.

    .venv/bin/python benchmarks/dmp_accuracy.py [--quick] [--seed 0]
"""

from __future__ import annotations

import argparse
import json
import time
from typing import Callable

import numpy as np

from tabletennis.evaluation.accuracy import (TABLE_3_2, Stroke, StrokeExecutor, final_errors,
                                             goal_change_rollout, perturbation_errors,
                                             perturbation_trials)
from tabletennis.primitives.demos import demonstration_library, striking_demonstration
from tabletennis.primitives.dmp import DmpConfig, Formulation, Regression, learn_primitive, rollout

FIG_3_4_CHANGE = (0.15, 0.4)      # rad, rad/s (thesis Fig. 3.4 caption)
LATE_CHANGE = 0.7                 # fraction of T_f at which the "late" goal change arrives
NEAR_ZERO_JOINT = 1


def _learn(demo, formulation=Formulation.MUELLING, **config):
    return learn_primitive(demo.t, demo.position, demo.velocity, demo.acceleration,
                           formulation=formulation, config=DmpConfig(**config))


def run_accuracy(*, quick: bool = False, seed: int = 0, log: Callable[[str], None] = print) -> dict:
    """Runs every experiment; returns the figures (the JSON of main)."""
    started = time.perf_counter()
    n_demos, n_trials = (4, 40) if quick else (10, 500)
    n_executed = 8 if quick else 100      # Table 3.2 rollouts per configuration played on the arm
    demos = demonstration_library(n_demos, seed=seed)
    ours = [_learn(d) for d in demos]
    dg, dgd = FIG_3_4_CHANGE
    executor = StrokeExecutor()

    # Reproduction -------------------------------------------------------------------------------
    rmse, vel_rmse, end_pos, end_vel, executed = [], [], [], [], []
    for d, p in zip(demos, ours):
        r = rollout(p, dt=float(d.t[1] - d.t[0]))
        rmse.append(np.sqrt(np.mean((r.position - d.position) ** 2)))
        vel_rmse.append(np.sqrt(np.mean((r.velocity - d.velocity) ** 2)))
        end_pos.append(np.abs(r.position[-1] - d.position[-1]).mean())
        end_vel.append(np.abs(r.velocity[-1] - d.velocity[-1]).mean())
        executed.append(executor.execute(Stroke(r.t, r.position, r.velocity, r.acceleration),
                                         d.position[-1], d.velocity[-1]))
    reproduction = {"n_demonstrations": n_demos, "rmse_rad": float(np.mean(rmse)),
                    "rmse_rad_max": float(np.max(rmse)), "velocity_rmse_rad_s": float(np.mean(vel_rmse)),
                    "final_pos_err_rad": float(np.mean(end_pos)),
                    "final_vel_err_rad_s": float(np.mean(end_vel)),
                    **_executed_figures(executed, prefix="executed_final_")}
    log(f"Reproduction of {n_demos} demonstrations (thesis form, LWR, {ours[0].config.n_basis} basis "
        f"functions): position RMSE {reproduction['rmse_rad']:.2e} rad (max "
        f"{reproduction['rmse_rad_max']:.2e}), velocity RMSE {reproduction['velocity_rmse_rad_s']:.2e} "
        f"rad/s; at T_f {reproduction['final_pos_err_rad']:.2e} rad, "
        f"{reproduction['final_vel_err_rad_s']:.2e} rad/s (desired: the DMP's output); executed on "
        f"the arm {reproduction['executed_final_pos_err_rad']:.2e} rad, "
        f"{reproduction['executed_final_vel_err_rad_s']:.2e} rad/s, "
        f"{reproduction['executed_final_feasible']} of {n_demos} within the arm's limits, torque "
        f"limit reached for at most {reproduction['executed_final_max_saturation']:.0%} of a stroke")

    # Fig. 3.4 -----------------------------------------------------------------------------------
    demo = demos[0]
    log(f"\nFig. 3.4: goal +{dg} rad, +{dgd} rad/s; mean over joints of |error| at T_f")
    log(f"{'formulation':12s} {'fit':14s} {'change at':>9s} {'pos err rad':>12s} {'vel err rad/s':>14s} "
        f"{'peak acc':>9s}")
    fig_3_4 = {}
    for fit in (Regression.LWR, Regression.LEAST_SQUARES):
        for f in Formulation:
            p = _learn(demo, f, regression=fit)
            for frac in (0.0, LATE_CHANGE):
                if fit is Regression.LEAST_SQUARES and frac > 0.0:
                    continue
                e = final_errors(p, p.goal_position + dg, p.goal_velocity + dgd,
                                 change_at=frac * p.duration)
                key = f"{f.value}_{fit.value}_at_{frac:.1f}Tf"
                fig_3_4[key] = {"pos_err_rad": float(e.position.mean()),
                                "vel_err_rad_s": float(e.velocity.mean()),
                                "peak_acc_rad_s2": float(e.peak_acceleration.max())}
                log(f"{f.value:12s} {fit.value:14s} {frac:7.1f}Tf {e.position.mean():12.2e} "
                    f"{e.velocity.mean():14.2e} {e.peak_acceleration.max():9.1f}")

    # Fig. 3.5 -----------------------------------------------------------------------------------
    flat = striking_demonstration(seed=seed, near_zero_amplitude_joints=(NEAR_ZERO_JOINT,))
    j = NEAR_ZERO_JOINT
    fig_3_5 = {"joint": j, "demo_amplitude_rad": float(flat.position[-1, j] - flat.position[0, j]),
               "demo_peak_acc_rad_s2": float(np.abs(flat.acceleration[:, j]).max())}
    log(f"\nFig. 3.5: joint {j} moves {fig_3_5['demo_amplitude_rad']:.3f} rad in the demonstration "
        f"(peak acceleration {fig_3_5['demo_peak_acc_rad_s2']:.1f} rad/s^2); "
        f"goal +{dg} rad, +{dgd} rad/s")
    for f in Formulation:
        p = _learn(flat, f)
        e = final_errors(p, p.goal_position + dg, p.goal_velocity + dgd)
        fig_3_5[f.value] = {"peak_acc_rad_s2": float(e.peak_acceleration[j]),
                            "pos_err_rad": float(e.position[j]), "vel_err_rad_s": float(e.velocity[j])}
        log(f"  {f.value:10s} peak |acc| {e.peak_acceleration[j]:8.1f} rad/s^2, at T_f "
            f"{e.position[j]:.2e} rad, {e.velocity[j]:.2e} rad/s")
    fig_3_5["kober_over_ours_peak_acc"] = (fig_3_5["kober"]["peak_acc_rad_s2"]
                                           / fig_3_5["muelling"]["peak_acc_rad_s2"])
    log(f"  peak acceleration, Kober's / ours: {fig_3_5['kober_over_ours_peak_acc']:.0f}x")

    # Table 3.2 ----------------------------------------------------------------------------------
    others = {f: [_learn(d, f) for d in demos] for f in (Formulation.KOBER, Formulation.IJSPEERT)}
    log(f"\nTable 3.2: {n_trials} rollouts per configuration over {n_demos} demonstrations; mean (std) "
        f"of |error| at T_f over joints and rollouts")
    log(f"{'configuration':22s} {'ours pos rad':>20s} {'thesis':>16s} {'ours vel rad/s':>18s} "
        f"{'thesis':>16s} {'Kober pos / vel':>20s} {'Ijspeert pos / vel':>20s}")
    table = {}
    for k, setup in enumerate(TABLE_3_2):
        trial_seed = seed + 100 + k          # the same goal shifts for the three formulations
        r = perturbation_errors(ours, setup, n_trials=n_trials, seed=trial_seed)
        rk = perturbation_errors(others[Formulation.KOBER], setup, n_trials=n_trials, seed=trial_seed)
        ri = perturbation_errors(others[Formulation.IJSPEERT], setup, n_trials=n_trials, seed=trial_seed)
        played, desired_same = [], []
        for p, g, gd in perturbation_trials(ours, setup, n_trials=min(n_executed, n_trials),
                                            seed=trial_seed):
            run = goal_change_rollout(p, g, gd)
            desired_same.append(np.abs(run.position[-1] - g).mean())
            played.append(executor.execute(run, g, gd))
        table[setup.name] = {
            "pos_err_rad": r.pos_err, "vel_err_rad_s": r.vel_err, "pos_std_rad": r.pos_std,
            "vel_std_rad_s": r.vel_std, "thesis_pos_err_rad": setup.thesis_pos_err,
            "thesis_vel_err_rad_s": setup.thesis_vel_err,
            "at_or_below_thesis": bool(r.pos_err <= setup.thesis_pos_err
                                       and r.vel_err <= setup.thesis_vel_err),
            "kober_pos_err_rad": rk.pos_err, "kober_vel_err_rad_s": rk.vel_err,
            "ijspeert_pos_err_rad": ri.pos_err, "ijspeert_vel_err_rad_s": ri.vel_err,
            "n_rollouts": r.n_rollouts,
            "desired_pos_err_rad_executed_rollouts": float(np.mean(desired_same)),
            **_executed_figures(played, prefix="executed_")}
        log(f"{setup.name:22s} {r.pos_err:9.5f} ({r.pos_std:.5f}) {setup.thesis_pos_err:7.4f} "
            f"({setup.thesis_pos_std:.4f}) {r.vel_err:8.4f} ({r.vel_std:.4f}) "
            f"{setup.thesis_vel_err:7.4f} ({setup.thesis_vel_std:.4f}) "
            f"{rk.pos_err:9.5f} / {rk.vel_err:7.4f} "
            f"{ri.pos_err:9.5f} / {ri.vel_err:7.4f}")
    log("(ours: the DMP's own output at T_f, integrated with RK4 at 1 ms, no robot tracking it: the "
        "thesis's 'desired' final state)")
    log(f"\nExecuted on the arm (world + inverse-dynamics controller), the first "
        f"{min(n_executed, n_trials)} rollouts per configuration: mean |error| at T_f")
    log(f"{'configuration':22s} {'desired rad':>12s} {'executed rad':>13s} {'rad/s':>8s} "
        f"{'feasible':>9s} {'exec. feasible rad':>19s} {'max at torque limit':>20s}")
    for name, row in table.items():
        log(f"{name:22s} {row['desired_pos_err_rad_executed_rollouts']:12.5f} "
            f"{row['executed_pos_err_rad']:13.5f} {row['executed_vel_err_rad_s']:8.4f} "
            f"{row['executed_feasible']:4d} / {row['executed_n']:<3d} "
            f"{_fmt(row['executed_pos_err_rad_feasible'], 19)} "
            f"{row['executed_max_saturation']:19.0%}")
    return {"benchmark": "dmp_accuracy", "quick": quick, "seed": seed, "table_3_2": table,
            "reproduction": reproduction, "fig_3_4": fig_3_4, "fig_3_5": fig_3_5,
            "runtime_s": time.perf_counter() - started}


def _executed_figures(played, *, prefix: str) -> dict:
    """Means over joints and strokes of the executed errors, how many strokes are feasible as
    planned, the mean over those alone (None if none), and the largest share of a stroke at a
    torque limit."""
    ok = [e for e in played if not e.infeasible]
    return {f"{prefix}pos_err_rad": float(np.mean([e.position.mean() for e in played])),
            f"{prefix}vel_err_rad_s": float(np.mean([e.velocity.mean() for e in played])),
            f"{prefix}n": len(played), f"{prefix}feasible": len(ok),
            f"{prefix}pos_err_rad_feasible": (float(np.mean([e.position.mean() for e in ok]))
                                             if ok else None),
            f"{prefix}max_saturation": float(max(e.saturation.max() for e in played))}


def _fmt(x, width: int) -> str:
    return f"{'-':>{width}s}" if x is None else f"{x:{width}.5f}"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer demonstrations and rollouts")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    print(json.dumps(run_accuracy(quick=args.quick, seed=args.seed)))


if __name__ == "__main__":
    main()
