"""The gating network of the Mixture of Motor Primitives (thesis Section 3.2.1, Eqs. 3.1-3.2, Algorithm 2,
Appendix C), pure numpy.

Each primitive i of a library of L carries the augmented state s~_i it was demonstrated in (S,). Its
gating weight in a new augmented state s~ is (Eq. 3.2)

    gamma_i(s~) = exp(-d_i^2 / (2 w^2)) exp(lambda_i^T phi_i(s~)),   phi_i(s~) = [1, k_i(s~)],
    k_i(s~) = exp(-d_i^2 / (2 w^2)),   d_i(s~)^2 = sum_k ((s~_k - s~_ik) / sigma_k)^2,

with sigma_k the library's spread of each component of s~ (`library_spread`, floored by
`GatingConfig.spread_floor`) and w = `GatingConfig.width`. The first factor is the prior's: "movement
primitives associated with augmented states similar to the currently observed one are more likely to
produce successful movements" (a Gaussian of fixed width around s~_i; written as a feature of the
exponent, its weight 1 / w^2 is known, not learned). The learned part lambda_i^T phi_i, on the
Gaussian basis function k_i centred on the primitive's augmented state ("a Gaussian basis function
where the center is given by the augmented state proved to be a good choice") and a constant, is the
primitive's predicted log reward: lambda_i0 + lambda_i1 at its own state, lambda_i0 far from it. The
mixture's responsibilities are c_i = gamma_i / sum_j gamma_j (Eq. 3.1's normalisation); those below
`min_weight` are dropped and the rest renormalised, so that only the primitives that matter are run
and checked.

Learning (Algorithm 2's last lines, Appendix C's weighted linear Bayesian regression): after a trial in
s~ with reward r, every lambda_i is updated by one observation of the target y = ln r weighted by its
responsibility c_i,

    V_i' = (V_i^-1 + beta c_i phi phi^T)^-1,   lambda_i' = V_i' (V_i^-1 lambda_i + beta c_i phi y),

with phi = phi_i(s~) and beta the observations' precision. The target is the reward's logarithm (the
thesis's printed update regresses "r", on the scale of which it gives no number): with y = ln r the
learned factor is the primitive's predicted reward itself, exp(-predicted distance of its returns from
the target): a primitive whose trials miss (5 m, r = e^-5) sees its weight fall e^-5-fold against one
that returns balls near the target. Regressing r itself in the exponent would keep every weight within
a factor e of every other: no weight could collapse, as the thesis reports they did. The features are
bounded (k_i <= 1): trials far from a primitive's state (k_i small) say little about its own state,
and its prediction there cannot run away (a feature that grows with the distance, such as d_i^2
itself, lets one distant success make the primitive look excellent at its own state).

Pruning ("all primitives pi_i where gamma_i converged to zero were effectively removed"): a primitive
is removed from the mixture (weight 0 from then on) when its predicted reward at its own augmented
state, exp(lambda_i0 + lambda_i1), is below `prune_reward` and either its own responsibility there,
c_i(s~_i), has fallen below `prune_weight` after it has carried `prune_after` trials' worth of
responsibility (even where it was demonstrated, its neighbours are expected to do better), or it
has carried `prune_alone` trials' worth (no neighbour is near enough to take its weight). The first
criterion is relative on purpose: a primitive in a neighbourhood where everything fails at first is
not removed early for its company's failures. `GatingState` also keeps, per primitive, the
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

    width: the Gaussians' width w, in units of the library's spread per component of s~: 0.5 lets
        a primitive's prior weight fall to e^-2 one spread away, so that each ball is met by a
        handful of neighbouring primitives (the thesis mixed 8 on average).
    prior_log_reward: the prior lambda_i0 when the demonstration's own reward is unknown: ln r of a
        return 0.3 m from its target.
    prior_std_height, prior_std_local: the prior's standard deviations of lambda_i0 (the predicted
        ln r anywhere) and lambda_i1 (its part at the primitive's own state).
    noise_std: the standard deviation of one trial's ln r about its prediction (beta = 1 / noise^2).
        A return (ln r ~ -0.2) or a miss (-5) spread ln r by 4.8 sqrt(p (1 - p)) for a primitive
        that returns a share p of its balls: 2.1 for p = 3/4, 1.4 for p = 0.9.
    miss_distance: the distance a miss counts as [m] (the thesis: 5 m, "the reward was set close to
        zero"); rewards are floored at exp(-miss_distance).
    min_weight: responsibilities below this are dropped and the rest renormalised.
    prune_reward: a primitive predicted to land its returns 2.5 m from the target at its own state
        (more often missing than returning) may be pruned (module docstring).
    prune_weight, prune_after: module docstring (a half: at its own state the primitive's
        neighbours together are predicted to do better than it, after four trials' worth of
        responsibility; earlier, a primitive mixed with poor neighbours looks as poor as they do).
    prune_alone: 12 trials: on the five-primitive problem below, 6 or 8 let the good primitive be
        pruned after early failures it shared with its neighbours in 2 of 8 seeds, 12 in none.
    posterior: credit each trial's outcome by the mixture of experts' posterior responsibility
        (Jacobs et al. 1991: c_i times the outcome's likelihood under primitive i's prediction,
        normalised) rather than by c_i alone, so that a return is credited to the primitives that
        predict returns. Measured on five primitives of which one returns 95 % of its balls (the
        others 5 %), 200 trials, seeds 1-8: with it the good one is never pruned, its mean weight
        reaches 0.68-1.0 and the last 100 trials return 65-99 %; by c_i alone it was pruned in 1
        of 8 seeds and its weight reached 0.5-0.8 in the others.
    spread_floor: the least spread sigma_k per component of s~ (the ball's position [m] and
        velocity [m/s] at the hit, the time to it [s]): a library whose hits all lie on the
        hitting plane has a spread of millimetres across it, which would make a few millimetres
        decide between primitives. Ignored for augmented states of another size.
    """

    width: float = 0.5
    prior_log_reward: float = -0.3
    prior_std_height: float = 1.0
    prior_std_local: float = 1.0
    noise_std: float = 2.0
    miss_distance: float = 5.0
    min_weight: float = 1e-3
    prune_reward: float = math.exp(-2.5)
    prune_weight: float = 0.5
    prune_after: float = 4.0
    prune_alone: float = 12.0
    spread_floor: tuple[float, ...] = (0.05, 0.05, 0.05, 0.25, 0.25, 0.25, 0.05)
    posterior: bool = True

    def __post_init__(self) -> None:
        require_positive("GatingConfig", width=self.width, prior_std_height=self.prior_std_height,
                         prior_std_local=self.prior_std_local, noise_std=self.noise_std,
                         miss_distance=self.miss_distance, prune_after=self.prune_after,
                         prune_alone=self.prune_alone)
        require_in_range("GatingConfig", "min_weight", self.min_weight, 0.0, 0.5)
        require_in_range("GatingConfig", "prune_weight", self.prune_weight, 0.0, 1.0)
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


def features(s: np.ndarray, states: np.ndarray, spread: np.ndarray,
             width: float = 1.0) -> np.ndarray:
    """phi_i(s~) (L, F) = [1, k_i(s~)], k_i = exp(-d_i^2 / (2 width^2)) the Gaussian basis function
    centred on primitive i's augmented state, for the augmented state s (S,), states (L, S)."""
    return np.stack([np.ones(states.shape[0]), np.exp(-0.5 * _d2(s, states, spread) / width**2)],
                    axis=1)


def _d2(s: np.ndarray, states: np.ndarray, spread: np.ndarray) -> np.ndarray:
    """d_i^2 (L,) of the augmented state s (S,) from each primitive's, in units of the spread."""
    s = np.asarray(s, dtype=float)
    if s.shape != (states.shape[1],) or not np.all(np.isfinite(s)):
        raise DmpError(f"augmented state must be {states.shape[1]} finite numbers, got {s!r}")
    return np.sum(((s - states) / spread) ** 2, axis=1)


def initial_state(n: int, config: GatingConfig, prior_log_reward: np.ndarray | None = None
                  ) -> GatingState:
    """The prior of Algorithm 2's "Initialize" for n primitives: lambda_i = [ln r_i, 0], r_i each
    demonstration's reward (config.prior_log_reward where unknown): every primitive predicted to do
    at any state what its demonstration did."""
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise DmpError(f"a gating network needs at least one primitive, got {n!r}")
    height = np.full(n, config.prior_log_reward)
    if prior_log_reward is not None:
        given = np.asarray(prior_log_reward, dtype=float)
        if given.shape != (n,):
            raise DmpError(f"prior_log_reward must have shape ({n},), got {given.shape}")
        floor = -config.miss_distance
        height = np.where(np.isfinite(given), np.clip(given, floor, 0.0), height)
    means = np.stack([height, np.zeros(n)], axis=1)
    prec = np.zeros((n, N_FEATURES, N_FEATURES))
    prec[:, 0, 0] = 1.0 / config.prior_std_height**2
    prec[:, 1, 1] = 1.0 / config.prior_std_local**2
    z = np.zeros(n)
    return GatingState(means=means, precisions=prec, pruned=np.zeros(n, bool), responsibility=z,
                       success=z.copy(), reward=z.copy())


def predicted_log_reward(state: GatingState, phi: np.ndarray) -> np.ndarray:
    """lambda_i^T phi_i (L,): each primitive's predicted ln r in the augmented state of phi."""
    return np.sum(state.means * phi, axis=1)


def responsibilities(state: GatingState, s: np.ndarray, states: np.ndarray, spread: np.ndarray,
                     config: GatingConfig) -> np.ndarray:
    """c_i (L,): the normalised gating weights in s~ (Eqs. 3.1, 3.2), those below min_weight
    dropped; 0 for pruned primitives."""
    scale = config.scale(spread)
    d2 = _d2(s, states, scale)
    phi = features(s, states, scale, config.width)
    logw = -0.5 * d2 / config.width**2 + predicted_log_reward(state, phi)
    logw = np.where(state.alive(), logw, -np.inf)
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
    phi = features(s, states, config.scale(spread), config.width)       # (L, F)
    if config.posterior:
        # The mixture of experts' posterior responsibility (Jacobs et al. 1991): c_i times the
        # likelihood of the outcome under primitive i's own prediction, normalised.
        mu = predicted_log_reward(state, phi)
        like = c * np.exp(-0.5 * config.beta * (y - mu) ** 2)
        c = like / like.sum() if like.sum() > 0.0 else c
    w = config.beta * c                                                 # (L,)
    prec = state.precisions + w[:, None, None] * phi[:, :, None] * phi[:, None, :]
    rhs = np.einsum("lij,lj->li", state.precisions, state.means) + (w * y)[:, None] * phi
    means = np.linalg.solve(prec, rhs[:, :, None])[:, :, 0]
    resp = state.responsibility + c
    new = replace(state, means=means, precisions=prec, responsibility=resp,
                  success=state.success + c * float(bool(success)), reward=state.reward + c * reward,
                  trials=state.trials + 1)
    candidates = (resp >= config.prune_after) & new.alive()
    if not np.any(candidates):
        return new
    own = own_weights(new, states, spread, config)
    bad = np.exp(means[:, 0] + means[:, 1]) < config.prune_reward   # predicted at its own state
    alone = new.responsibility >= config.prune_alone
    pruned = new.pruned | (candidates & bad & ((own < config.prune_weight) | alone))
    if np.all(pruned):
        pruned = new.pruned   # never prune the last primitives away: keep the mixture's support
    return replace(new, pruned=pruned)


def own_weights(state: GatingState, states: np.ndarray, spread: np.ndarray,
                config: GatingConfig) -> np.ndarray:
    """c_i(s~_i) (L,): each primitive's responsibility at its own augmented state, among the
    primitives not pruned (before the min_weight cut); 0 for pruned ones."""
    scale = config.scale(spread)
    diff = (states[:, None, :] - states[None, :, :]) / scale          # (at i, primitive j, S)
    d2 = np.sum(diff * diff, axis=2)
    k = np.exp(-0.5 * d2 / config.width**2)
    logw = -0.5 * d2 / config.width**2 + state.means[None, :, 0] + state.means[None, :, 1] * k
    logw = np.where(state.alive()[None, :], logw, -np.inf)
    logw -= np.max(logw, axis=1, keepdims=True)
    w = np.exp(logw)
    own = np.diagonal(w) / w.sum(axis=1)
    return np.where(state.alive(), own, 0.0)
