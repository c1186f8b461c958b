"""Imitation learning of a primitive from one demonstration (thesis Algorithm 4): the reference forcing
term that makes the transformed system reproduce the demonstration (Eq. 3.9 for the thesis's form),
and the weights fitting Eq. 3.7 to it by locally weighted regression (Eq. 3.12) or one global least
squares fit.

Shapes: K demonstration samples, D joints, N basis functions; positions in rad, velocities rad/s,
accelerations rad/s^2, times s.
"""

from __future__ import annotations

import numpy as np

from tabletennis.errors import DmpError
from tabletennis.primitives.canonical import (basis_activations, basis_centers, basis_widths,
                                              phase_at_time)
from tabletennis.primitives.config import DmpConfig, Formulation, Regression
from tabletennis.primitives.primitive import DmpPrimitive
from tabletennis.quintic import evaluate, quintic_coefficients


def _demo_arrays(t, q, qd, qdd, min_samples: int):
    """The checked demonstration: times (K,) shifted to start at 0, positions, velocities and
    accelerations (K, D) (missing derivatives by finite differences); DmpError naming the problem."""
    t = np.asarray(t, dtype=float)
    q = np.asarray(q, dtype=float)
    if t.ndim != 1:
        raise DmpError(f"demonstration times must have shape (K,), got {t.shape}")
    if q.ndim != 2 or q.shape[0] != t.shape[0]:
        raise DmpError(f"demonstration positions must have shape (K, D) = ({t.shape[0]}, D), "
                       f"got {q.shape}")
    if t.shape[0] < min_samples:
        raise DmpError(f"demonstration has {t.shape[0]} samples; at least {min_samples} are needed "
                       f"(2 per basis function)")
    for name, a in (("times", t), ("positions", q)):
        if not np.all(np.isfinite(a)):
            raise DmpError(f"demonstration {name} must be finite")
    if not np.all(np.diff(t) > 0.0):
        bad = int(np.argmin(np.diff(t)))
        raise DmpError(f"demonstration times must increase strictly; t[{bad}] = {t[bad]} >= "
                       f"t[{bad + 1}] = {t[bad + 1]}")
    # Missing derivatives: second-order finite differences (exact for quadratics, any sampling).
    qd = np.gradient(q, t, axis=0, edge_order=2) if qd is None else np.asarray(qd, dtype=float)
    qdd = np.gradient(qd, t, axis=0, edge_order=2) if qdd is None else np.asarray(qdd, dtype=float)
    for name, a in (("velocities", qd), ("accelerations", qdd)):
        if a.shape != q.shape:
            raise DmpError(f"demonstration {name} must have shape {q.shape} like the positions, "
                           f"got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise DmpError(f"demonstration {name} must be finite")
    return t - t[0], q, qd, qdd


def reference_forcing(formulation: Formulation, config: DmpConfig, t: np.ndarray, q: np.ndarray,
                      qd: np.ndarray, qdd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The phases z_t (K,) and the forcing f_t^ref (K, D) that make the transformed system reproduce a
    demonstration sampled at t (K,) from 0 to T_f, with positions / velocities / accelerations (K, D).

    MUELLING: f_ref = tau^2 q'' - alpha_y (beta_y (g - q) + tau g' - tau q') - tau^2 g'' (Eq. 3.9),
    g the quintic from the demonstration's first to its last sample (eta = 1 on the demonstration).
    KOBER / IJSPEERT: Eq. 3.6 solved for f, divided by the demonstration's eta = g_f - y_0.
    """
    tau = float(t[-1])
    z = phase_at_time(t, tau, config.alpha_z)   # Eq. 3.5 integrated exactly at constant tau
    gf, gdf = q[-1], qd[-1]
    if formulation is Formulation.MUELLING:
        b = quintic_coefficients(duration=tau, p_i=q[0], v_i=qd[0], a_i=qdd[0], p_f=gf, v_f=gdf,
                                 a_f=0.0)
        g, gd, gdd = evaluate(b, t, duration=tau)
        f = tau**2 * qdd - config.alpha_y * (config.beta_y * (g - q) + tau * (gd - qd)) - tau**2 * gdd
        return z, f
    eta = gf - q[0]
    flat = np.abs(eta) < 1e-9
    if np.any(flat):
        raise DmpError(
            f"joint(s) {np.flatnonzero(flat).tolist()} end where they start (g_f - y_0 = "
            f"{eta[flat].tolist()} rad); {formulation.value}'s scaling eta = g_f - y_0 cannot represent "
            f"such a demonstration (the thesis's Eq. 3.8 form can)")
    if formulation is Formulation.KOBER:
        g = gf + gdf * (t[:, None] - tau)
        attractor = (1.0 - z)[:, None] * config.alpha_y * (config.beta_y * (g - q) + tau * (gdf - qd))
    else:
        attractor = config.alpha_y * (config.beta_y * (gf - q) - tau * qd)
    return z, (tau**2 * qdd - attractor) / eta


def fit_weights(z: np.ndarray, f_ref: np.ndarray, centers: np.ndarray, widths: np.ndarray,
                regression: Regression) -> np.ndarray:
    """Weights (D, N) fitting Eq. 3.7 to f_ref (K, D) at phases z (K,).

    LWR (Eq. 3.12): w_n = (z^T Psi_n z)^-1 z^T Psi_n f_ref, one local fit per basis function.
    LEAST_SQUARES: one global fit of the normalised basis, min ||X w - f_ref||, X = z psi / sum psi.
    """
    psi = basis_activations(z, centers, widths)                                     # (K, N)
    if regression is Regression.LWR:
        den = psi.T @ (z * z)                                                       # (N,)
        num = (psi * z[:, None]).T @ f_ref                                          # (N, D)
        if np.any(den <= 1e-300):
            raise DmpError("a basis function has no demonstration samples in its support")
        return (num / den[:, None]).T
    X = psi * (z / psi.sum(axis=1))[:, None]
    w, *_ = np.linalg.lstsq(X, f_ref, rcond=None)
    return w.T


def learn_primitive(t, q, qd=None, qdd=None, *, formulation: Formulation = Formulation.MUELLING,
                    config: DmpConfig | None = None) -> DmpPrimitive:
    """Imitation learning (Algorithm 4) from one demonstration of the hitting movement.

    t: (K,) sample times, s, strictly increasing, any rate (need not be uniform); the movement runs
    from t[0] to the hitting time t[-1] = T_f. q, qd, qdd: (K, D) joint positions, velocities,
    accelerations; missing derivatives are estimated by finite differences of q. g_f = q[-1] and
    g-dot_f = qd[-1] (Algorithm 4's first line).
    """
    config = DmpConfig() if config is None else config
    if not isinstance(formulation, Formulation):
        raise DmpError(f"formulation must be a Formulation, got {formulation!r}")
    t, q, qd, qdd = _demo_arrays(t, q, qd, qdd, min_samples=2 * config.n_basis)
    z, f_ref = reference_forcing(formulation, config, t, q, qd, qdd)
    centers = basis_centers(config.n_basis, config.alpha_z)
    weights = fit_weights(z, f_ref, centers, basis_widths(centers, config.basis_overlap),
                          config.regression)
    return DmpPrimitive(formulation=formulation, config=config, weights=weights, start_position=q[0],
                        start_velocity=qd[0], start_acceleration=qdd[0], goal_position=q[-1],
                        goal_velocity=qd[-1], duration=float(t[-1]))
