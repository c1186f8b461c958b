"""The `tabletennis` command: bad arguments exit 2 naming the argument; a short evaluate writes its
rows, summary, plots, trajectories and recording; the saved trajectories have the documented layout."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tabletennis.cli import main
from tabletennis.evaluation.report import THESIS

STATES = Path(__file__).resolve().parents[2] / "tests" / "world" / "data"


@pytest.mark.parametrize("argv, named", [
    (["evaluate", "--out", "x", "--balls", "0"], "--balls"),
    (["evaluate", "--out", "x", "--balls", "many"], "--balls"),
    (["evaluate", "--out", "x", "--workers", "-2"], "--workers"),
    (["evaluate", "--out", "x", "--seed", "-1"], "--seed"),
    (["evaluate", "--out", "x", "--player", "robot"], "--player"),
    (["evaluate", "--out", "x", "--launcher", "cannon"], "--launcher"),
    (["evaluate", "--out", "x", "--area", "2by0.75"], "--area"),
    (["evaluate", "--out", "x", "--area", "2x-1"], "--area"),
    (["evaluate", "--out", "x", "--spin", "curl"], "--spin"),
    (["evaluate", "--out", "x", "--spin-rate", "fast"], "--spin-rate"),
    (["evaluate", "--out", "x", "--spin-rate", "100"], "--spin-rate"),
    (["evaluate", "--out", "x", "--perception", "psychic"], "--perception"),
    (["evaluate", "--out", "x", "--impacts", "soft"], "--impacts"),
    (["evaluate", "--out", "x", "--scenario", "no_such.yaml"], "--scenario"),
    (["evaluate", "--out", "x", "--launcher", "replay"], "--launcher"),
    (["evaluate", "--out", "x", "--record-serves", "1,a"], "--record-serves"),
    (["evaluate"], "--out"),
    (["play", "--player", "momp"], "--player"),
    (["play", "--rate", "-1"], "--rate"),
    (["play", "--balls", "0"], "--balls"),
    (["fly"], "COMMAND"),
])
def test_bad_arguments_exit_2_and_name_the_argument(argv, named, capsys):
    with pytest.raises(SystemExit) as e:
        main(argv)
    assert e.value.code == 2
    assert named in capsys.readouterr().err


def test_play_serves_in_the_live_viewer_with_the_batch_outcome(tmp_path, capsys):
    # `play` (the live viewer, here as fast as it runs) gives serve 0 the outcome a batch gives it.
    assert main(["play", "--balls", "1", "--rate", "0", "--perception", "true", "--seed", "0"]) == 0
    out = capsys.readouterr().out
    assert "viewer: http://127.0.0.1" in out
    assert main(["evaluate", "--player", "adaptive", "--balls", "1", "--perception", "true",
                 "--seed", "0", "--out", str(tmp_path / "run"), "--no-plots"]) == 0
    row = json.loads((tmp_path / "run" / "serves.jsonl").read_text().splitlines()[0])
    assert f"serve 0: {row['result']}" in out and row["result"] == "hit"


def test_a_bad_scenario_file_is_named(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("world:\n  ball:\n    drag_coefficent: 0.4\n")
    with pytest.raises(SystemExit) as e:
        main(["evaluate", "--out", str(tmp_path / "o"), "--scenario", str(bad)])
    err = capsys.readouterr().err
    assert e.value.code == 2 and "--scenario" in err and "scenario.world.ball.drag_coefficent" in err


def test_a_short_evaluate_writes_everything_it_says(tmp_path):
    out = tmp_path / "eval"
    code = main(["evaluate", "--balls", "2", "--seed", "3", "--out", str(out),
                 "--save-trajectories", "--record", str(out / "replay.html"),
                 "--record-serves", "0", "--area", "1.1x0.3"])
    assert code == 0
    rows = [json.loads(line) for line in (out / "serves.jsonl").read_text().splitlines()]
    assert sorted(r["index"] for r in rows) == [0, 1]
    summary = json.loads((out / "summary.json").read_text())
    for key in ("serves", "hit_rate", "on_court_rate", "refused_rate", "error_rows",
                "mean_target_error_m", "mean_racket_ball_offset_m", "hit_point_correction_m",
                "hit_time_correction_s", "max_joint_speed_ratio", "max_joint_torque_ratio",
                "wall_s_per_serve", "refusal_reasons"):
        assert key in summary, key
    assert set(THESIS) <= set(summary)
    assert summary["serves"] == 2
    assert 0.0 <= summary["hit_rate"] <= 1.0
    for name in ("landings.png", "hitting_plane.png"):
        assert (out / name).stat().st_size > 10_000
    arrays = np.load(out / "trajectories" / "serve_0000.npz")
    n = len(arrays["t"])
    assert n > 100 and np.all(np.diff(arrays["t"]) > 0)
    for key, cols in (("q", 7), ("v", 7), ("tau", 7), ("ball_p", 3), ("ball_v", 3)):
        assert arrays[key].shape == (n, cols), key
    assert arrays["stage"].shape == (n,)
    html = (out / "replay.html").read_text()
    assert "<html" in html[:3000].lower() and len(html) > 100_000
    # The shared limits checker reads the saved trajectories (it judges the limits, not us).
    checker = Path(__file__).resolve().parents[3] / "shared" / "tools" / "check_limits.py"
    if checker.is_file():
        res = subprocess.run([sys.executable, str(checker), str(out)], capture_output=True,
                             text=True, cwd=Path(__file__).resolve().parents[2])
        assert "trajectories; worst |v|/limit per joint" in res.stdout


def test_a_run_resumes_through_the_command_without_repeating_serves(tmp_path):
    out = tmp_path / "eval"
    assert main(["evaluate", "--balls", "1", "--out", str(out), "--no-plots"]) == 0
    assert main(["evaluate", "--balls", "2", "--out", str(out), "--no-plots"]) == 0
    rows = [json.loads(line) for line in (out / "serves.jsonl").read_text().splitlines()]
    assert sorted(r["index"] for r in rows) == [0, 1]


@pytest.mark.skipif(shutil.which("chromium") is None,
                    reason="Debian's chromium is not installed (.ci/run installs it)")
def test_a_recording_plays_in_headless_chromium_without_console_errors(tmp_path):
    from tabletennis.evaluation.recording import record
    from tabletennis.scenario import Scenario

    html = record(Scenario(seed=1), [0], tmp_path / "r.html")
    shot = tmp_path / "shot.png"
    args = ["chromium", "--headless", "--no-sandbox", "--disable-gpu", "--use-gl=angle",
            "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--no-first-run",
            "--disable-background-networking", "--disable-component-update", "--disable-sync",
            # The browser's own calls home (accounts, updates, time) fail at once instead of
            # waiting on a network that drops them: CI's machine has none, and a run there hung
            # past 120 s. Shared memory in /tmp: a container's /dev/shm may be 64 MB.
            "--disable-quic", "--host-resolver-rules=MAP * ~NOTFOUND", "--disable-dev-shm-usage",
            "--enable-logging=stderr", "--v=0", "--virtual-time-budget=6000",
            "--window-size=640,480", f"--screenshot={shot}", html.as_uri()]
    log = []
    for attempt in range(2):   # a fresh machine's first start builds its caches
        profile = f"--user-data-dir={tmp_path / f'profile{attempt}'}"
        try:
            res = subprocess.run(args[:1] + [profile] + args[1:], capture_output=True, text=True,
                                 timeout=120)
            break
        except subprocess.TimeoutExpired as e:
            log = (e.stderr or b"").decode(errors="replace").splitlines()[-40:]
    else:
        pytest.fail("chromium did not finish in 2 x 120 s; the end of its log:\n" + "\n".join(log))
    console = [line for line in res.stderr.splitlines() if ":CONSOLE" in line]
    errors = [line for line in console if "ERROR:CONSOLE" in line or "Uncaught" in line]
    assert not errors, errors
    from matplotlib.image import imread
    img = imread(shot)
    colours = np.unique((img[..., :3] * 255).astype(np.uint8).reshape(-1, 3), axis=0)
    assert len(colours) > 100, "the canvas looks empty"
