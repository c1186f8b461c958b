"""examples/robot_aim.py: two short evaluate runs (uniform, learned) and the figure's numbers, which
must say what the rows say."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "robot_aim.py"


def _load():
    spec = importlib.util.spec_from_file_location("robot_aim", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_committed_reward_aims_the_robot_at_the_backhand(tmp_path):
    example = _load()
    runs = example.run(tmp_path, reward=example.REWARD, balls=2, seed=2, player="adaptive",
                       perception="true")
    res = example.make_figure(runs, tmp_path / "aim.png")
    assert (tmp_path / "aim.png").stat().st_size > 10_000
    irl = [json.loads(line) for line in (runs["irl"] / "serves.jsonl").read_text().splitlines()]
    planned = [r for r in irl if r["p_WTarget"] is not None]
    assert planned and res["irl"]["targets_in_backhand_third_share"] == 1.0
    x_gap = np.mean([abs(r["p_WTarget"][0] - r["p_WOpponent"][0]) for r in planned])
    assert abs(res["irl"]["mean_abs_target_x_minus_opponent_x_m"] - x_gap) < 1e-4
    assert res["uniform"]["serves"] == res["irl"]["serves"] == 2
