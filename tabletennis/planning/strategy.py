"""Where the robot returns the ball: the target on the opponent's court and the net-crossing height.

Thesis section 2.3.3: "we will choose z_net and x_table independently from sets of possible values
according to a uniform distribution". `UniformStrategy` does exactly that; its draws are a pure
function of (seed, index), so a stage machine that keeps only the index of the ball it is playing in its
Context state gets the same target for the same ball in every run, with no generator hidden in `self`.

    strategy = UniformStrategy(StrategyConfig(seed=7), scene=SceneConfig())
    target = strategy.choose(3)          # Target(p_WTarget=(x, y, z_table), z_net=...)

`StrategyConfig.kind` selects the scenario's strategy: "uniform" (this module, the default) or
"irl", the strategy learned by inverse RL from `StrategyConfig.reward` (a reward file). The learned
one lives in tabletennis.strategy, which imports this module, so planning never builds it: the
players build it (players/strategy.py) and hand it to the HitPlanner.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from tabletennis.config import require_nonnegative
from tabletennis.errors import ConfigError
from tabletennis.frames import SceneConfig


@dataclass(frozen=True)
class Target:
    """Where the returned ball should land (ball centre at table height + radius is the landing; its
    (x, y) here, z = the playing surface) and the height z_net [m, world z] its centre should have
    when it crosses the net's plane y = y_net."""

    p_WTarget: np.ndarray
    z_net: float


class StrategyKind(enum.Enum):
    """Which strategy aims the returns."""

    UNIFORM = "uniform"   # the thesis's uniform draws (section 2.3.3): UniformStrategy
    IRL = "irl"           # the learned reward's best target (chapter 4): strategy.learned


@dataclass(frozen=True)
class StrategyConfig:
    """Which strategy, and the uniform target sets (thesis 2.3.3). Units: metres, world frame.

    kind: StrategyKind (module docstring); reward: the reward file (JSON) the "irl" strategy
        maximises (tabletennis.strategy.learned's format), required with "irl" and only with it.

    targets_xy: candidate landing points (x, y) on the opponent's court (y in [-3.04, -1.67] for the
        default scene): three lanes (left, centre, right) at two depths, 0.3-0.4 m inside the lines.
    net_heights: candidate z of the ball's centre over the net; the net's top is at -0.7475, so these
        clear it by 0.12 / 0.17 / 0.22 m.
    """

    seed: int = 0
    targets_xy: tuple[tuple[float, float], ...] = ((-0.4, -2.6), (0.0, -2.6), (0.4, -2.6),
                                                   (-0.4, -2.3), (0.0, -2.3), (0.4, -2.3))
    net_heights: tuple[float, ...] = (-0.63, -0.58, -0.53)
    kind: StrategyKind = StrategyKind.UNIFORM
    reward: str | None = None

    def __post_init__(self) -> None:
        require_nonnegative("StrategyConfig", seed=self.seed)
        if not isinstance(self.kind, StrategyKind):
            raise ConfigError(f"StrategyConfig.kind must be one of "
                              f"{[k.value for k in StrategyKind]}, got {self.kind!r}")
        if self.kind is StrategyKind.IRL and not self.reward:
            raise ConfigError("StrategyConfig.reward: the irl strategy needs a reward file")
        if self.kind is StrategyKind.UNIFORM and self.reward is not None:
            raise ConfigError(f"StrategyConfig.reward: {self.reward!r} is only read by the irl "
                              f"strategy (kind: irl)")
        if not self.targets_xy:
            raise ConfigError("StrategyConfig.targets_xy needs at least one target")
        if not self.net_heights:
            raise ConfigError("StrategyConfig.net_heights needs at least one height")

    def check(self, scene: SceneConfig) -> None:
        """Raises ConfigError if a target is off the opponent's court or a height below the net."""
        for x, y in self.targets_xy:
            p = np.array([x, y, scene.table_top_z])
            if not scene.on_opponent_half(p):
                raise ConfigError(f"StrategyConfig.targets_xy: ({x}, {y}) is not on the opponent's "
                                  f"court (y in [{scene.y_opponent_end}, {scene.y_net}], "
                                  f"|x| <= {0.5 * scene.table_width})")
        for z in self.net_heights:
            if z <= scene.net_top_z:
                raise ConfigError(f"StrategyConfig.net_heights: {z} is not above the net's top "
                                  f"({scene.net_top_z})")


class UniformStrategy:
    """Draws the target and the net height uniformly and independently from the config's sets."""

    def __init__(self, config: StrategyConfig, *, scene: SceneConfig):
        if not isinstance(config, StrategyConfig) or not isinstance(scene, SceneConfig):
            raise ConfigError(f"UniformStrategy needs a StrategyConfig and the scenario's "
                              f"SceneConfig, got {config!r}, {scene!r}")
        self.config = config
        self.scene = scene
        self.config.check(self.scene)

    def choose(self, index: int, attempt: int = 0) -> Target:
        """The target for the `index`-th ball (the same for the same seed and index).

        attempt > 0: an independent fresh draw for the same ball, for when the first target cannot
        be played (the planner's fallback)."""
        key = [self.config.seed, int(index)] + ([int(attempt)] if attempt else [])
        rng = np.random.default_rng(key)
        x, y = self.config.targets_xy[rng.integers(len(self.config.targets_xy))]
        z_net = self.config.net_heights[rng.integers(len(self.config.net_heights))]
        return Target(np.array([x, y, self.scene.table_top_z]), float(z_net))
