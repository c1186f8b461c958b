"""Fifth-order boundary polynomials per joint (thesis Appendix A) and the acceleration-minimising final
acceleration of the hitting stage (Eq. 5.9). Pure numpy.

A segment runs from t_i to t_f; each joint k follows theta_k(t) = sum_l alpha_kl (t - t_i)^l, l = 0..5
(Eq. 5.1, written in the local time tau = t - t_i, which keeps M of Eq. 5.4 well conditioned), with
positions, velocities and accelerations given at both ends (Eqs. 5.2-5.3).

Eq. 5.9 as printed in the thesis has the wrong overall sign (its a_f raises the peak acceleration; a
brute-force minimax over a_f lands on its negative, see tests/planning/test_quintic.py). We use

    a_f = ((4 sqrt6 - 1) T v_f - (2 sqrt6 - 3) T v_i - (6^1.5 - 4) (p_f - p_i)) / ((sqrt6 + 1) T^2),

T = t_f - t_i, derived (as in the thesis) for a_i = 0: the acceleration peak near the goal is then
as small as the boundary conditions allow. With a_i != 0 it is still applied, as a good choice, not an
optimum; `min_peak_final_acceleration` finds the exact minimiser for any boundary state and is
what the stage machine uses (the closed form is its starting point and the test's cross-check).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tabletennis.errors import TrajectoryError

_S6 = np.sqrt(6.0)


def _boundary_matrix(T: float) -> np.ndarray:
    """M of Eq. 5.4 with t_i = 0, t_f = T."""
    return np.array([
        [1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [0.0, 1.0, 0.0, 0.0, 0.0, 0.0],
        [0.0, 0.0, 2.0, 0.0, 0.0, 0.0],
        [1.0, T, T**2, T**3, T**4, T**5],
        [0.0, 1.0, 2 * T, 3 * T**2, 4 * T**3, 5 * T**4],
        [0.0, 0.0, 2.0, 6 * T, 12 * T**2, 20 * T**3],
    ])


def quintic_coefficients(T: float, p_i, v_i, a_i, p_f, v_f, a_f) -> np.ndarray:
    """Coefficients alpha (6, n) in local time tau in [0, T] for n joints (Eq. 5.4).

    Each boundary value is a scalar or an array of shape (n,).
    """
    if not (np.isfinite(T) and T > 0):
        raise TrajectoryError(f"a quintic segment needs a positive finite duration, got T={T!r}")
    b = np.array(np.broadcast_arrays(*(np.atleast_1d(np.asarray(x, dtype=float))
                                       for x in (p_i, v_i, a_i, p_f, v_f, a_f))))
    if not np.all(np.isfinite(b)):
        raise TrajectoryError(f"non-finite boundary conditions: {b!r}")
    return np.linalg.solve(_boundary_matrix(T), b)


def evaluate(alpha: np.ndarray, tau) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(position, velocity, acceleration), each (n,) for a scalar tau or (m, n) for m taus."""
    if np.ndim(tau) == 0:   # the control loop's case: one matrix product (a few microseconds)
        t = float(tau)
        t2, t3 = t * t, t * t * t
        basis = np.array([[1.0, t, t2, t3, t2 * t2, t3 * t2],
                          [0.0, 1.0, 2 * t, 3 * t2, 4 * t3, 5 * t2 * t2],
                          [0.0, 0.0, 2.0, 6 * t, 12 * t2, 20 * t3]])
        p, v, acc = basis @ alpha
        return p, v, acc
    tau = np.asarray(tau, dtype=float)
    t = tau[..., None]
    a = alpha
    p = a[0] + t * (a[1] + t * (a[2] + t * (a[3] + t * (a[4] + t * a[5]))))
    v = a[1] + t * (2 * a[2] + t * (3 * a[3] + t * (4 * a[4] + t * 5 * a[5])))
    acc = 2 * a[2] + t * (6 * a[3] + t * (12 * a[4] + t * 20 * a[5]))
    return p, v, acc


def thesis_final_acceleration(T: float, p_i, v_i, p_f, v_f) -> np.ndarray:
    """The final acceleration a_f of Eq. 5.9 (sign corrected, module docstring) per joint."""
    if not (np.isfinite(T) and T > 0):
        raise TrajectoryError(f"the hitting stage needs a positive duration, got T={T!r}")
    p_i, v_i, p_f, v_f = (np.asarray(x, dtype=float) for x in (p_i, v_i, p_f, v_f))
    return (((4 * _S6 - 1) * T * v_f - (2 * _S6 - 3) * T * v_i - (6**1.5 - 4) * (p_f - p_i))
            / ((_S6 + 1) * T**2))


def peak_acceleration(alpha: np.ndarray, T: float) -> np.ndarray:
    """max over [0, T] of |acceleration| per joint, exactly (ends and the jerk's roots)."""
    alpha = np.atleast_2d(np.asarray(alpha, dtype=float).T).T
    taus = [np.zeros(alpha.shape[1]), np.full(alpha.shape[1], T)]
    # jerk = 6 a3 + 24 a4 tau + 60 a5 tau^2
    A, B, C = 60 * alpha[5], 24 * alpha[4], 6 * alpha[3]
    with np.errstate(divide="ignore", invalid="ignore"):
        disc = np.sqrt(np.maximum(B * B - 4 * A * C, 0.0))
        lin = np.where(np.abs(B) > 0, -C / B, 0.0)
        r1 = np.where(np.abs(A) > 1e-12, (-B + disc) / (2 * A), lin)
        r2 = np.where(np.abs(A) > 1e-12, (-B - disc) / (2 * A), lin)
    taus += [np.clip(np.nan_to_num(r), 0.0, T) for r in (r1, r2)]
    peaks = []
    for tau in taus:
        acc = 2 * alpha[2] + tau * (6 * alpha[3] + tau * (12 * alpha[4] + tau * 20 * alpha[5]))
        peaks.append(np.abs(acc))
    return np.max(peaks, axis=0)


def min_peak_final_acceleration(T: float, p_i, v_i, p_f, v_f, a_i=0.0) -> np.ndarray:
    """The final acceleration a_f (per joint) that minimises the segment's peak |acceleration|.

    The acceleration-minimising polynomial of Appendix A: the quintic is affine in a_f, so its peak
    |acceleration| is convex in a_f; the minimum lies in |a_f| <= peak(a_f = 0) (the end acceleration
    is a_f itself) and is found there by bounded Brent per joint, starting from the closed form of
    Eq. 5.9. Never worse than a_f = 0, and equal to Eq. 5.9 where that formula is exact.
    """
    from scipy.optimize import minimize_scalar

    if not (np.isfinite(T) and T > 0):
        raise TrajectoryError(f"the hitting stage needs a positive duration, got T={T!r}")
    p_i, v_i, p_f, v_f, a_i = np.broadcast_arrays(
        *(np.atleast_1d(np.asarray(x, dtype=float)) for x in (p_i, v_i, p_f, v_f, a_i)))
    base = quintic_coefficients(T, p_i, v_i, a_i, p_f, v_f, 0.0)
    unit = quintic_coefficients(T, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)[:, 0]
    out = np.zeros(p_i.shape)
    for k in range(p_i.size):
        def peak(a, k=k):
            return float(peak_acceleration((base[:, k] + a * unit)[:, None], T)[0])
        bound = peak(0.0)
        if bound == 0.0:
            continue
        res = minimize_scalar(peak, bounds=(-bound, bound), method="bounded",
                              options={"xatol": 1e-6 * bound})
        out[k] = res.x if res.fun <= bound else 0.0
    return out


@dataclass(frozen=True)
class Segment:
    """One stage's quintic: from time t0 to t1, coefficients alpha (6, 7) in local time t - t0.

    Before t0 the segment extrapolates its start linearly (position + velocity); after t1 it
    continues with its end acceleration held, so a hitting segment keeps moving through the ball for
    the one control step before the stage machine switches to finishing, agreeing with the finishing
    quintic (which starts from the same state at t1) to second order. A segment ending at rest holds.
    """

    t0: float
    t1: float
    alpha: np.ndarray

    def __deepcopy__(self, memo) -> "Segment":
        return self   # immutable by convention: never written after construction

    @staticmethod
    def make(t0: float, t1: float, q0, qd0, qdd0, q1, qd1, qdd1) -> "Segment":
        return Segment(float(t0), float(t1),
                       quintic_coefficients(t1 - t0, q0, qd0, qdd0, q1, qd1, qdd1))

    @staticmethod
    def hold(t0: float, q) -> "Segment":
        q = np.asarray(q, dtype=float)
        alpha = np.zeros((6, q.size))
        alpha[0] = q
        return Segment(float(t0), float(t0) + 1.0, alpha)

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if t <= self.t0:
            p, v, _ = evaluate(self.alpha, 0.0)
            return p + v * (t - self.t0), v, np.zeros_like(p)
        if t >= self.t1:
            p, v, a = evaluate(self.alpha, self.t1 - self.t0)
            dt = t - self.t1
            return p + v * dt + 0.5 * a * dt * dt, v + a * dt, a
        return evaluate(self.alpha, t - self.t0)

    def end(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return evaluate(self.alpha, self.t1 - self.t0)
