"""The root Scenario: YAML round trips, misspelt keys are named with their path, seeds derive from one."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import yaml

from tabletennis.errors import ConfigError
from tabletennis.scenario import (Scenario, derived_seeds, dump_scenario, load_scenario,
                                  scenario_from_dict)

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


def test_a_scenario_round_trips_through_yaml(tmp_path):
    chapter3 = load_scenario(SCENARIOS / "thesis_chapter3.yaml")
    for scenario in (Scenario(), Scenario(seed=17), chapter3):
        path = tmp_path / "s.yaml"
        dump_scenario(scenario, path)
        assert load_scenario(path) == scenario


def test_the_shipped_scenarios_are_the_thesis_setups():
    ch2 = load_scenario(SCENARIOS / "thesis_chapter2.yaml")
    assert ch2 == Scenario()
    assert ch2.launcher.target_size == (2.0, 0.75) and ch2.world.ball.drag_coefficient == 0.47
    ch3 = load_scenario(SCENARIOS / "thesis_chapter3.yaml")
    assert ch3.launcher.target_size == (1.1, 0.3)
    assert ch3.world.ball.drag_coefficient == 0.0          # "we neglected air drag"
    assert ch3.planner.strategy.targets_xy == ((0.0, -2.355),)   # the centre of the court


@pytest.mark.parametrize("data, path", [
    ({"world": {"ball": {"drag_coefficent": 0.4}}}, "scenario.world.ball.drag_coefficent"),
    ({"planner": {"stages": {"hitting_duration": 0.3}}}, "scenario.planner.stages.hitting_duration"),
    ({"perception": {"vision": {"noise": [0.0, 0.0, 0.0]}}}, "scenario.perception.vision.noise"),
    ({"launchr": {}}, "scenario.launchr"),
])
def test_a_misspelt_key_anywhere_is_named_with_its_path(data, path):
    with pytest.raises(ConfigError, match=r"unknown field " + re.escape(path) + r"\b"):
        scenario_from_dict(data)


def test_a_misspelt_key_in_a_file_names_the_file_and_the_path(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("world:\n  ball:\n    drag_coefficent: 0.4\n")
    with pytest.raises(ConfigError, match=r"bad\.yaml: unknown field "
                                          r"scenario\.world\.ball\.drag_coefficent"):
        load_scenario(path)


def test_component_seeds_derive_from_the_scenario_seed():
    a, b = Scenario(seed=1), Scenario(seed=2)
    assert a.launcher.seed == derived_seeds(1)["launcher.seed"] != b.launcher.seed
    seeds = [a.launcher.seed, a.perception.vision.seed, a.planner.strategy.seed]
    assert len(set(seeds)) == 3                        # independent streams per component
    assert Scenario(seed=1).with_seed(2) == b
    with pytest.raises(ConfigError, match=r"scenario\.launcher\.seed is 5, but component seeds "
                                          r"derive from scenario\.seed"):
        scenario_from_dict({"seed": 1, "launcher": {"seed": 5}})
    dumped = yaml.safe_load(dump_scenario(a))
    assert scenario_from_dict(dumped) == a               # derived seeds written out load back


def test_bad_root_values_are_named():
    with pytest.raises(ConfigError, match=r"scenario\.seed must be a non-negative integer"):
        Scenario(seed=-3)
    with pytest.raises(ConfigError, match=r"does not exist"):
        load_scenario(SCENARIOS / "nope.yaml")
