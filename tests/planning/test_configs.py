import pytest

from tabletennis.config import from_dict, load_yaml, to_dict
from tabletennis.errors import ConfigError
from tabletennis.planning.hitting_point import HitConfig
from tabletennis.planning.ik import IKConfig
from tabletennis.planning.stage_machine import StageMachineConfig
from tabletennis.planning.strategy import StrategyConfig


@pytest.mark.parametrize("cls", [HitConfig, IKConfig, StageMachineConfig, StrategyConfig])
def test_configs_round_trip_through_yaml_and_reject_unknown_fields(cls, tmp_path):
    import yaml

    default = cls()
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump(to_dict(default)))
    assert load_yaml(cls, path) == default
    with pytest.raises(ConfigError, match="unknown field"):
        from_dict(cls, {"no_such_field": 1})


def test_yaml_values_are_checked():
    with pytest.raises(ConfigError, match="tolerance"):
        from_dict(HitConfig, {"tolerance": 0.0})
    with pytest.raises(ConfigError, match="period"):
        from_dict(StageMachineConfig, {"period": -0.002})
    cfg = from_dict(StrategyConfig, {"seed": 4, "targets_xy": [[0.1, -2.5]], "net_heights": [-0.6]})
    assert cfg.targets_xy == ((0.1, -2.5),)
