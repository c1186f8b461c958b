"""`--strategy uniform|irl --reward FILE`: bad arguments exit 2 naming the argument; a seeded irl
batch writes, per hit, the target IrlStrategy.choose gives for the ball's draw index and the
opponent it was aimed against; the uniform default's rows are the uniform strategy's, with no
opponent."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from tabletennis.cli import main
from tabletennis.evaluation.batch import ROWS, SCENARIO, read_rows
from tabletennis.evaluation.episode import episode_seed
from tabletennis.planning.strategy import StrategyKind, UniformStrategy
from tabletennis.players.strategy import scenario_strategy
from tabletennis.scenario import Scenario, load_scenario
from tabletennis.strategy.features import FEATURE_NAMES, INDEX
from tabletennis.strategy.learned import IrlStrategy, LearnedReward, save_reward

SHORT = ["--player", "adaptive", "--perception", "true", "--workers", "1", "--no-plots"]


@pytest.fixture(scope="module")
def reward_file(tmp_path_factory) -> Path:
    """A reward that only values the lateral distance from the opponent: its target depends on
    where the opponent is drawn (the far side from them)."""
    w = np.zeros(len(FEATURE_NAMES))
    w[INDEX["dist_opp_side"]] = 1.0
    path = tmp_path_factory.mktemp("reward") / "away.json"
    save_reward(LearnedReward(w, method="test"), path)
    return path


def _bad_rewards(tmp: Path) -> dict[str, tuple[str, str]]:
    """file name -> (its text, the words the error must contain)."""
    good = {"format": "tabletennis.strategy.reward", "version": 1, "method": "x",
            "features": list(FEATURE_NAMES), "weights": [0.0] * len(FEATURE_NAMES)}
    cases = {"not_json.json": ("{weights: [", "not valid JSON"),
             "version.json": (json.dumps({**good, "version": 9}), "'version'"),
             "short.json": (json.dumps({**good, "weights": [1.0, 2.0]}), "'weights'"),
             "nan.json": (json.dumps({**good, "weights": [0.0] * 19 + ["x"]}), "weights[19]")}
    for name, (text, _) in cases.items():
        (tmp / name).write_text(text)
    return cases


@pytest.mark.parametrize("argv, named", [
    (["evaluate", "--out", "x", "--strategy", "irl"], "--reward"),
    (["evaluate", "--out", "x", "--strategy", "greedy"], "--strategy"),
    (["evaluate", "--out", "x", "--strategy", "irl", "--reward", "no_such.json"], "no_such.json"),
    (["evaluate", "--out", "x", "--strategy", "uniform", "--reward", "README.md"], "--reward"),
    (["play", "--strategy", "irl"], "--reward"),
    (["learn", "--trials", "1", "--out", "x", "--strategy", "irl"], "--reward"),
])
def test_bad_strategy_arguments_exit_2_and_name_the_argument(argv, named, capsys):
    with pytest.raises(SystemExit) as e:
        main(argv)
    err = capsys.readouterr().err
    assert e.value.code == 2
    assert named in err and ("--reward" in err or "--strategy" in err)


def test_a_malformed_reward_file_exits_2_naming_the_file_and_field(tmp_path, capsys):
    for name, (_, words) in _bad_rewards(tmp_path).items():
        with pytest.raises(SystemExit) as e:
            main(["evaluate", "--out", str(tmp_path / "o"), "--strategy", "irl",
                  "--reward", str(tmp_path / name)])
        err = capsys.readouterr().err
        assert e.value.code == 2, name
        assert "--reward" in err and name in err and words in err, err
    assert not (tmp_path / "o").exists()          # refused before any serve


def test_a_scenario_file_can_select_the_irl_strategy(tmp_path, reward_file, capsys):
    (tmp_path / "no_reward.yaml").write_text("planner:\n  strategy:\n    kind: irl\n")
    (tmp_path / "bad_kind.yaml").write_text("planner:\n  strategy:\n    kind: greedy\n")
    for name, words in (("no_reward.yaml", "reward"), ("bad_kind.yaml", "kind")):
        with pytest.raises(SystemExit) as e:
            main(["evaluate", "--out", str(tmp_path / "o"), "--scenario", str(tmp_path / name)])
        err = capsys.readouterr().err
        assert e.value.code == 2 and "--scenario" in err and words in err, err
    good = tmp_path / "irl.yaml"
    good.write_text(f"planner:\n  strategy:\n    kind: irl\n    reward: {reward_file}\n")
    scenario = load_scenario(good)
    assert scenario.planner.strategy.kind is StrategyKind.IRL
    strategy = scenario_strategy(scenario)
    assert isinstance(strategy, IrlStrategy)
    assert strategy.config.seed == scenario.planner.strategy.seed    # the scenario's derived seed


def test_the_uniform_strategy_stays_the_default():
    scenario = Scenario()
    assert scenario.planner.strategy.kind is StrategyKind.UNIFORM
    assert scenario.planner.strategy.reward is None
    strategy = scenario_strategy(scenario)
    assert isinstance(strategy, UniformStrategy) and not hasattr(strategy, "opponent")
    reference = UniformStrategy(scenario.planner.strategy, scene=scenario.world.scene)
    for k in range(20):
        assert np.array_equal(strategy.choose(k).p_WTarget, reference.choose(k).p_WTarget)


def _draw_index(scenario, index: int) -> int:
    """The strategy's draw index of serve `index`'s ball: the stage machine's first_ball_index (the
    episode's derived strategy seed) + 1."""
    return scenario.with_seed(episode_seed(scenario.seed, index)).planner.strategy.seed + 1


def _check_targets(rows, scenario, strategy, *, opponent: bool) -> int:
    """Asserts each hit row's target is one of the strategy's draws for its ball; returns how many
    hits there are."""
    hits = [r for r in rows if r["result"] == "hit" and r["p_WTarget"] is not None]
    for r in hits:
        k = _draw_index(scenario, r["index"])
        assert r["strategy_index"] == k
        draws = [strategy.choose(k, a) for a in range(scenario.planner.target_attempts)]
        assert any(np.allclose(r["p_WTarget"], d.p_WTarget, atol=1e-6)
                   and abs(r["z_net"] - d.z_net) < 1e-6 for d in draws), (r, draws)
        if opponent:
            p, v = strategy.opponent(k)
            np.testing.assert_allclose(r["p_WOpponent"], p, atol=1e-6)
            np.testing.assert_allclose(r["v_WOpponent"], v, atol=1e-6)
        else:
            assert r["p_WOpponent"] is None and r["v_WOpponent"] is None
    return len(hits)


def test_an_irl_batch_aims_at_the_learned_target_and_records_the_opponent(tmp_path, reward_file):
    out = tmp_path / "irl"
    assert main(["evaluate", "--balls", "3", "--seed", "2", "--out", str(out), *SHORT,
                 "--strategy", "irl", "--reward", str(reward_file)]) == 0
    scenario = load_scenario(out / SCENARIO)
    assert scenario.planner.strategy.kind is StrategyKind.IRL
    assert scenario.planner.strategy.reward == str(reward_file.resolve())
    strategy = scenario_strategy(scenario)
    rows = read_rows(out / ROWS)
    assert [r["index"] for r in sorted(rows, key=lambda r: r["index"])] == [0, 1, 2]
    assert _check_targets(rows, scenario, strategy, opponent=True) >= 2
    first = [r for r in rows if r["p_WOpponent"] is not None and np.allclose(
        r["p_WTarget"], strategy.choose(r["strategy_index"]).p_WTarget, atol=1e-6)]
    assert first
    for r in first:   # the reward plays away from the opponent: its best target is their other side
        assert np.sign(r["p_WTarget"][0]) == -np.sign(r["p_WOpponent"][0])


def test_the_uniform_default_batch_rows_carry_no_opponent(tmp_path):
    out = tmp_path / "uniform"
    assert main(["evaluate", "--balls", "2", "--seed", "2", "--out", str(out), *SHORT]) == 0
    scenario = load_scenario(out / SCENARIO)
    assert scenario.planner.strategy.kind is StrategyKind.UNIFORM
    strategy = UniformStrategy(scenario.planner.strategy, scene=scenario.world.scene)
    assert _check_targets(read_rows(out / ROWS), scenario, strategy, opponent=False) >= 1
