"""The gating network of the Mixture of Motor Primitives (thesis Section 3.2.1, Eqs. 3.1-3.2, Algorithm 2,
Appendix C), pure numpy.

Each primitive i of a library of L carries the augmented state s~_i it was demonstrated in (S,). Its
gating weight in a new augmented state s~ is (Eq. 3.2)

    gamma_i(s~) = exp(lambda_i^T phi_i(s~)),   phi_i(s~) = [1, -d_i(s~)^2 / 2],
    d_i(s~)^2 = sum_k ((s~_k - s~_ik) / sigma_k)^2

so gamma_i = exp(lambda_i0) exp(-lambda_i1 d_i^2 / 2) is a Gaussian basis function centred on the
primitive's augmented state ("a Gaussian basis function where the center is given by the augmented
state proved to be a good choice"), of height exp(lambda_i0) and precision lambda_i1 (in units of the
library's spread sigma_k of each component of s~, `library_spread`, floored by
`GatingConfig.spread_floor`). The mixture's responsibilities are
c_i = gamma_i / sum_j gamma_j (Eq. 3.1's normalisation); responsibilities below `min_weight` are dropped
and the rest renormalised, so that only the primitives that matter are run and checked.

Learning (Algorithm 2's last lines, Appendix C's weighted linear Bayesian regression): after a trial in
s~ with reward r, every lambda_i is updated by one observation of the target y = ln r weighted by its
responsibility c_i,

    V_i' = (V_i^-1 + beta c_i phi phi^T)^-1,   lambda_i' = V_i' (V_i^-1 lambda_i + beta c_i phi y),

with phi = phi_i(s~) and beta the observations' precision. The regression target is the reward's
logarithm rather than r itself (the thesis's printed update regresses "r", on the scale of which it
gives no number): with y = ln r, lambda_i^T phi_i is primitive i's predicted log reward, so
gamma_i(s~) is its predicted reward r_i(s~) = exp(-predicted distance of the return from its target):
a primitive that returns balls near the target keeps a weight near 1, one whose trials miss (5 m,
r = e^-5) collapses towards e^-5. Regressing r itself through exp() would keep every weight within a
factor e of every other, so no weight could collapse as the thesis reports they did. The precision
lambda_i1 is kept at least `min_precision` when the weights are formed (a negative one would let a
primitive's weight grow without bound away from its own state; see GatingConfig).

Pruning: a primitive whose predicted reward at its own augmented state, exp(lambda_i0), has fallen
below `prune_reward` after it has carried at least `prune_after` trials' worth of responsibility is
removed from the mixture (weight 0 from then on). `GatingState` also keeps, per primitive, the
responsibility-weighted sums of its trials' successes and rewards: how well a pruned primitive did.

Shapes: L primitives, S = augmented-state size, F = 2 features.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from tabletennis.config import require_in_range, require_positive
from tabletennis.errors import ConfigError, DmpError

N_FEATURES = 2


@dataclass(frozen=True)
class GatingConfig:
    """The gating network's prior, learning and pruning constants (the thesis gives none).

    width: the prior Gaussian's width, in units of the library's spread per component of s~ (prior
        lambda_i1 = 1 / width^2): 0.5 lets a primitive's weight fall to e^-2 one spread away, so each
        ball is met by a handful of neighbouring primitives (the thesis mixed 8 on average).
    prior_log_reward: the prior lambda_i0 when the demonstration's own reward is unknown: ln r of a
        return 0.3 m from its target. A demonstration with a known reward starts from ln of it.
    prior_std_height, prior_std_precision: the prior's standard deviations of lambda_i0, lambda_i1.
    noise_std: the standard deviation of one trial's ln r about its prediction (beta = 1 / noise^2).
        A return (ln r ~ -0.2) or a miss (-5) spread ln r by 4.8 sqrt(p (1 - p)) for a primitive
        that returns a share p of its balls: 2.1 for p = 3/4, 1.4 for p = 0.9. With 1.5, three
        missing trials of full responsibility bring a primitive from the prior to pruning.
    miss_distance: the distance a miss counts as [m] (the thesis: 5 m, "the reward was set close to
        zero"); rewards are floored at exp(-miss_distance).
    min_weight: responsibilities below this are dropped and the rest renormalised.
    min_precision_fraction: the least lambda_i1 used to form the weights, as a share of the prior's
        1 / width^2: a primitive's weight may widen to 1 / sqrt(0.5) = 1.4 times the prior's width.
        A primitive that does worse than its neighbours sees its trials' rewards rise away from its
        own state (where they take over) and would otherwise widen without end.
    prune_reward, prune_after: module docstring (a primitive predicted to land its returns 2.5 m from
        the target, i.e. more often missing than returning, after one trial's responsibility).
    spread_floor: the least spread sigma_k per component of s~ (the ball's position [m] and
        velocity [m/s] at the hit): a library whose hits all lie on the hitting plane has a spread
        of millimetres across it, which would make a few millimetres decide between primitives.
        Ignored for augmented states of another size.
    """

    width: float = 0.5
    prior_log_reward: float = -0.3
    prior_std_height: float = 1.0
    prior_std_precision: float = 1.0
    noise_std: float = 1.5
    miss_distance: float = 5.0
    min_weight: float = 1e-3
    min_precision_fraction: float = 0.5
    prune_reward: float = math.exp(-2.5)
    prune_after: float = 1.0
    spread_floor: tuple[float, ...] = (0.05, 0.05, 0.05, 0.25, 0.25, 0.25)

    def __post_init__(self) -> None:
        require_positive("GatingConfig", width=self.width, prior_std_height=self.prior_std_height,
                         prior_std_precision=self.prior_std_precision, noise_std=self.noise_std,
                         miss_distance=self.miss_distance, prune_after=self.prune_after)
        require_in_range("GatingConfig", "min_weight", self.min_weight, 0.0, 0.5)
        require_in_range("GatingConfig", "min_precision_fraction", self.min_precision_fraction,
                         1e-3, 1.0)
        require_in_range("GatingConfig", "prune_reward", self.prune_reward, 0.0, 1.0)
        if not all(isinstance(f, (int, float)) and math.isfinite(f) and f > 0.0
                   for f in self.spread_floor):
            raise ConfigError(f"GatingConfig.spread_floor must be positive numbers, got "
                              f"{self.spread_floor!r}")
        if not (math.isfinite(self.prior_log_reward) and self.prior_log_reward <= 0.0):
            raise ConfigError(f"GatingConfig.prior_log_reward must be a finite number <= 0 (ln of a "
                              f"reward in (0, 1]), got {self.prior_log_reward!r}")

    @property
    def beta(self) -> float:
        return 1.0 / self.noise_std**2

    @property
    def min_precision(self) -> float:
        return self.min_precision_fraction / self.width**2

    def scale(self, spread: np.ndarray) -> np.ndarray:
        """The per-component scale of d_i: the library's spread, at least spread_floor."""
        floor = np.asarray(self.spread_floor, dtype=float)
        return np.maximum(spread, floor) if floor.shape == np.shape(spread) else spread


@dataclass(frozen=True, eq=False)
class GatingState:
    """The gating network's learned state: the posterior of each lambda_i (means (L, F), precisions
    (L, F, F) = V_i^-1), the pruned flags (L,), and per primitive the responsibility-weighted sums of
    its trials' count, successes and rewards (L,) each; trials: the number of updates so far."""

    means: np.ndarray
    precisions: np.ndarray
    pruned: np.ndarray
    responsibility: np.ndarray
    success: np.ndarray
    reward: np.ndarray
    trials: int = 0

    def __post_init__(self) -> None:
        L = self.means.shape[0]
        shapes = {"means": (L, N_FEATURES), "precisions": (L, N_FEATURES, N_FEATURES),
                  "pruned": (L,), "responsibility": (L,), "success": (L,), "reward": (L,)}
        for name, shape in shapes.items():
            a = np.asarray(getattr(self, name))
            if a.shape != shape:
                raise DmpError(f"GatingState.{name} must have shape {shape}, got {a.shape}")
            if a.dtype != bool and not np.all(np.isfinite(a)):
                raise DmpError(f"GatingState.{name} must be finite")

    @property
    def size(self) -> int:
        return self.means.shape[0]

    def alive(self) -> np.ndarray:
        return ~np.asarray(self.pruned, dtype=bool)

    def mean_success(self) -> np.ndarray:
        """Each primitive's responsibility-weighted success rate over its trials (NaN if none)."""
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(self.responsibility > 0, self.success / self.responsibility, np.nan)


def library_spread(states: np.ndarray) -> np.ndarray:
    """sigma (S,): the standard deviation of each component of the library's augmented states
    (L, S); 1 for a component that does not vary (it then never separates primitives)."""
    states = np.asarray(states, dtype=float)
    if states.ndim != 2 or states.shape[0] < 1 or states.shape[1] < 1:
        raise DmpError(f"augmented states must have shape (L, S) with L, S >= 1, got {states.shape}")
    sd = states.std(axis=0)
    return np.where(sd > 1e-9 * (1.0 + np.abs(states).max(axis=0)), sd, 1.0)


def features(s: np.ndarray, states: np.ndarray, spread: np.ndarray) -> np.ndarray:
    """phi_i(s~) (L, F) = [1, -d_i^2 / 2] for the augmented state s (S,), states (L, S)."""
    s = np.asarray(s, dtype=float)
    if s.shape != (states.shape[1],) or not np.all(np.isfinite(s)):
        raise DmpError(f"augmented state must be {states.shape[1]} finite numbers, got {s!r}")
    d2 = np.sum(((s - states) / spread) ** 2, axis=1)
    return np.stack([np.ones_like(d2), -0.5 * d2], axis=1)


def initial_state(n: int, config: GatingConfig, prior_log_reward: np.ndarray | None = None
                  ) -> GatingState:
    """The prior of Algorithm 2's "Initialize" for n primitives: lambda_i = [ln r_i, 1 / width^2],
    r_i each demonstration's reward (config.prior_log_reward where unknown)."""
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise DmpError(f"a gating network needs at least one primitive, got {n!r}")
    height = np.full(n, config.prior_log_reward)
    if prior_log_reward is not None:
        given = np.asarray(prior_log_reward, dtype=float)
        if given.shape != (n,):
            raise DmpError(f"prior_log_reward must have shape ({n},), got {given.shape}")
        floor = -config.miss_distance
        height = np.where(np.isfinite(given), np.clip(given, floor, 0.0), height)
    means = np.stack([height, np.full(n, 1.0 / config.width**2)], axis=1)
    prec = np.zeros((n, N_FEATURES, N_FEATURES))
    prec[:, 0, 0] = 1.0 / config.prior_std_height**2
    prec[:, 1, 1] = 1.0 / config.prior_std_precision**2
    z = np.zeros(n)
    return GatingState(means=means, precisions=prec, pruned=np.zeros(n, bool), responsibility=z,
                       success=z.copy(), reward=z.copy())


def log_weights(state: GatingState, phi: np.ndarray, config: GatingConfig) -> np.ndarray:
    """lambda_i^T phi_i (L,), with lambda_i1 floored at min_precision; -inf for pruned primitives."""
    lam = state.means.copy()
    lam[:, 1] = np.maximum(lam[:, 1], config.min_precision)
    out = np.sum(lam * phi, axis=1)
    return np.where(state.alive(), out, -np.inf)


def responsibilities(state: GatingState, s: np.ndarray, states: np.ndarray, spread: np.ndarray,
                     config: GatingConfig) -> np.ndarray:
    """c_i (L,): the normalised gating weights in s~ (Eq. 3.1), those below min_weight dropped."""
    logw = log_weights(state, features(s, states, config.scale(spread)), config)
    if not np.any(np.isfinite(logw)):
        raise DmpError("every primitive of the library has been pruned; the mixture is empty")
    w = np.exp(logw - np.max(logw))
    c = w / w.sum()
    c = np.where(c >= config.min_weight, c, 0.0)
    return c / c.sum()


def reward_of(distance: float | None, config: GatingConfig) -> float:
    """The trial's reward exp(-distance) (thesis 3.3.3), a miss (None, or beyond miss_distance)
    counting as miss_distance."""
    if distance is None or not math.isfinite(distance) or distance > config.miss_distance:
        distance = config.miss_distance
    if distance < 0.0:
        raise DmpError(f"a distance to the target cannot be negative, got {distance!r}")
    return math.exp(-distance)


def update(state: GatingState, s: np.ndarray, c: np.ndarray, reward: float, success: bool,
           states: np.ndarray, spread: np.ndarray, config: GatingConfig) -> GatingState:
    """Algorithm 2's update of every lambda_i after a trial in s~ (S,) with responsibilities c (L,),
    reward r in (0, 1] and its success; then the pruning rule (module docstring)."""
    c = np.asarray(c, dtype=float)
    if c.shape != (state.size,) or not np.all(np.isfinite(c)) or np.any(c < 0.0):
        raise DmpError(f"responsibilities must be {state.size} finite non-negative numbers, got "
                       f"shape {c.shape}")
    if not (math.isfinite(reward) and 0.0 < reward <= 1.0):
        raise DmpError(f"a reward must lie in (0, 1], got {reward!r}")
    y = max(math.log(reward), -config.miss_distance)
    phi = features(s, states, config.scale(spread))                     # (L, F)
    w = config.beta * c                                                 # (L,)
    prec = state.precisions + w[:, None, None] * phi[:, :, None] * phi[:, None, :]
    rhs = np.einsum("lij,lj->li", state.precisions, state.means) + (w * y)[:, None] * phi
    means = np.linalg.solve(prec, rhs[:, :, None])[:, :, 0]
    resp = state.responsibility + c
    new = replace(state, means=means, precisions=prec, responsibility=resp,
                  success=state.success + c * float(bool(success)), reward=state.reward + c * reward,
                  trials=state.trials + 1)
    pruned = new.pruned | ((np.exp(means[:, 0]) < config.prune_reward)
                           & (resp >= config.prune_after))
    if np.all(pruned):
        pruned = new.pruned   # never prune the last primitives away: keep the mixture's support
    return replace(new, pruned=pruned)
