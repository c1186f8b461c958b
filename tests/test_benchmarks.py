"""Every benchmark runs: `python benchmarks/NAME.py --quick` exits cleanly and its last stdout line
is one JSON object with the keys benchmarks/README.md documents.

Each run is a fresh interpreter in a temporary working directory (nothing may depend on where it is
started from). Under the two-worker suite on the slower 2-core machine they took 4-65 s each
(momp_section_3_3_3 107 s before its quick run was halved), about 5 minutes for all of them:
the suite's longest file, which --dist loadfile gives to one worker.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"

#: The keys each benchmark's JSON line must hold (nested keys as "outer.inner").
EXPECTED = {
    "ab_serves": ("serves", "first", "cpu_s_per_serve_a", "cpu_s_per_serve_b", "cpu_ratio",
                  "rows_differing", "differing"),
    "contact_coefficients": ("event", "compliant", "compliant_racket_holds_up_to"),
    "dmp_accuracy": ("benchmark", "quick", "seed", "table_3_2", "reproduction", "fig_3_4",
                     "fig_3_5", "runtime_s",
                     "reproduction.final_pos_err_rad", "reproduction.executed_final_pos_err_rad",
                     "reproduction.executed_final_vel_err_rad_s",
                     "reproduction.executed_final_feasible",
                     "table_3_2.pos[-1,1].pos_err_rad", "table_3_2.pos[-1,1].executed_pos_err_rad",
                     "table_3_2.pos[-1,1].executed_feasible",
                     "table_3_2.pos[-1,1].desired_pos_err_rad_executed_rollouts"),
    "evaluate_speed": ("wall_s_per_serve", "serves_per_minute_2_workers", "loop_real_time_factor",
                       "sim_s_per_serve", "serves", "hit_rate", "world_only_real_time_factor",
                       "idle_loop_real_time_factor", "serve_floor_s", "goal_s_per_serve"),
    "irl_recovery": ("MMG", "MMS", "RE", "table_4_1", "table_4_2", "table_4_2_before_terminal",
                     "seconds", "MMS.sign_agreement", "MMS.rank_correlation", "MMS.expert_rank"),
    "momp_section_3_3_3": ("library_size", "single_min", "single_max", "success_before",
                           "success_after", "pruned_fraction", "pruned_mean_success", "trials",
                           "first_trial_running_rate_holds_0.94", "seconds"),
    "perception_latency": ("ekf_us", "predictor_us", "ekf_us_median", "predictor_us_median",
                           "frames", "serves"),
    "planner_latency": ("vhp_ms", "vhp_p90_ms", "ik_median_ms", "ik_p90_ms", "ik_cold_median_ms",
                        "ik_success_rate", "landing_error_cm", "net_error_cm", "points",
                        "no_return", "reachable", "velocity_refused", "closed_loop"),
    "prediction_accuracy": ("rmse_cm", "hit_point_error_cm_300ms", "hit_point_error_cm_300ms_max",
                            "hit_time_error_ms_300ms_max"),
    "sim_speed": ("event_rtf", "event_rtf_median", "compliant_rtf", "compliant_rtf_median",
                  "event_hits", "compliant_hits", "balls", "no_ball_rtf", "no_ball_rtf_median",
                  "event_over_no_ball", "event_over_no_ball_median"),
}
#: dmp_vs_movement_primitives needs an optional package: its line says whether it ran.
MP_AVAILABLE = ("benchmark", "available", "movement_primitives_version", "results",
                "ours_lower_errors_than_mp_everywhere",
                "ours_lower_errors_than_mp@T-dt_everywhere",
                "ours_lower_errors_than_both_everywhere", "ours_at_least_as_fast_everywhere")
MP_MISSING = ("benchmark", "available", "reason")


def _last_json_line(name: str, tmp_path: Path) -> dict:
    proc = subprocess.run([sys.executable, str(BENCHMARKS / f"{name}.py"), "--quick"],
                          cwd=tmp_path, env=dict(os.environ), capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    lines = proc.stdout.strip().splitlines()
    assert lines, f"{name} printed nothing"
    out = json.loads(lines[-1], parse_constant=lambda c: pytest.fail(f"{name} printed {c}"))
    assert isinstance(out, dict)
    return out


def _lookup(data: dict, key: str):
    """data[key] if there is one (first_trial_running_rate_holds_0.94 holds a dot), else
    data[a][b]... for key "a.b..."."""
    if isinstance(data, dict) and key in data:
        return data[key]
    for part in key.split("."):
        assert isinstance(data, dict) and part in data, f"missing {key!r}"
        data = data[part]
    return data


def test_every_benchmark_has_a_smoke_test():
    scripts = {p.stem for p in BENCHMARKS.glob("*.py")}
    assert scripts == set(EXPECTED) | {"dmp_vs_movement_primitives"}


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_quick_run_prints_its_json_line_last(name, tmp_path):
    out = _last_json_line(name, tmp_path)
    for key in EXPECTED[name]:
        value = _lookup(out, key)
        if isinstance(value, float):
            assert math.isfinite(value), f"{name}: {key} = {value}"
    if "quick" in out:
        assert out["quick"] is True
    if name == "ab_serves":
        # --quick plays one version against itself: the same rows, serve by serve (the episodes
        # are seeded), and both sessions' times counted (a ratio far from 1 would mean not).
        assert out["rows_differing"] == 0 and out["differing"] == []
        assert out["serves"] == 4 and 0.5 < out["cpu_ratio"] < 2.0


def test_dmp_vs_movement_primitives_quick_run_says_whether_it_compared(tmp_path):
    out = _last_json_line("dmp_vs_movement_primitives", tmp_path)
    for key in (MP_AVAILABLE if out.get("available") else MP_MISSING):
        _lookup(out, key)
    if out["available"]:
        for row in out["results"]:
            assert set(row["ours_lower_errors_than"]) == {"mp", "mp@T-dt"}
