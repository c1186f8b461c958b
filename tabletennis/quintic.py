"""Fifth-order boundary polynomials (thesis Appendix A), shared by the planner's stages (Section 2.3)
and the hitting primitive's moving target (Eq. 3.8). Numpy, but for the minimax rounds of
`min_peak_final_acceleration`, compiled with numba (`_min_peak_compiled`, the same numbers).

A quintic runs over the local time tau in [0, T] (T = t_f - t_i, the duration); each of its n
components (joints) k follows theta_k(tau) = sum_l alpha_kl tau^l, l = 0..5 (Eq. 5.1 written in the
local time tau = t - t_i), with position, velocity and acceleration given at both ends (Eqs. 5.2-5.3:
p_i, v_i, a_i at tau = 0 and p_f, v_f, a_f at tau = T). In the local time the first three rows of
Eq. 5.4 give alpha_0 = p_i, alpha_1 = v_i, alpha_2 = a_i / 2 at once, and its last three (a 3 x 3 system
in alpha_3..5) have the closed-form solution `quintic_coefficients` uses (no matrix is solved):

    alpha_3 = (20 dp - (8 v_f + 12 v_i) T - (3 a_i - a_f) T^2) / (2 T^3)
    alpha_4 = (-30 dp + (14 v_f + 16 v_i) T + (3 a_i - 2 a_f) T^2) / (2 T^4)
    alpha_5 = (12 dp - 6 (v_f + v_i) T - (a_i - a_f) T^2) / (2 T^5),        dp = p_f - p_i.

Every boundary value is passed by name and the duration as `duration=` (keyword-only), so the planner's
and the primitives' call sites cannot confuse the order; a positional call raises TypeError. (The
planner's own entry points `Segment.make(t0, t1, q0, qd0, qdd0, q1, qd1, qdd1)` and
`min_peak_final_acceleration(duration, p_i, v_i, p_f, v_f, a_i=)` keep their positional form, times
first, as the stage machine calls them.)

Outside [0, T] (the one extrapolation rule, `evaluate` and `Segment.at`; `polynomial` is the bare
polynomial, for sampling inside the span): the motion continues with the acceleration of the nearer
end held constant, e.g. after T

    theta = p(T) + v(T) d + a(T) d^2 / 2,   theta-dot = v(T) + a(T) d,   theta-ddot = a(T),
    d = tau - T,

and likewise from tau = 0 before the start, so position, velocity and acceleration are continuous at
both ends. A hitting segment (a_f != 0) thus keeps moving through the ball for the one control step
before the stage machine switches to finishing, agreeing with the finishing quintic (which starts from
the same state at t_f) to second order; a segment ending at rest holds. The primitives' targets end
with zero acceleration, so after T they move on as the line p(T) + v(T) d: Eq. 3.8's rule that the
target's "velocity and acceleration is set constant outside the interval [0, T_f]".

Eq. 5.9 (the hitting stage's final acceleration) as printed in the thesis has the wrong overall sign
(its a_f raises the peak acceleration; a brute-force minimax over a_f lands on its negative, see
tests/planning/test_quintic.py). We use

    a_f = ((4 sqrt6 - 1) T v_f - (2 sqrt6 - 3) T v_i - (6^1.5 - 4) (p_f - p_i)) / ((sqrt6 + 1) T^2),

derived (as in the thesis) for a_i = 0: the acceleration peak near the goal is then as small as the
boundary conditions allow. With a_i != 0 it is still a good choice, not an optimum;
`min_peak_final_acceleration` finds the exact minimiser for any boundary state and is what the stage
machine uses (the closed form is its starting point and the test's cross-check).

Shapes: boundary values are scalars or arrays (n,) (broadcast together); coefficients alpha (6, n),
row l multiplying tau^l. Units are the caller's (here rad, rad/s, rad/s^2 and s).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from tabletennis.errors import TrajectoryError

_S6 = np.sqrt(6.0)
_EXPONENTS = np.arange(6)          # tau^0 .. tau^5
_D1 = np.arange(1, 6)              # d/dtau tau^l = l tau^(l-1), l = 1..5
_D2 = _D1[1:] * (_D1[1:] - 1)      # d2/dtau2 tau^l = l (l - 1) tau^(l-2), l = 2..5


def _checked_duration(duration, *, zero_allowed: bool = False) -> float:
    """`duration` as a float, s; TrajectoryError unless finite and positive (or zero if allowed)."""
    if type(duration) is not float:
        if isinstance(duration, bool) or np.ndim(duration) != 0:
            raise TrajectoryError(f"a quintic's duration must be a number of seconds, got {duration!r}")
    T = float(duration)
    if not (math.isfinite(T) and (T >= 0.0 if zero_allowed else T > 0.0)):
        want = "non-negative" if zero_allowed else "positive"
        raise TrajectoryError(f"a quintic needs a {want} finite duration, got duration={duration!r}")
    return T


def _boundary_values(**values) -> np.ndarray:
    """The named boundary values as one float stack (len(values), n), broadcast; TrajectoryError if
    they are not numbers, do not broadcast to one shape (n,), or are not finite."""
    try:
        shape = np.broadcast(*values.values()).shape
    except ValueError:
        shapes = {k: np.shape(v) for k, v in values.items()}
        raise TrajectoryError(f"boundary values must be scalars or arrays of one shape (n,); got "
                              f"shapes {shapes}") from None
    if len(shape) > 1:
        shapes = {k: np.shape(v) for k, v in values.items()}
        raise TrajectoryError(f"boundary values must be scalars or (n,) arrays, got shapes {shapes}")
    stack = np.empty((len(values), shape[0] if shape else 1))
    try:
        for row, v in zip(stack, values.values()):
            row[...] = v
    except (TypeError, ValueError):
        raise TrajectoryError(f"boundary values must be numbers, got {values}") from None
    if not np.isfinite(stack).all():
        bad = {k: v for k, v in zip(values, stack) if not np.isfinite(v).all()}
        raise TrajectoryError(f"boundary values must be finite, got {bad}")
    return stack


def quintic_coefficients(*, duration: float, p_i, v_i, a_i, p_f, v_f, a_f) -> np.ndarray:
    """Coefficients alpha (6, n) of the quintic on tau in [0, duration] that starts at position p_i,
    velocity v_i, acceleration a_i and ends at p_f, v_f, a_f (Eq. 5.4 solved in closed form, see the
    module docstring). Boundary values: scalars or (n,); duration: s, positive.
    """
    T = _checked_duration(duration)
    p0, v0, a0, p1, v1, a1 = _boundary_values(p_i=p_i, v_i=v_i, a_i=a_i, p_f=p_f, v_f=v_f, a_f=a_f)
    b = np.empty((6, p0.shape[0]))
    dp = p1 - p0
    b[0], b[1], b[2] = p0, v0, 0.5 * a0
    b[3] = (20.0 * dp - (8.0 * v1 + 12.0 * v0) * T - (3.0 * a0 - a1) * T**2) / (2.0 * T**3)
    b[4] = (-30.0 * dp + (14.0 * v1 + 16.0 * v0) * T + (3.0 * a0 - 2.0 * a1) * T**2) / (2.0 * T**4)
    b[5] = (12.0 * dp - 6.0 * (v1 + v0) * T - (a0 - a1) * T**2) / (2.0 * T**5)
    return b


def _coefficient_array(coefficients) -> np.ndarray:
    alpha = np.asarray(coefficients, dtype=float)
    if alpha.ndim != 2 or alpha.shape[0] != 6:
        raise TrajectoryError(f"quintic coefficients must have shape (6, n), got {alpha.shape}")
    return alpha


def _polynomial_state(alpha: np.ndarray, tau: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Position, velocity, acceleration (n,) of alpha (6, n) at one local time tau: one (3, 6) @ (6, n)
    product, the control loop's case (a few microseconds)."""
    t = float(tau)
    t2, t3 = t * t, t * t * t
    basis = np.array([[1.0, t, t2, t3, t2 * t2, t3 * t2],
                      [0.0, 1.0, 2 * t, 3 * t2, 4 * t3, 5 * t2 * t2],
                      [0.0, 0.0, 2.0, 6 * t, 12 * t2, 20 * t3]])
    p, v, acc = basis @ alpha
    return p, v, acc


def _polynomial_states(alpha: np.ndarray,
                       tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The same at many local times tau (...): each (..., n), from the powers of tau (..., 6)."""
    powers = tau[..., None] ** _EXPONENTS
    d1 = np.zeros_like(powers)
    d1[..., 1:] = powers[..., :-1] * _D1
    d2 = np.zeros_like(powers)
    d2[..., 2:] = powers[..., :-2] * _D2
    return powers @ alpha, d1 @ alpha, d2 @ alpha


def _continued(p: np.ndarray, v: np.ndarray, a: np.ndarray,
               d: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The state d seconds on from (p, v, a) (n,) with the acceleration a held (the rule outside
    [0, T]; d < 0 goes back from the start)."""
    return p + d * (v + 0.5 * d * a), v + d * a, a


def polynomial(coefficients: np.ndarray, tau) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The bare polynomial alpha (6, n) and its first two derivatives at local times tau, with no
    extrapolation rule (for times known to lie in the span, e.g. sampling [0, T]): each (n,) for a
    scalar tau, (..., n) for an array tau (...)."""
    alpha = _coefficient_array(coefficients)
    if np.ndim(tau) == 0:
        return _polynomial_state(alpha, tau)
    return _polynomial_states(alpha, np.asarray(tau, dtype=float))


def evaluate(coefficients: np.ndarray, tau, *,
             duration: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Position, velocity, acceleration of the quintic alpha (6, n) spanning [0, duration] at local
    times tau: each (n,) for a scalar tau, (..., n) for an array tau (...). Inside [0, duration] the
    polynomial; outside, the nearer end's acceleration held (module docstring). duration: s, >= 0
    (0: a single point, continued both ways).
    """
    T = _checked_duration(duration, zero_allowed=True)
    alpha = _coefficient_array(coefficients)
    if np.ndim(tau) == 0:
        t = float(tau)
        if t < 0.0:
            return _continued(*_polynomial_state(alpha, 0.0), t)
        if t > T:
            return _continued(*_polynomial_state(alpha, T), t - T)
        return _polynomial_state(alpha, t)
    tau = np.asarray(tau, dtype=float)
    u = np.clip(tau, 0.0, T)
    p, v, acc = _polynomial_states(alpha, u)
    d = tau - u                                   # 0 inside, < 0 before the start, > 0 after the end
    n_outside = np.count_nonzero(d)
    if 4 * n_outside >= d.size:                   # many samples outside: all rows at once (d = 0 inside)
        p, v, acc = _continued(p, v, acc, d[..., None])
    elif n_outside:                               # a few (a rollout's last stage an ulp past T): those
        i = np.nonzero(d)
        p[i], v[i], _ = _continued(p[i], v[i], acc[i], d[i][..., None])
    return p, v, acc


def peak_acceleration(coefficients: np.ndarray, *, duration: float) -> np.ndarray:
    """max over tau in [0, duration] of |acceleration| per component (n,), exactly: at the ends and
    where the jerk 6 a3 + 24 a4 tau + 60 a5 tau^2 vanishes. coefficients: (6, n) or (6,)."""
    T = _checked_duration(duration)
    alpha = np.atleast_2d(np.asarray(coefficients, dtype=float).T).T
    return _peak_abs_acceleration(alpha, T)


def _peak_abs_acceleration(alpha: np.ndarray, T: float) -> np.ndarray:
    """peak_acceleration without the checks (alpha (6, n), T > 0): the hot path of the search."""
    a2, a3, a4, a5 = 2.0 * alpha[2], 6.0 * alpha[3], 12.0 * alpha[4], 20.0 * alpha[5]
    A, B, C = 3.0 * a5, 2.0 * a4, a3               # jerk = A tau^2 + B tau + C
    with np.errstate(divide="ignore", invalid="ignore"):
        disc = np.sqrt(np.maximum(B * B - 4.0 * A * C, 0.0))
        quad = np.abs(A) > 1e-12
        lin = np.where(B != 0.0, -C / B, 0.0)
        r1 = np.where(quad, (-B + disc) / (2.0 * A), lin)
        r2 = np.where(quad, (-B - disc) / (2.0 * A), lin)
    # The ends and the two roots, each evaluated on its own (no stacked copy): at tau = 0 the
    # acceleration is a2 itself.
    peak = np.abs(a2)
    for tau in (T, r1, r2):
        if tau is not T:
            tau = np.clip(np.where(np.isfinite(tau), tau, 0.0), 0.0, T)
        np.maximum(peak, np.abs(a2 + tau * (a3 + tau * (a4 + tau * a5))), out=peak)
    return peak


def thesis_final_acceleration(*, duration: float, p_i, v_i, p_f, v_f) -> np.ndarray:
    """The final acceleration a_f of Eq. 5.9 (sign corrected, module docstring) per component (n,);
    boundary values scalars or (n,), duration s."""
    T = _checked_duration(duration)
    p_i, v_i, p_f, v_f = _boundary_values(p_i=p_i, v_i=v_i, p_f=p_f, v_f=v_f)
    return (((4 * _S6 - 1) * T * v_f - (2 * _S6 - 3) * T * v_i - (6**1.5 - 4) * (p_f - p_i))
            / ((_S6 + 1) * T**2))


def min_peak_final_acceleration(duration: float, p_i, v_i, p_f, v_f, a_i=0.0) -> np.ndarray:
    """The final acceleration a_f (n,) that minimises the quintic's peak |acceleration| over
    [0, duration] (s) from (p_i, v_i, a_i) to (p_f, v_f, a_f); boundary values scalars or (n,).

    The acceleration-minimising polynomial of Appendix A: the quintic is affine in a_f, so its peak
    |acceleration| is convex in a_f; the minimum lies in |a_f| <= peak(a_f = 0) (the end acceleration
    is a_f itself) and is bracketed there by grid rounds, all components at once: each round
    evaluates the exact peak at _GRID evenly spaced a_f in one array operation and keeps the two
    cells around the least (convexity: the minimiser is inside them), until the bracket is within
    1e-6 of that bound (6 rounds, where a golden-section search took about 30 separate
    evaluations). Never worse than a_f = 0, and equal to Eq. 5.9 where that formula is exact.
    """
    T = _checked_duration(duration)
    p_i, v_i, p_f, v_f, a_i = _boundary_values(p_i=p_i, v_i=v_i, p_f=p_f, v_f=v_f, a_i=a_i)
    base = quintic_coefficients(duration=T, p_i=p_i, v_i=v_i, a_i=a_i, p_f=p_f, v_f=v_f, a_f=0.0)
    unit = quintic_coefficients(duration=T, p_i=0.0, v_i=0.0, a_i=0.0, p_f=0.0, v_f=0.0,
                                a_f=1.0)[:, :1]
    if _COMPILED:
        return _min_peak_compiled(base, np.ascontiguousarray(unit[:, 0]), T, _GRID_S)
    n = base.shape[1]

    def peak(a):   # a (n,) or (m, n): the peak for each
        a = np.atleast_2d(a)
        alpha = (base[:, None, :] + a[None, :, :] * unit[:, :, None]).reshape(6, -1)
        return _peak_abs_acceleration(alpha, T).reshape(a.shape)

    bound = peak(np.zeros(n))[0]
    lo, hi = -bound, bound.copy()
    s = _GRID_S[:, None]
    cols = np.arange(n)
    while np.any(hi - lo > 1e-6 * bound):
        grid = lo + s * (hi - lo)                    # (_GRID, n)
        k = np.argmin(peak(grid), axis=0)
        lo = grid[np.maximum(k - 1, 0), cols]
        hi = grid[np.minimum(k + 1, _GRID - 1), cols]
    a_f = 0.5 * (lo + hi)
    return np.where((bound > 0.0) & (peak(a_f)[0] <= bound), a_f, 0.0)


_GRID = 33
_GRID_S = np.linspace(0.0, 1.0, _GRID)
#: Whether min_peak_final_acceleration runs `_min_peak_compiled` (the same numbers as its numpy
#: rounds, about 20x faster); False runs the numpy rounds (the tests compare the two).
_COMPILED = True


@njit(cache=True)
def _min_peak_compiled(base, unit, T, s):
    """min_peak_final_acceleration's rounds on floats, compiled (numba, no fastmath): per component
    and candidate a_f the very operations of `peak` and `_peak_abs_acceleration`, element by
    element in their order, and the same bracket updates (argmin's first least index), so the
    result is the numpy rounds' to the last bit. base (6, n), unit (6,): the quintics of a_f = 0 and
    of a unit a_f alone; s: the grid's fractions."""
    n, G = base.shape[1], s.shape[0]

    def peak(j, a):
        c2, c3 = base[2, j] + a * unit[2], base[3, j] + a * unit[3]
        c4, c5 = base[4, j] + a * unit[4], base[5, j] + a * unit[5]
        a2, a3, a4, a5 = 2.0 * c2, 6.0 * c3, 12.0 * c4, 20.0 * c5
        A, B, C = 3.0 * a5, 2.0 * a4, a3
        disc = math.sqrt(max(B * B - 4.0 * A * C, 0.0))
        if abs(A) > 1e-12:
            r1, r2 = (-B + disc) / (2.0 * A), (-B - disc) / (2.0 * A)
        else:
            r1 = r2 = -C / B if B != 0.0 else 0.0
        best = abs(a2)
        for k in range(3):
            tau = T if k == 0 else r1 if k == 1 else r2
            if k > 0:
                tau = min(max(tau if math.isfinite(tau) else 0.0, 0.0), T)
            v = abs(a2 + tau * (a3 + tau * (a4 + tau * a5)))
            if v > best or v != v:
                best = v
        return best

    bound = np.empty(n)
    lo, hi = np.empty(n), np.empty(n)
    for j in range(n):
        bound[j] = peak(j, 0.0)
        lo[j], hi[j] = -bound[j], bound[j]
    while True:
        more = False
        for j in range(n):
            if hi[j] - lo[j] > 1e-6 * bound[j]:
                more = True
        if not more:
            break
        for j in range(n):
            d = hi[j] - lo[j]
            k_best, v_best = 0, np.inf
            for k in range(G):
                v = peak(j, lo[j] + s[k] * d)
                if v < v_best or (k == 0):
                    k_best, v_best = k, v
            l0 = lo[j]
            lo[j] = l0 + s[max(k_best - 1, 0)] * d
            hi[j] = l0 + s[min(k_best + 1, G - 1)] * d
    out = np.empty(n)
    for j in range(n):
        a_f = 0.5 * (lo[j] + hi[j])
        out[j] = a_f if bound[j] > 0.0 and peak(j, a_f) <= bound[j] else 0.0
    return out


@dataclass(frozen=True)
class Segment:
    """One planner stage's quintic in absolute time: from t0 to t1 (s), coefficients alpha (6, 7) in the
    local time t - t0. Outside [t0, t1] it follows the module's rule (the nearer end's acceleration
    held)."""

    t0: float
    t1: float
    alpha: np.ndarray

    def __deepcopy__(self, memo) -> "Segment":
        return self   # immutable by convention: never written after construction

    @staticmethod
    def make(t0: float, t1: float, q0, qd0, qdd0, q1, qd1, qdd1) -> "Segment":
        """The quintic from (q0, qd0, qdd0) at t0 to (q1, qd1, qdd1) at t1 > t0 (each scalar or (n,))."""
        return Segment(float(t0), float(t1),
                       quintic_coefficients(duration=t1 - t0, p_i=q0, v_i=qd0, a_i=qdd0, p_f=q1,
                                            v_f=qd1, a_f=qdd1))

    @staticmethod
    def hold(t0: float, q) -> "Segment":
        """Rest at q (n,) from t0 on (and before: a constant)."""
        q = np.asarray(q, dtype=float)
        alpha = np.zeros((6, q.size))
        alpha[0] = q
        return Segment(float(t0), float(t0) + 1.0, alpha)

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity, acceleration (n,) at the absolute time t (a scalar, s): the control
        loop's call, one small matrix product. For many times use evaluate(alpha, t - t0, duration=
        t1 - t0)."""
        if t < self.t0:
            return _continued(*_polynomial_state(self.alpha, 0.0), t - self.t0)
        if t > self.t1:
            return _continued(*_polynomial_state(self.alpha, self.t1 - self.t0), t - self.t1)
        return _polynomial_state(self.alpha, t - self.t0)

    def end(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The state (n,) at t1."""
        return _polynomial_state(self.alpha, self.t1 - self.t0)

    def sample(self, ts) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Positions, velocities, accelerations (N, n) at the absolute times ts (N,)."""
        return evaluate(self.alpha, np.asarray(ts, dtype=float) - self.t0,
                        duration=self.t1 - self.t0)


@dataclass(frozen=True)
class Segments:
    """Quintic segments run one after another (each from the previous one's t1; the last's rule
    beyond its end): the Segment interface (t0, t1, at, end) over their whole span."""

    parts: tuple[Segment, ...]

    def __post_init__(self) -> None:
        if not self.parts:
            raise TrajectoryError("Segments needs at least one segment")
        for a, b in zip(self.parts, self.parts[1:]):
            if abs(a.t1 - b.t0) > 1e-9:
                raise TrajectoryError(f"segments must follow each other: one ends at t = {a.t1!r} "
                                      f"s, the next starts at {b.t0!r} s")

    def __deepcopy__(self, memo) -> "Segments":
        return self

    @property
    def t0(self) -> float:
        return self.parts[0].t0

    @property
    def t1(self) -> float:
        return self.parts[-1].t1

    def part_at(self, t: float) -> Segment:
        for seg in self.parts[:-1]:
            if t < seg.t1:
                return seg
        return self.parts[-1]

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return self.part_at(t).at(t)

    def end(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return self.parts[-1].end()

    def sample(self, ts) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Positions, velocities, accelerations (N, n) at the absolute times ts (N,)."""
        ts = np.asarray(ts, dtype=float)
        which = np.searchsorted([seg.t1 for seg in self.parts[:-1]], ts, side="right")
        n = np.size(self.parts[0].end()[0])
        out = tuple(np.empty((ts.size, n)) for _ in range(3))
        for i, seg in enumerate(self.parts):
            rows = which == i
            if np.any(rows):
                for o, x in zip(out, seg.sample(ts[rows])):
                    o[rows] = x
        return out


def with_cruise(seg: Segment, v_limit, ramp: float = 0.25) -> Segments | None:
    """The segment's motion with a cruise for each joint whose quintic passes v_limit (n,) in speed,
    or None if none does: such a joint ramps from its start state (velocity, acceleration) to a
    constant speed over the first `ramp` share of the span (a quartic: Hermite velocity, ending at
    zero acceleration), cruises, and ramps to its end state over the last share, the cruise speed
    set by the joint's travel. The other joints keep their quintic (its restriction to each part is
    the quintic of its states at the breakpoints). Three parts, each a quintic; position, velocity
    and acceleration continuous. For a joint at rest at both ends the peak speed is 1/(1 - ramp)
    times its mean (1.33 at 0.25) against the quintic's 1.875, for 1.5/(ramp (1 - ramp)) times
    mean/T in acceleration (8.0) against 5.77."""
    if not 0.0 < ramp < 0.5:
        raise TrajectoryError(f"with_cruise: ramp must lie in (0, 0.5), got {ramp!r}")
    T = seg.t1 - seg.t0
    ts = np.linspace(seg.t0, seg.t1, 41)
    v = np.abs(seg.sample(ts)[1])
    fast = np.max(v, axis=0) > np.asarray(v_limit, dtype=float)
    if not np.any(fast):
        return None
    (q0, v0, a0), (q1, v1, a1) = seg.at(seg.t0), seg.end()
    tau = ramp * T
    # Travel = v_c (T - tau) + tau (v0 + v1) / 2 + tau^2 (a0 - a1) / 12 (the Hermite ramps' areas).
    v_c = (q1 - q0 - 0.5 * tau * (v0 + v1) - tau * tau * (a0 - a1) / 12.0) / (T - tau)
    x_a = q0 + 0.5 * tau * (v0 + v_c) + tau * tau * a0 / 12.0
    x_b = x_a + v_c * (T - 2.0 * tau)
    ta, tb = seg.t0 + tau, seg.t1 - tau
    (pa, va, aa), (pb, vb, ab) = seg.at(ta), seg.at(tb)
    pa, va, aa = np.where(fast, x_a, pa), np.where(fast, v_c, va), np.where(fast, 0.0, aa)
    pb, vb, ab = np.where(fast, x_b, pb), np.where(fast, v_c, vb), np.where(fast, 0.0, ab)
    return Segments((Segment.make(seg.t0, ta, q0, v0, a0, pa, va, aa),
                     Segment.make(ta, tb, pa, va, aa, pb, vb, ab),
                     Segment.make(tb, seg.t1, pb, vb, ab, q1, v1, a1)))


def speed_shapes(seg: Segment, v_limit, ramp: float) -> list:
    """[seg], or [seg, seg with a cruise] (`with_cruise`) when seg runs a joint past v_limit (n,)
    and ramp > 0 (ramp 0: the quintic alone). (Halving the ramp while the cruise is still too
    fast, for up to four shapes, hit 131 instead of 130 of 200 biomimetic serves and 189 instead
    of 190 adaptive ones: not kept.)"""
    cruise = with_cruise(seg, v_limit, ramp) if ramp > 0.0 else None
    return [seg] if cruise is None else [seg, cruise]
