import numpy as np
import pytest

from tabletennis.frames import SceneConfig
from tabletennis.config import from_dict
from tabletennis.errors import ConfigError
from tabletennis.planning.strategy import StrategyConfig, UniformStrategy


def test_same_seed_same_targets_and_draws_stay_in_the_sets():
    a = UniformStrategy(StrategyConfig(seed=3), scene=SceneConfig())
    b = UniformStrategy(StrategyConfig(seed=3), scene=SceneConfig())
    cfg = a.config
    for k in range(50):
        ta, tb = a.choose(k), b.choose(k)
        np.testing.assert_array_equal(ta.p_WTarget, tb.p_WTarget)
        assert ta.z_net == tb.z_net
        assert tuple(ta.p_WTarget[:2]) in cfg.targets_xy
        assert ta.z_net in cfg.net_heights
        assert a.scene.on_opponent_half(ta.p_WTarget)


def test_draws_are_uniform_and_independent():
    s = UniformStrategy(StrategyConfig(seed=1), scene=SceneConfig())
    n = 3000
    draws = [s.choose(k) for k in range(n)]
    t_idx = np.array([s.config.targets_xy.index(tuple(d.p_WTarget[:2])) for d in draws])
    z_idx = np.array([s.config.net_heights.index(d.z_net) for d in draws])
    joint = np.zeros((len(s.config.targets_xy), len(s.config.net_heights)))
    np.add.at(joint, (t_idx, z_idx), 1)
    expected = n / joint.size
    # every cell within 5 standard deviations of a uniform, independent draw
    assert np.all(np.abs(joint - expected) < 5 * np.sqrt(expected))


def test_bad_sets_are_rejected():
    with pytest.raises(ConfigError, match="opponent"):
        UniformStrategy(StrategyConfig(targets_xy=((0.0, -1.0),)), scene=SceneConfig())
    with pytest.raises(ConfigError, match="net"):
        UniformStrategy(StrategyConfig(net_heights=(-0.8,)), scene=SceneConfig())
    with pytest.raises(ConfigError, match="targets_xy"):
        from_dict(StrategyConfig, {"targets_xy": []})


def test_fallback_attempts_are_fresh_reproducible_draws():
    s = UniformStrategy(StrategyConfig(seed=2), scene=SceneConfig())
    first = [s.choose(k).p_WTarget for k in range(40)]
    again = [s.choose(k, 0).p_WTarget for k in range(40)]
    alt = [s.choose(k, 1).p_WTarget for k in range(40)]
    assert all(np.array_equal(a, b) for a, b in zip(first, again))
    assert all(np.array_equal(a, b) for a, b in zip(alt, [s.choose(k, 1).p_WTarget
                                                          for k in range(40)]))
    assert sum(not np.array_equal(a, b) for a, b in zip(first, alt)) > 20


def test_the_strategy_kind_is_checked_and_the_learned_one_is_not_built_by_planning():
    from tabletennis.planning.config import PlannerConfig
    from tabletennis.planning.planner import HitPlanner
    from tabletennis.planning.strategy import StrategyKind

    from ..support import thesis_model

    assert StrategyConfig().kind is StrategyKind.UNIFORM
    with pytest.raises(ConfigError, match="reward"):
        StrategyConfig(kind=StrategyKind.IRL)
    with pytest.raises(ConfigError, match="reward"):
        StrategyConfig(reward="r.json")                  # uniform reads no reward
    with pytest.raises(ConfigError, match="kind"):
        from_dict(StrategyConfig, {"kind": "greedy"})
    irl = from_dict(StrategyConfig, {"kind": "irl", "reward": "r.json"})
    assert irl.kind is StrategyKind.IRL and irl.reward == "r.json"
    config = PlannerConfig(strategy=irl)
    with pytest.raises(ConfigError, match="players.strategy"):
        HitPlanner(config, model=thesis_model())        # planning cannot build the learned one
    given = UniformStrategy(StrategyConfig(), scene=SceneConfig())
    assert HitPlanner(config, model=thesis_model(), strategy=given).strategy is given
