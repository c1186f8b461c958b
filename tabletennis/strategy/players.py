"""Simulated table tennis players: a reward over the thesis's features that they choose their strokes
by (a softmax), and a skill that decides how well they execute and how far they reach.

The roster mirrors thesis section 4.3.1: five naive subjects, one skilled, one expert and the fixed
skilled opponent. Each player has one reward for competitive play and one for cooperative play
(condition 1, and the opponent's "nice" play in condition 2). We set these rewards; the IRL methods
must find the expert's again from the data (benchmarks/irl_recovery.py).

    roster = default_roster(planted=THESIS_EXPERT)      # or CONTROL_EXPERT
    expert = roster.subjects["Expert"]
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from tabletennis.config import require_in_range, require_nonnegative, require_positive
from tabletennis.errors import ConfigError
from tabletennis.strategy.features import FEATURE_NAMES, INDEX, N_FEATURES, WIN_LOSS

Weights = tuple[tuple[str, float], ...]


def reward_vector(weights: Weights, owner: str = "reward") -> np.ndarray:
    """(name, weight) pairs -> the (20,) weight vector over FEATURE_NAMES (unnamed features 0).
    A player cannot choose the terminal feature, so win_loss may not be planted."""
    w = np.zeros(N_FEATURES)
    for name, value in weights:
        if name not in INDEX:
            raise ConfigError(f"{owner}: unknown feature {name!r}; known: {list(FEATURE_NAMES)}")
        if INDEX[name] == WIN_LOSS:
            raise ConfigError(f"{owner}: win_loss is an outcome, not something a stroke chooses")
        if not np.isfinite(value):
            raise ConfigError(f"{owner}: weight of {name!r} must be finite, got {value!r}")
        w[INDEX[name]] = float(value)
    return w


@dataclass(frozen=True)
class Skill:
    """How a player executes and reaches. SI units.

    rationality: beta of the softmax pi(a|s) ~ exp(beta r(s, a)). speed_noise: relative std of the
    launch speed; elevation_noise, direction_noise: std of the launch elevation / azimuth [rad].
    pressure: growth of the noise with how stretched the player was (noise x (1 + pressure x
    stretch)). backhand_noise: extra noise factor on balls met on the backhand side.
    reach [m]: racket reach around the hand's position without moving; move_speed [m/s]; reaction [s].
    error_rate: chance of an unforced miss of a comfortable ball. fast_ball: speed [m/s] above which
    each further m/s adds fast_error to the miss chance. margin: the stretch (time needed / time
    available) over [1 - margin, 1] in which the return chance falls to 0.
    recovery: time constant [s] of the hand's return to its home after a stroke.
    """

    rationality: float = 6.0
    speed_noise: float = 0.04
    elevation_noise: float = 0.02
    direction_noise: float = 0.02
    pressure: float = 1.0
    backhand_noise: float = 0.0
    reach: float = 0.55
    move_speed: float = 2.5
    reaction: float = 0.2
    error_rate: float = 0.03
    fast_ball: float = 9.0
    fast_error: float = 0.02
    margin: float = 0.5
    recovery: float = 0.8

    def __post_init__(self) -> None:
        require_positive("Skill", rationality=self.rationality, move_speed=self.move_speed,
                         margin=self.margin, recovery=self.recovery)
        require_nonnegative("Skill", speed_noise=self.speed_noise,
                            elevation_noise=self.elevation_noise,
                            direction_noise=self.direction_noise, pressure=self.pressure,
                            backhand_noise=self.backhand_noise, reach=self.reach,
                            reaction=self.reaction, fast_ball=self.fast_ball,
                            fast_error=self.fast_error)
        require_in_range("Skill", "error_rate", self.error_rate, 0.0, 1.0)

    def return_chance(self, stretch: float, speed: float) -> float:
        """Probability of getting a ball back that needs `stretch` (time needed / time available)
        and arrives at `speed` [m/s]."""
        if stretch >= 1.0:
            return 0.0
        reach = min(1.0, (1.0 - stretch) / self.margin)
        miss = self.error_rate + self.fast_error * max(0.0, speed - self.fast_ball)
        return float(reach * max(0.0, 1.0 - miss))


@dataclass(frozen=True)
class PlayerConfig:
    """One simulated player: a name, a skill, and the rewards he plays by (feature name, weight).

    home: where his racket hand waits, (x, y) in his own frame (as if at the near end) [m]."""

    name: str
    skill: Skill = field(default_factory=Skill)
    competitive: Weights = ()
    cooperative: Weights = ()
    home: tuple[float, float] = (-0.05, 0.25)

    def __post_init__(self) -> None:
        if not self.name:
            raise ConfigError("PlayerConfig.name must be a non-empty string")
        reward_vector(self.competitive, f"PlayerConfig({self.name}).competitive")
        reward_vector(self.cooperative, f"PlayerConfig({self.name}).cooperative")

    def reward(self, cooperative: bool) -> np.ndarray:
        return reward_vector(self.cooperative if cooperative else self.competitive, self.name)


def softmax_choice(rewards: np.ndarray, rationality: float, rng: np.random.Generator) -> int:
    """Draws index i with probability exp(beta r_i) / sum_j exp(beta r_j) (rewards (n,), n >= 1)."""
    a = rationality * (rewards - rewards.max())
    p = np.exp(a)
    p /= p.sum()
    return int(rng.choice(len(p), p=p))


# The rewards we plant -------------------------------------------------------------------------------

#: The strategy the thesis found for its expert (section 4.3.2): cross to the backhand (alpha_y < 0,
#: backhand cells), far from the opponent's racket sideways, flat (alpha_z < 0), away from his elbow,
#: against his movement, and not short behind the net.
THESIS_EXPERT: Weights = (
    ("cell_short_backhand", 0.1), ("cell_mid_backhand", 0.5), ("cell_long_backhand", 0.9),
    ("cell_short_middle", -0.5), ("cell_short_forehand", -0.6), ("cell_mid_forehand", -0.3),
    ("cell_long_forehand", -0.1),
    ("dist_opp_side", 3.0), ("alpha_z", -3.0), ("alpha_y", -1.0), ("elbow", -0.6),
    ("opp_motion", 0.5), ("speed", 0.6), ("edge_depth", 0.3),
)
#: A control with none of those elements (their weights are 0): the middle of the table at any
#: depth, away from the side lines (a safe player's preferences, here held with the expert's skill).
CONTROL_EXPERT: Weights = (
    ("cell_short_middle", 0.8), ("cell_mid_middle", 0.8), ("cell_long_middle", 0.8),
    ("edge_side", -1.5), ("opp_motion", 0.6), ("dist_opp_depth", 0.8),
)
#: Cooperative play (condition 1): towards the opponent, slow, safe arcs, to the middle.
COOPERATIVE: Weights = (
    ("dist_opp_side", -3.0), ("dist_opp_depth", -0.5), ("speed", -1.5), ("alpha_z", 1.0),
    ("cell_mid_middle", 0.5), ("cell_long_middle", 0.5), ("edge_side", -0.8), ("edge_depth", -0.5),
)
#: What an unsure player does: keep the ball in the middle, away from the lines.
SAFE: Weights = (
    ("cell_mid_middle", 0.6), ("cell_long_middle", 0.3), ("edge_side", -0.8), ("edge_depth", -0.4),
)
#: The fixed opponent's competitive play: moderately away from the subject, fairly flat.
OPPONENT_COMPETITIVE: Weights = (
    ("dist_opp_side", 2.0), ("alpha_z", -0.8), ("speed", 0.8), ("cell_short_middle", -0.4),
    ("edge_side", -0.6),
)

#: Features a naive player's personal quirks may touch: not the thesis's key elements, so that the
#: naive players' average carries none of them by itself.
_QUIRK_FEATURES = ("cell_mid_middle", "cell_long_middle", "cell_short_middle", "edge_side",
                   "edge_depth", "dist_opp_depth", "speed", "opp_motion", "elbow")

EXPERT_SKILL = Skill(rationality=8.0, speed_noise=0.02, elevation_noise=0.01, direction_noise=0.012,
                     pressure=0.8, reach=0.6, move_speed=3.0, reaction=0.16, error_rate=0.02,
                     fast_ball=5.0, fast_error=0.04)
SKILLED_SKILL = Skill(rationality=8.0, speed_noise=0.02, elevation_noise=0.01,
                      direction_noise=0.012, pressure=0.8, reach=0.6, move_speed=3.0,
                      reaction=0.16, error_rate=0.02, fast_ball=5.0, fast_error=0.04)
NAIVE_SKILL = Skill(rationality=3.0, speed_noise=0.05, elevation_noise=0.022, direction_noise=0.025,
                    pressure=1.5, reach=0.55, move_speed=2.6, reaction=0.2, error_rate=0.04,
                    fast_ball=4.0, fast_error=0.05)
OPPONENT_SKILL = Skill(rationality=8.0, speed_noise=0.015, elevation_noise=0.008,
                       direction_noise=0.01, pressure=2.0, backhand_noise=0.8, reach=0.6,
                       move_speed=3.0, reaction=0.17, error_rate=0.01, fast_ball=4.5,
                       fast_error=0.06)


@dataclass(frozen=True)
class Roster:
    """The subjects (name -> PlayerConfig, in the thesis's order) and the fixed opponent."""

    subjects: dict[str, PlayerConfig]
    opponent: PlayerConfig
    expert: str = "Expert"

    def __post_init__(self) -> None:
        if self.expert not in self.subjects:
            raise ConfigError(f"Roster.expert {self.expert!r} is not one of the subjects "
                              f"{list(self.subjects)}")


def default_roster(planted: Weights = THESIS_EXPERT, seed: int = 0,
                   naive_skill: Skill = NAIVE_SKILL) -> Roster:
    """Naive 1-5, Skilled 1 and the Expert (thesis 4.3.1) against the fixed opponent.

    Naive 2 plays by the expert's reward with a naive's execution (the thesis's reading of its
    Naive 2); Skilled 1 executes like the expert but plays safe; the other naive players play safe
    with personal quirks (seeded, centred over the four so that they average out)."""
    rng = np.random.default_rng([seed, 4321])
    quirks = rng.normal(0.0, 0.4, size=(4, len(_QUIRK_FEATURES)))
    quirks -= quirks.mean(axis=0, keepdims=True)
    safe = dict(SAFE)
    subjects: dict[str, PlayerConfig] = {}
    q = 0
    for i in range(1, 6):
        name = f"Naive {i}"
        if i == 2:
            subjects[name] = PlayerConfig(name, naive_skill, planted, COOPERATIVE)
            continue
        w = dict(safe)
        for f, dq in zip(_QUIRK_FEATURES, quirks[q]):
            w[f] = w.get(f, 0.0) + float(dq)
        q += 1
        subjects[name] = PlayerConfig(name, naive_skill, tuple(w.items()), COOPERATIVE)
    subjects["Skilled 1"] = PlayerConfig("Skilled 1", SKILLED_SKILL, SAFE, COOPERATIVE)
    subjects["Expert"] = PlayerConfig("Expert", EXPERT_SKILL, planted, COOPERATIVE)
    opponent = PlayerConfig("Opponent", OPPONENT_SKILL, OPPONENT_COMPETITIVE, COOPERATIVE)
    return Roster(subjects, opponent)
