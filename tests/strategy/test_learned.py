import json

import numpy as np
import pytest

from tabletennis.errors import ConfigError, DataFormatError
from tabletennis.frames import SceneConfig
from tabletennis.strategy import data as rd
from tabletennis.strategy.__main__ import main
from tabletennis.strategy.features import FEATURE_NAMES, INDEX, FeatureConfig
from tabletennis.strategy.learned import (IrlStrategy, IrlStrategyConfig, LearnedReward,
                                          load_reward, save_reward)
from tabletennis.strategy.matches import MatchConfig, MatchSimulator
from tabletennis.strategy.players import default_roster
from tabletennis.strategy.scoring import ScoringConfig

SCENE = SceneConfig()


def reward(**weights):
    w = np.zeros(len(FEATURE_NAMES))
    for k, v in weights.items():
        w[INDEX[k]] = v
    return LearnedReward(w, FeatureConfig(), "test")


def test_reward_file_round_trip_and_malformed_files(tmp_path):
    r = reward(dist_opp_side=1.0, alpha_z=-0.5, win_loss=2.0)
    path = tmp_path / "reward.json"
    save_reward(r, path)
    back = load_reward(path)
    np.testing.assert_array_equal(back.weights, r.weights)
    assert back.features == r.features and back.method == "test"
    good = json.loads(path.read_text())
    cases = [({"format": "other"}, "field 'format'"), ({"version": 2}, "field 'version'"),
             ({"features": good["features"][::-1]}, "field 'features'"),
             ({"weights": good["weights"][:-1]}, "field 'weights'"),
             ({"weights": good["weights"][:3] + ["1"] + good["weights"][4:]},
              "field 'weights\\[3\\]' \\(cell_mid_backhand\\)"),
             ({"feature_config": {"cell_shape": -1.0}}, "cell_shape"),
             ({"feature_config": {"smash": 3}}, "unknown field")]
    for change, message in cases:
        bad = tmp_path / "bad.json"
        bad.write_text(json.dumps({**good, **change}))
        with pytest.raises(DataFormatError, match=message):
            load_reward(bad)
    bad.write_text("{not json")
    with pytest.raises(DataFormatError, match="not valid JSON"):
        load_reward(bad)
    bad.write_text(json.dumps({**good, "weights": good["weights"][:-1] + [float("nan")]})
                   .replace("NaN", "NaN"))
    with pytest.raises(DataFormatError, match="weights\\[19\\]"):
        load_reward(bad)


@pytest.fixture(scope="module")
def strategy():
    return IrlStrategy(reward(dist_opp_side=1.0, alpha_z=-0.5, cell_long_backhand=0.3),
                       IrlStrategyConfig(seed=4))


def test_choose_contract(strategy):
    again = IrlStrategy(strategy.reward, IrlStrategyConfig(seed=4))
    other = IrlStrategy(strategy.reward, IrlStrategyConfig(seed=5))
    moved = 0
    for k in range(25):
        t = strategy.choose(k)
        u = again.choose(k)
        np.testing.assert_array_equal(t.p_WTarget, u.p_WTarget)
        assert t.z_net == u.z_net
        assert SCENE.on_opponent_half(t.p_WTarget, margin=0.05)
        assert t.p_WTarget[2] == SCENE.table_top_z
        assert t.z_net > SCENE.net_top_z + 0.02 + 0.05 - 1e-9
        alt = strategy.choose(k, attempt=1)
        assert not np.array_equal(alt.p_WTarget, t.p_WTarget)
        assert SCENE.on_opponent_half(alt.p_WTarget, margin=0.05)
        moved += not np.array_equal(strategy.opponent(k)[0], other.opponent(k)[0])
    assert moved == 25
    with pytest.raises(ConfigError, match="attempt"):
        strategy.choose(0, attempt=-1)


def test_the_target_moves_away_from_the_opponent(strategy):
    # a reward for lateral distance: the target is on the side the opponent is not
    for x_opp in (-0.6, -0.3, 0.3, 0.6):
        t = strategy.choose(0, p_WOpponent=np.array([x_opp, -3.5]), v_WOpponent=np.zeros(2))
        assert np.sign(t.p_WTarget[0]) == -np.sign(x_opp)
        assert abs(t.p_WTarget[0] - x_opp) >= 0.6


def test_flat_reward_picks_the_lowest_net_crossing_and_the_backhand_cells():
    flat = IrlStrategy(reward(alpha_z=-1.0))
    t = flat.choose(0, p_WOpponent=np.array([0.0, -3.5]))
    best = flat.rewards(np.array([0.0, -3.5]), np.zeros(2))
    z = flat._cand.z_net[flat._ci, flat._k]
    assert t.z_net <= np.min(z[best >= best.max() - 1e-12]) + 1e-12
    steep = IrlStrategy(reward(alpha_z=1.0)).choose(0, p_WOpponent=np.array([0.0, -3.5]))
    assert steep.z_net > t.z_net + 0.1
    bh = IrlStrategy(reward(cell_long_backhand=1.0, cell_mid_backhand=1.0, cell_short_backhand=1.0))
    for k in range(5):
        assert bh.choose(k).p_WTarget[0] < -0.3       # the opponent's backhand is -x


def test_config_is_checked():
    with pytest.raises(ConfigError, match="inside the opponent's court"):
        IrlStrategy(reward(speed=1.0), IrlStrategyConfig(targets_x=(0.8,)))
    with pytest.raises(ConfigError, match="max_net_clearance"):
        IrlStrategyConfig(min_net_clearance=0.4, max_net_clearance=0.3)


def test_learn_command_writes_a_reward_the_strategy_reads(tmp_path):
    sim = MatchSimulator(MatchConfig(scoring=ScoringConfig(points=3, sets=1), cooperative_rallies=2))
    study = sim.study(default_roster())
    data_path = tmp_path / "rallies.parquet"
    rd.write(study.data, data_path)
    out = tmp_path / "reward.json"
    assert main(["learn", "--data", str(data_path), "--out", str(out), "--method", "MMG"]) == 0
    r = load_reward(out)
    assert r.method == "MMG" and np.linalg.norm(r.weights) == pytest.approx(1.0)
    target = IrlStrategy.from_file(out).choose(3)
    assert SCENE.on_opponent_half(target.p_WTarget)
    assert main(["learn", "--data", str(tmp_path / "missing.csv"), "--out", str(out)]) == 2
