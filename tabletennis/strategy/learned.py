"""The robot's learned strategy: the target on the opponent's court and the net height that maximise a
learned reward given where the opponent is (thesis section 4.4: "the learned reward function can also
be used within the MDP framework for artificial systems such as table tennis robots").

`IrlStrategy` offers the contract of planning.strategy.UniformStrategy, choose(index, attempt=0) ->
Target, plus the opponent's racket-hand position (and velocity) as an optional input; without it the
opponent's position is drawn per ball index from a seeded generator, so the same seed and index
always give the same opponent and target.

Reward file (JSON, versioned; nothing in it is evaluated):
    {"format": "tabletennis.strategy.reward", "version": 1,
     "method": "RE",                               # who learned it (free text)
     "features": ["cell_short_backhand", ...],     # must equal features.FEATURE_NAMES, in order
     "weights": [20 finite numbers],
     "feature_config": {...}}                      # features.FeatureConfig fields (optional)
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from tabletennis.config import from_dict, require_nonnegative, require_positive, to_dict
from tabletennis.errors import ConfigError, DataFormatError
from tabletennis.frames import SceneConfig
from tabletennis.planning.strategy import Target
from tabletennis.strategy.ballistics import BallisticsConfig, FlightTable, Geometry
from tabletennis.strategy.features import FEATURE_NAMES, WIN_LOSS, FeatureConfig, stroke_features

REWARD_FORMAT = "tabletennis.strategy.reward"
REWARD_VERSION = 1


@dataclass(frozen=True)
class LearnedReward:
    """A reward over FEATURE_NAMES: weights (20,), the feature constants it was learned with, and
    which method learned it."""

    weights: np.ndarray
    features: FeatureConfig = field(default_factory=FeatureConfig)
    method: str = ""

    def __post_init__(self) -> None:
        w = np.asarray(self.weights, dtype=float)
        if w.shape != (len(FEATURE_NAMES),) or not np.all(np.isfinite(w)):
            raise ConfigError(f"LearnedReward.weights must be {len(FEATURE_NAMES)} finite numbers, "
                              f"got {self.weights!r}")


def save_reward(reward: LearnedReward, path: str | Path) -> None:
    doc = {"format": REWARD_FORMAT, "version": REWARD_VERSION, "method": reward.method,
           "features": list(FEATURE_NAMES),
           "weights": [float(v) for v in np.asarray(reward.weights, dtype=float)],
           "feature_config": to_dict(reward.features)}
    Path(path).write_text(json.dumps(doc, indent=2) + "\n")


def load_reward(path: str | Path) -> LearnedReward:
    """Reads a reward file; DataFormatError naming the file and the field if it is malformed."""
    path = Path(path)
    src = str(path)
    if not path.is_file():
        raise DataFormatError(f"{src}: no such reward file")
    try:
        doc = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise DataFormatError(f"{src}: not valid JSON: {e}") from e
    if not isinstance(doc, dict):
        raise DataFormatError(f"{src}: expected a JSON object, got {type(doc).__name__}")
    if doc.get("format") != REWARD_FORMAT:
        raise DataFormatError(f"{src}: field 'format': {doc.get('format')!r}, expected "
                              f"{REWARD_FORMAT!r}")
    if doc.get("version") != REWARD_VERSION:
        raise DataFormatError(f"{src}: field 'version': {doc.get('version')!r}, this reader knows "
                              f"version {REWARD_VERSION}")
    if doc.get("features") != list(FEATURE_NAMES):
        raise DataFormatError(f"{src}: field 'features': {doc.get('features')!r} is not the feature "
                              f"list {list(FEATURE_NAMES)}")
    w = doc.get("weights")
    if not isinstance(w, list) or len(w) != len(FEATURE_NAMES):
        raise DataFormatError(f"{src}: field 'weights': expected a list of {len(FEATURE_NAMES)} "
                              f"numbers, got {w!r}")
    for i, v in enumerate(w):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise DataFormatError(f"{src}: field 'weights[{i}]' ({FEATURE_NAMES[i]}): {v!r} is not a "
                                  f"finite number")
    method = doc.get("method", "")
    if not isinstance(method, str):
        raise DataFormatError(f"{src}: field 'method': {method!r} is not a string")
    try:
        fc = from_dict(FeatureConfig, doc.get("feature_config", {}),
                       where=f"{src}: field 'feature_config'")
    except ConfigError as e:
        raise DataFormatError(str(e)) from e
    return LearnedReward(np.array(w, dtype=float), fc, method)


@dataclass(frozen=True)
class IrlStrategyConfig:
    """The learned strategy's candidates and its opponent draw. Units: metres, seconds, world frame.

    seed: the per-ball opponent draws. p_WHit: the nominal hitting point the candidates are flown from
    (the hitting plane y = -0.15; the planner then solves the real hit for the chosen target).
    targets_x, targets_depth: a grid of bounce points (x, depth beyond the net); court_margin: every
    target at least this far inside the lines. min/max_net_clearance: the ball's centre crosses the
    net's plane between these heights above a ball resting on the net's top.
    opponent_x, opponent_y: ranges the opponent's racket hand is drawn from (uniformly);
    opponent_speed: its lateral velocity is drawn from [-opponent_speed, opponent_speed].
    """

    seed: int = 0
    p_WHit: tuple[float, float, float] = (0.0, -0.15, -0.55)
    targets_x: tuple[float, ...] = (-0.6, -0.45, -0.3, -0.15, 0.0, 0.15, 0.3, 0.45, 0.6)
    targets_depth: tuple[float, ...] = (0.3, 0.5, 0.7, 0.9, 1.1, 1.25)
    court_margin: float = 0.05
    min_net_clearance: float = 0.05
    max_net_clearance: float = 0.35
    opponent_x: tuple[float, float] = (-0.7, 0.7)
    opponent_y: tuple[float, float] = (-3.8, -3.3)
    opponent_speed: float = 1.5
    ballistics: BallisticsConfig = field(default_factory=BallisticsConfig)

    def __post_init__(self) -> None:
        require_nonnegative("IrlStrategyConfig", seed=self.seed, court_margin=self.court_margin,
                            min_net_clearance=self.min_net_clearance,
                            opponent_speed=self.opponent_speed)
        require_positive("IrlStrategyConfig", max_net_clearance=self.max_net_clearance)
        if self.max_net_clearance <= self.min_net_clearance:
            raise ConfigError(f"IrlStrategyConfig: max_net_clearance {self.max_net_clearance} must "
                              f"exceed min_net_clearance {self.min_net_clearance}")
        for name in ("opponent_x", "opponent_y"):
            lo, hi = getattr(self, name)
            if not lo <= hi:
                raise ConfigError(f"IrlStrategyConfig.{name} must be (low, high), got "
                                  f"{getattr(self, name)!r}")
        if not self.targets_x or not self.targets_depth:
            raise ConfigError("IrlStrategyConfig.targets_x and targets_depth need values")

    def check(self, scene: SceneConfig) -> None:
        """ConfigError if a target is not `court_margin` inside the opponent's court."""
        for x in self.targets_x:
            for d in self.targets_depth:
                p = np.array([x, scene.y_net - d, scene.table_top_z])
                if not scene.on_opponent_half(p, margin=self.court_margin):
                    raise ConfigError(f"IrlStrategyConfig: target ({x}, {p[1]:.3f}) is not "
                                      f"{self.court_margin} m inside the opponent's court")


class IrlStrategy:
    """Returns the target and net height of highest learned reward for the opponent's position."""

    def __init__(self, reward: LearnedReward, config: IrlStrategyConfig | None = None):
        """config.ballistics holds the physics and the table the targets are planned on (a robot's
        scenario puts its world's ball, impacts and scene there)."""
        self.reward = reward
        self.config = config or IrlStrategyConfig()
        self.scene = self.config.ballistics.scene
        self.config.check(self.scene)
        self.geo = Geometry.make(self.scene, self.config.ballistics.ball)
        self.table = FlightTable.build(self.config.ballistics)
        w = np.array(reward.weights, dtype=float)
        w[WIN_LOSS] = 0.0                  # a choice cannot pick its outcome
        self._w = w
        self.targets = np.array([(x, self.scene.y_net - d) for d in self.config.targets_depth
                                 for x in self.config.targets_x])
        self._cand = self.table.solve(np.array(self.config.p_WHit), self.targets)
        clear = self._cand.z_net - (self.geo.net_top_z + self.geo.ball_radius)
        self._ok = (self._cand.feasible & (clear >= self.config.min_net_clearance)
                    & (clear <= self.config.max_net_clearance))
        if not self._ok.any():
            raise ConfigError("IrlStrategy: no candidate return from p_WHit clears the net within "
                              "the configured clearances")
        ci, k = np.nonzero(self._ok)
        self._ci, self._k = ci, k
        d = self.targets[ci] - np.array(self.config.p_WHit)[None, :2]
        self._alpha_y = np.arctan2(d[:, 0], -d[:, 1])

    @staticmethod
    def from_file(path: str | Path, config: IrlStrategyConfig | None = None) -> "IrlStrategy":
        return IrlStrategy(load_reward(path), config)

    def opponent(self, index: int) -> tuple[np.ndarray, np.ndarray]:
        """The opponent's racket hand (x, y) and velocity drawn for ball `index` (seeded)."""
        c = self.config
        rng = np.random.default_rng([c.seed, int(index), 7])
        p = np.array([rng.uniform(*c.opponent_x), rng.uniform(*c.opponent_y)])
        v = np.array([rng.uniform(-c.opponent_speed, c.opponent_speed), 0.0])
        return p, v

    def rewards(self, p_WOpponent: np.ndarray, v_WOpponent: np.ndarray) -> np.ndarray:
        """The learned reward of every feasible candidate (n,) for this opponent."""
        F = stroke_features(self.targets[self._ci], self._cand.speed_land[self._ci, self._k],
                            self._alpha_y, self._cand.alpha_z_land[self._ci, self._k],
                            np.asarray(p_WOpponent, float), np.asarray(v_WOpponent, float),
                            None, self.reward.features, self.scene)
        return F @ self._w

    def choose(self, index: int, attempt: int = 0, p_WOpponent: np.ndarray | None = None,
               v_WOpponent: np.ndarray | None = None) -> Target:
        """The best target for ball `index` (the opponent drawn for it unless given); attempt k > 0
        returns the best candidate on the k-th best other target (the planner's fallback)."""
        if attempt < 0:
            raise ConfigError(f"attempt must be >= 0, got {attempt!r}")
        if p_WOpponent is None:
            p_WOpponent, v_drawn = self.opponent(index)
            v_WOpponent = v_drawn if v_WOpponent is None else v_WOpponent
        if v_WOpponent is None:
            v_WOpponent = np.zeros(2)
        r = self.rewards(p_WOpponent, v_WOpponent)
        order = np.argsort(-r, kind="stable")
        _, first = np.unique(self._ci[order], return_index=True)
        best_per_target = order[np.sort(first)]          # targets by their best candidate
        j = best_per_target[attempt % len(best_per_target)]
        x, y = self.targets[self._ci[j]]
        return Target(np.array([x, y, self.scene.table_top_z]),
                      float(self._cand.z_net[self._ci[j], self._k[j]]))


def learn_reward(data, method: str = "MMS", horizon: int = 3, config=None) -> LearnedReward:
    """Learns a reward from rally data (data.RallyData) by MMG / MMS / RE (thesis 4.2.2) on the
    thesis's split (the expert's competitive rallies against every other game) and returns it."""
    from tabletennis.strategy.evaluation import EvaluationConfig, Experiment

    ex = Experiment(data, config=config or EvaluationConfig())
    w = ex.learn_all(method, horizon if method == "MMS" else None)
    return LearnedReward(w, ex.config.features, method)
