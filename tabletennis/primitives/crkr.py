"""Cost-regularised Kernel Regression (thesis Section 3.2.2 and Appendix B, after Kober et al. 2012),
pure numpy: a stochastic policy for the meta-parameters delta of a motor policy given the state s,

    mu(delta | s) = N(delta | delta_bar(s), Sigma(s)),
    delta_bar(s) = k(s)^T (K + phi C)^-1 D                                       (Eq. 5.11)
    Sigma(s)     = k(s, s) + phi - k(s)^T (K + phi C)^-1 k(s)                     (Eq. 5.12)

from N earlier trials: their states S (N, n), the meta-parameters tried D (N, m), and their costs
C = diag(c_n), c_n = 1 / r_n for the rewards r_n in (0, 1]; phi is the ridge factor. The kernel is
Gaussian in the states scaled per component (`scale`, e.g. the data's spread): k(s, s') =
exp(-|(s - s') / (width scale)|^2 / 2), so k(s, s) = 1. A costly trial counts as a noisy observation
(its ridge phi c_n is large): it pulls the mean less and leaves the variance high, so the policy
explores there; cheap trials pin the mean and shrink the variance near them.

Sigma(s) is one number per state, the variance of every meta-parameter in units of its own scale:
the policy's draw is delta = delta_bar + sqrt(Sigma) `output_scale` * xi, xi ~ N(0, I), output_scale
(m,) the meta-parameters' spread (their units: rad, rad/s, s). With equal costs c and phi c =
sigma_noise^2 / output_scale^2, CrKR is Gaussian-process regression with prior variance
output_scale^2 and observation noise sigma_noise: output_scale^2 Sigma(s) is then the predictive
variance of a new observation, which is what makes the exploration calibrated.

Shapes: N trials, n state components, m meta-parameters.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import cho_factor, cho_solve

from tabletennis.config import require_positive
from tabletennis.errors import ConfigError, DmpError


@dataclass(frozen=True)
class CrkrConfig:
    """width: the kernel's width in units of `scale` (the states' spread); ridge: phi of Eqs. 5.11-12;
    max_points: the most trials kept (the oldest beyond it are dropped; the demonstrations, the first
    points, are always kept); exploration: a factor on the draw's standard deviation (1: Eq. 5.12's)."""

    width: float = 0.5
    ridge: float = 0.5
    max_points: int = 2000
    exploration: float = 1.0

    def __post_init__(self) -> None:
        require_positive("CrkrConfig", width=self.width, ridge=self.ridge,
                         exploration=self.exploration)
        if isinstance(self.max_points, bool) or not isinstance(self.max_points, int) or \
                self.max_points < 1:
            raise ConfigError(f"CrkrConfig.max_points must be a positive integer, got "
                           f"{self.max_points!r}")


def _matrix(name: str, a, rows: int | None = None, cols: int | None = None) -> np.ndarray:
    a = np.asarray(a, dtype=float)
    if a.ndim != 2 or (rows is not None and a.shape[0] != rows) or (
            cols is not None and a.shape[1] != cols):
        raise DmpError(f"CrKR {name} must have shape ({rows if rows is not None else 'N'}, "
                       f"{cols if cols is not None else 'n'}), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise DmpError(f"CrKR {name} must be finite")
    return a


@dataclass(frozen=True, eq=False)
class Crkr:
    """A CrKR policy fitted to trials (module docstring); immutable: `add` returns a new one.

    states (N, n), deltas (N, m), costs (N,) > 0, scale (n,) > 0 (the kernel's state scaling),
    output_scale (m,) > 0 (the meta-parameters' spread), keep: the number of leading points never
    dropped (the demonstrations)."""

    states: np.ndarray
    deltas: np.ndarray
    costs: np.ndarray
    scale: np.ndarray
    output_scale: np.ndarray
    config: CrkrConfig = CrkrConfig()
    keep: int = 0

    def __post_init__(self) -> None:
        S = _matrix("states", self.states)
        N, n = S.shape
        if N < 1:
            raise DmpError("CrKR needs at least one trial to start from")
        D = _matrix("deltas", self.deltas, N)
        c = np.asarray(self.costs, dtype=float)
        if c.shape != (N,) or not np.all(np.isfinite(c)) or np.any(c <= 0.0):
            raise DmpError(f"CrKR costs must be {N} positive finite numbers, got {self.costs!r}")
        for name, v, size in (("scale", self.scale, n), ("output_scale", self.output_scale,
                                                           D.shape[1])):
            v = np.asarray(v, dtype=float)
            if v.shape != (size,) or not np.all(np.isfinite(v)) or np.any(v <= 0.0):
                raise DmpError(f"CrKR {name} must be {size} positive finite numbers, got {v!r}")
        for name, v in (("states", S), ("deltas", D), ("costs", c),
                        ("scale", np.asarray(self.scale, dtype=float)),
                        ("output_scale", np.asarray(self.output_scale, dtype=float))):
            v.setflags(write=False)
            object.__setattr__(self, name, v)
        K = self.kernel(S, S)
        A = K + self.config.ridge * np.diag(c)
        object.__setattr__(self, "_factor", cho_factor(A, lower=True))
        object.__setattr__(self, "_alpha", cho_solve(self._factor, D))

    @property
    def size(self) -> int:
        return self.states.shape[0]

    def kernel(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """k(a_i, b_j) (len a, len b) for states a (A, n), b (B, n)."""
        w = self.config.width * self.scale
        d = (a[:, None, :] - b[None, :, :]) / w
        return np.exp(-0.5 * np.sum(d * d, axis=2))

    def predict(self, s) -> tuple[np.ndarray, float]:
        """(delta_bar (m,), Sigma) at state s (n,): Eqs. 5.11, 5.12."""
        s = np.asarray(s, dtype=float)
        if s.shape != (self.states.shape[1],) or not np.all(np.isfinite(s)):
            raise DmpError(f"CrKR state must be {self.states.shape[1]} finite numbers, got {s!r}")
        k = self.kernel(s[None, :], self.states)[0]
        mean = k @ self._alpha
        var = 1.0 + self.config.ridge - float(k @ cho_solve(self._factor, k))
        return mean, max(var, 0.0)

    def sample(self, s, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, float]:
        """A draw delta ~ N(delta_bar, Sigma output_scale^2 exploration^2): (delta, delta_bar,
        Sigma)."""
        mean, var = self.predict(s)
        std = self.config.exploration * math.sqrt(var) * self.output_scale
        return mean + std * rng.standard_normal(mean.shape[0]), mean, var

    def add(self, s, delta, reward: float) -> "Crkr":
        """The policy with one more trial: state s (n,), meta-parameters tried (m,), its reward in
        (0, 1] (cost 1 / reward). Beyond config.max_points the oldest trial after the first `keep`
        is dropped."""
        if not (math.isfinite(reward) and 0.0 < reward <= 1.0):
            raise DmpError(f"a CrKR reward must lie in (0, 1], got {reward!r}")
        S = np.vstack([self.states, np.asarray(s, dtype=float)[None, :]])
        D = np.vstack([self.deltas, np.asarray(delta, dtype=float)[None, :]])
        c = np.concatenate([self.costs, [1.0 / reward]])
        if S.shape[0] > self.config.max_points:
            drop = min(self.keep, self.config.max_points - 1)
            keep = np.r_[0:drop, drop + 1:S.shape[0]]
            S, D, c = S[keep], D[keep], c[keep]
        return Crkr(S, D, c, self.scale, self.output_scale, self.config, self.keep)


def spread(a: np.ndarray, floor: float = 1e-6) -> np.ndarray:
    """Per-column standard deviation of a (N, n), at least `floor` (a column that does not vary)."""
    a = np.asarray(a, dtype=float)
    return np.maximum(a.std(axis=0), floor)
