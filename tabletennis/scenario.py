"""The root configuration: one `Scenario` holds everything that defines a simulated session.

    scenario = load_scenario("scenarios/thesis_chapter2.yaml")
    world = World(scenario.world)                       # the world builds the one ball model ...
    launcher = Launcher(scenario.launcher, model=world.ball_model)   # ... and hands it on
    perception = add_perception(world.builder, world, scenario.perception,
                                plane=scenario.planner.plane)

Every component is built from its part of the scenario, and every component that flies the ball is
handed the world's ball model (`World.ball_model`, or `BallModel.from_world(scenario.world)` where
no world is built): none builds a ball model of its own, so no component plans or predicts with other
physics than the world it plays in.

Randomness: `seed` seeds every random draw of the scenario. The components' own seeds (the launcher's
serves, the camera's noise, the strategy's targets) are derived from it (`derived_seeds`): the same
scenario seed gives the same serves, noise and targets. Write `seed` in a scenario file; a
component's seed written there must equal the derived one (a scenario dumped by `dump_scenario`
round-trips), anything else is an error naming the field.

Files: YAML, read by the typed loader (config.py). A misspelt key anywhere is an error naming its path,
e.g. `scenario.world.ball.drag_coefficent: unknown field`. `scenarios/` ships the thesis's chapter-2
setup (the biomimetic player against the launcher's 2 m x 0.75 m area) and its chapter-3 setup
(1.1 m x 0.3 m, section 3.3.3).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from tabletennis.config import from_dict, to_dict
from tabletennis.control.controller import ControllerConfig
from tabletennis.errors import ConfigError
from tabletennis.perception.config import PerceptionConfig
from tabletennis.planning.config import PlannerConfig
from tabletennis.primitives.momp_config import MompConfig
from tabletennis.world.config import WorldConfig
from tabletennis.world.launcher import LauncherConfig

#: The components whose seeds derive from the scenario's, in derivation order (never reorder: the
#: k-th name's seed is SeedSequence([seed, k])'s first word).
SEEDED = ("launcher.seed", "perception.vision.seed", "planner.strategy.seed")


def derived_seeds(seed: int) -> dict[str, int]:
    """The components' seeds (SEEDED) derived from a scenario seed."""
    return {name: int(np.random.SeedSequence([seed, k]).generate_state(1)[0])
            for k, name in enumerate(SEEDED)}


@dataclass(frozen=True)
class Scenario:
    """Everything that defines a simulated session (module docstring)."""

    world: WorldConfig = field(default_factory=WorldConfig)
    launcher: LauncherConfig = field(default_factory=LauncherConfig)
    perception: PerceptionConfig = field(default_factory=PerceptionConfig)
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    momp: MompConfig = field(default_factory=MompConfig)   # the learned player (players/momp.py)
    seed: int = 0

    def __post_init__(self) -> None:
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ConfigError(f"scenario.seed must be a non-negative integer, got {self.seed!r}")
        for name, value in derived_seeds(self.seed).items():
            object.__setattr__(self, *_replaced(self, name.split("."), value))

    def with_seed(self, seed: int) -> "Scenario":
        """The same scenario with another seed (and the component seeds derived from it)."""
        return dataclasses.replace(self, seed=seed)


def _replaced(obj, path: list[str], value):
    """(first field name, its value with path set to value): a nested dataclasses.replace."""
    head, rest = path[0], path[1:]
    child = getattr(obj, head)
    if not rest:
        return head, value
    name, new = _replaced(child, rest, value)
    return head, dataclasses.replace(child, **{name: new})


def scenario_from_dict(data, *, where: str = "scenario") -> Scenario:
    """A Scenario from plain data; component seeds, if given, must equal the derived ones."""
    scenario = from_dict(Scenario, data, where=where)
    if isinstance(data, dict):
        for name, value in derived_seeds(scenario.seed).items():
            given = _lookup(data, name.split("."))
            if given is not None and given != value:
                raise ConfigError(
                    f"{where}.{name} is {given!r}, but component seeds derive from {where}.seed "
                    f"({scenario.seed}: {name} = {value}); set {where}.seed instead")
    return scenario


def _lookup(data: dict, path: list[str]):
    for key in path:
        if not isinstance(data, dict) or key not in data:
            return None
        data = data[key]
    return data


def load_scenario(path: str | Path) -> Scenario:
    """Loads a Scenario from a YAML file (module docstring)."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"scenario file {str(path)!r} does not exist")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as e:
        raise ConfigError(f"scenario file {str(path)!r} is not valid YAML: {e}") from e
    try:
        return scenario_from_dict(data)
    except ConfigError as e:
        raise ConfigError(f"{path}: {e}") from None


def dump_scenario(scenario: Scenario, path: str | Path | None = None) -> str:
    """The scenario as YAML text (written to `path` if given)."""
    text = yaml.safe_dump(to_dict(scenario), sort_keys=False)
    if path is not None:
        Path(path).write_text(text)
    return text




def add_scenario_argument(parser) -> None:
    """`--scenario FILE.yaml` for scripts (examples, benchmarks): the scenario to run."""
    parser.add_argument("--scenario", type=Path, default=None, metavar="FILE.yaml",
                        help="a scenario file (default: the thesis's chapter-2 setup, "
                             "scenarios/thesis_chapter2.yaml)")


def scenario_or_default(path: str | Path | None) -> Scenario:
    """The scenario in `path`, or the default Scenario (the thesis's chapter-2 setup) if None."""
    return load_scenario(path) if path is not None else Scenario()
