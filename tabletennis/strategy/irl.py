"""Model-free inverse reinforcement learning from expert and sub-optimal rallies (thesis section 4.2.2):
maximum margin for game values (MMG, Algorithm 6), maximum margin of state values (MMS, Algorithm 7)
and relative entropy IRL (RE, Algorithm 8, Boularias et al. 2011). Pure numpy / scipy.

Shapes: F (N, m) per-stroke features, rally (N,) integer rally ids (strokes of a rally contiguous
and in order), m features. Every learner returns a weight vector w (m,) with |w|_2 = 1: a reward is
known only up to a positive factor, and one scale lets the methods be compared.

Feature counts. The thesis's f^tau = sum_t gamma^t f(s_t, a_t); we divide by sum_t gamma^t (a rally's
discounted *mean*) so that long cooperative rallies do not outweigh short competitive ones: the
thesis's evaluation is the average reward per state-action pair, and this keeps the learning on the
same footing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize
from scipy.spatial import cKDTree

from tabletennis.config import require_in_range, require_nonnegative, require_positive
from tabletennis.errors import ConfigError


def rally_bounds(rally: np.ndarray) -> list[tuple[int, int]]:
    """[start, stop) row ranges of the rallies (rally ids must be contiguous)."""
    rally = np.asarray(rally)
    if rally.size == 0:
        return []
    cut = np.flatnonzero(np.diff(rally) != 0) + 1
    starts = np.concatenate([[0], cut])
    stops = np.concatenate([cut, [rally.size]])
    seen = rally[starts]
    if len(np.unique(seen)) != len(seen):
        raise ConfigError("rally ids must be contiguous: the strokes of a rally in one block")
    return list(zip(starts.tolist(), stops.tolist()))


def rally_feature_counts(F: np.ndarray, rally: np.ndarray, gamma: float = 1.0) -> np.ndarray:
    """(R, m) discounted mean features of each rally: sum_t gamma^t f_t / sum_t gamma^t."""
    require_in_range("rally_feature_counts", "gamma", gamma, 1e-9, 1.0)
    out = []
    for a, b in rally_bounds(rally):
        g = gamma ** np.arange(b - a)
        out.append(g @ F[a:b] / g.sum())
    return np.array(out).reshape(-1, F.shape[1])


def horizon_means(F: np.ndarray, rally: np.ndarray, horizon: int) -> np.ndarray:
    """(N, m): for stroke t of a rally of T strokes, the mean of f over strokes t .. H_t with
    H_t = min(t + H - 1, T) (the thesis's V^pi(s_t) of Algorithm 7, per feature)."""
    if horizon < 1:
        raise ConfigError(f"horizon must be >= 1, got {horizon!r}")
    out = np.empty_like(F, dtype=float)
    for a, b in rally_bounds(rally):
        c = np.vstack([np.zeros((1, F.shape[1])), np.cumsum(F[a:b], axis=0)])
        t = np.arange(b - a)
        e = np.minimum(t + horizon, b - a)
        out[a:b] = (c[e] - c[t]) / (e - t)[:, None]
    return out


def _unit(w: np.ndarray) -> np.ndarray:
    n = float(np.linalg.norm(w))
    return w / n if n > 0 else w


# MMG ----------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class MmgResult:
    w: np.ndarray          # (m,) unit weights
    margin: float          # min_i w . (f_E - f_i)
    distance: float        # |f_E - f~|: the expert's distance to the hull of the policies
    iterations: int


def mmg(f_E: np.ndarray, F_pol: np.ndarray, *, eps: float = 1e-6, max_iter: int = 500) -> MmgResult:
    """Algorithm 6, the projection algorithm of Abbeel and Ng (2004) on recorded policies.

    f_E (m,): the expert's feature counts; F_pol (P, m): each sub-optimal policy's (a player's game).
    Each step takes the policy with the smallest margin w.(f_E - f_i), projects f_E on the segment
    from the current point f~ to it, and sets w = f_E - f~; it stops when |f_E - f~| no longer shrinks
    by eps (model-free, the policies are a finite set: f~ converges to the point of their convex hull
    nearest to f_E, and w to the max-margin direction of max xi s.t. w.f_E >= w.f_i + xi, |w| <= 1)."""
    f_E = np.asarray(f_E, dtype=float)
    F_pol = np.atleast_2d(np.asarray(F_pol, dtype=float))
    if F_pol.shape[1] != f_E.size or len(F_pol) == 0:
        raise ConfigError(f"mmg: F_pol must be (P >= 1, {f_E.size}), got {F_pol.shape}")
    f_t = F_pol[int(np.argmin(np.linalg.norm(F_pol - f_E, axis=1)))].copy()
    w = f_E - f_t
    dist = float(np.linalg.norm(w))
    it = 0
    for it in range(1, max_iter + 1):
        i = int(np.argmin((f_E - F_pol) @ w))
        d = F_pol[i] - f_t
        dd = float(d @ d)
        if dd <= 0:
            break
        t = float(np.clip(d @ (f_E - f_t) / dd, 0.0, 1.0))
        f_t = f_t + t * d
        w = f_E - f_t
        new = float(np.linalg.norm(w))
        if dist - new < eps:
            dist = new
            break
        dist = new
    u = _unit(w)
    return MmgResult(u, float(np.min((f_E - F_pol) @ u)), dist, it)


def mmg_qp(f_E: np.ndarray, F_pol: np.ndarray) -> MmgResult:
    """The max-margin problem of MMG solved directly as its dual QP: the point of the policies' convex
    hull nearest f_E, min_l |f_E - F_pol^T l|^2 s.t. l >= 0, sum l = 1 (scipy SLSQP). For checking
    Algorithm 6."""
    f_E = np.asarray(f_E, dtype=float)
    F_pol = np.atleast_2d(np.asarray(F_pol, dtype=float))
    P = len(F_pol)
    obj = lambda l: float(np.sum((f_E - F_pol.T @ l) ** 2))   # noqa: E731
    jac = lambda l: -2.0 * F_pol @ (f_E - F_pol.T @ l)        # noqa: E731
    res = minimize(obj, np.full(P, 1.0 / P), jac=jac, method="SLSQP", bounds=[(0, 1)] * P,
                   constraints=[{"type": "eq", "fun": lambda l: l.sum() - 1.0,
                                 "jac": lambda l: np.ones(P)}],
                   options={"ftol": 1e-14, "maxiter": 500})
    w = f_E - F_pol.T @ res.x
    u = _unit(w)
    return MmgResult(u, float(np.min((f_E - F_pol) @ u)), float(np.linalg.norm(w)), int(res.nit))


# MMS ----------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class MmsConfig:
    """horizon H (strokes looked ahead), k nearest neighbours, state_scale: the diagonal of the
    Gaussian kernel's Sigma^(1/2), one length per state dimension (neighbours = nearest in the
    scaled Euclidean distance, i.e. the most similar under K(s, s'))."""

    horizon: int = 3
    k: int = 5
    state_scale: tuple[float, ...] = (0.3, 0.3, 2.0, 0.2, 0.2, 0.3, 0.3, 0.3, 0.3, 1.0, 1.0)

    def __post_init__(self) -> None:
        require_positive("MmsConfig", horizon=self.horizon, k=self.k)
        if not all(np.isfinite(s) and s > 0 for s in self.state_scale):
            raise ConfigError(f"MmsConfig.state_scale must be positive, got {self.state_scale!r}")


def mms(F_E: np.ndarray, rally_E: np.ndarray, S_E: np.ndarray, F_N: np.ndarray, rally_N: np.ndarray,
        S_N: np.ndarray, config: MmsConfig | None = None) -> np.ndarray:
    """Algorithm 7: w maximising sum_n w.([F^E]_n - [F^N]_n) over the expert's states (Eq. 4.1).

    [F^E]_n: the expert's mean features over strokes t .. H_t of his rally; [F^N]_n: the mean, over
    the k non-expert states nearest s_t, of their own horizon means. S_E (N_E, d), S_N (N_N, d):
    states. The thesis's "- lambda |w|_2" makes Eq. 4.1 either 0 or unbounded; with the norm bound
    |w|_2 <= 1 of the max-margin methods instead, its maximiser is w = d / |d| with
    d = sum_n ([F^E]_n - [F^N]_n)."""
    cfg = config or MmsConfig()
    scale = np.asarray(cfg.state_scale, dtype=float)
    if S_E.shape[1] != scale.size or S_N.shape[1] != scale.size:
        raise ConfigError(f"mms: states must have {scale.size} columns (MmsConfig.state_scale), got "
                          f"{S_E.shape[1]} and {S_N.shape[1]}")
    k = min(cfg.k, len(S_N))
    HE = horizon_means(F_E, rally_E, cfg.horizon)
    HN = horizon_means(F_N, rally_N, cfg.horizon)
    _, idx = cKDTree(S_N / scale).query(S_E / scale, k=k)
    idx = idx.reshape(len(S_E), k)
    d = (HE - HN[idx].mean(axis=1)).sum(axis=0)
    return _unit(d)


# RE -----------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class RelEntConfig:
    """l1: lambda of Eq. 4.2, in feature units: the feature-count mismatch the fit may leave (when the
    expert's counts lie outside the hull of the sub-optimal rallies', a smaller lambda than that
    margin leaves Eq. 4.2 unbounded, and lambda is then doubled, at most max_raise times, until it is
    bounded); tol: L-BFGS-B's tolerance; max_iter."""

    l1: float = 0.05
    tol: float = 1e-10
    max_iter: int = 5000
    max_raise: int = 6

    def __post_init__(self) -> None:
        require_nonnegative("RelEntConfig", l1=self.l1, max_raise=self.max_raise)
        require_positive("RelEntConfig", tol=self.tol, max_iter=self.max_iter)


@dataclass(frozen=True)
class RelEntResult:
    w: np.ndarray            # (m,) unit weights
    w_raw: np.ndarray        # the maximiser of Eq. 4.2 itself
    iterations: int
    objective: float
    l1: float                # the lambda that bounded Eq. 4.2 (>= RelEntConfig.l1)


def relative_entropy(f_E: np.ndarray, F_N: np.ndarray,
                     config: RelEntConfig | None = None) -> RelEntResult:
    """Algorithm 8: max_w g(w) = w.f_E - ln Z(w) - lambda |w|_1 with Z(w) = sum_tau Q(tau)
    exp(w.f_tau) over the sub-optimal rallies F_N (L, m), Q uniform (thesis 4.2.2), from w = 0.

    The gradient is Algorithm 8's, f_E - sum_tau P(tau|w) f_tau - lambda beta; the thesis follows it
    with unit steps. We hand the same objective and gradient to L-BFGS-B with w = w+ - w-, w+- >= 0
    (the standard smooth form of the l1 term): the same concave problem and maximiser, reached in
    tens of iterations instead of tens of thousands."""
    cfg = config or RelEntConfig()
    f_E = np.asarray(f_E, dtype=float)
    F_N = np.atleast_2d(np.asarray(F_N, dtype=float))
    if F_N.shape[1] != f_E.size or len(F_N) == 0:
        raise ConfigError(f"relative_entropy: F_N must be (L >= 1, {f_E.size}), got {F_N.shape}")
    l1 = cfg.l1
    for _ in range(cfg.max_raise + 1):
        w, nit, val = _relent_solve(f_E, F_N, l1, cfg)
        if np.all(np.isfinite(w)) and np.abs(w).max() <= 1e6:
            return RelEntResult(_unit(w), w, nit, val, l1)
        l1 *= 2.0
    raise ConfigError(f"relative_entropy: Eq. 4.2 is unbounded up to l1 = {l1 / 2:.3g} (the expert's "
                      f"feature counts are separated from the sub-optimal rallies by more); raise "
                      f"RelEntConfig.l1")


def _relent_solve(f_E, F_N, l1, cfg):
    m = f_E.size

    def neg(x: np.ndarray) -> tuple[float, np.ndarray]:
        w = x[:m] - x[m:]
        a = F_N @ w
        amax = a.max()
        p = np.exp(a - amax)
        z = p.sum()
        p /= z
        g = f_E - p @ F_N
        val = w @ f_E - (amax + np.log(z) - np.log(len(F_N))) - l1 * x.sum()
        return -float(val), -np.concatenate([g - l1, -g - l1])

    with np.errstate(over="ignore", invalid="ignore"):
        res = minimize(neg, np.zeros(2 * m), jac=True, method="L-BFGS-B",
                       bounds=[(0, None)] * (2 * m),
                       options={"maxiter": cfg.max_iter, "ftol": cfg.tol, "gtol": cfg.tol})
    return res.x[:m] - res.x[m:], int(res.nit), float(-res.fun)
