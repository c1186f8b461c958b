"""The canonical system and the forcing term's basis (thesis Section 3.2.3), pure numpy:

    canonical system (Eq. 3.5)      tau * dz/dt = -alpha_z * z,               z(0) = 1
    forcing term (Eq. 3.7)          f(z) = sum_n w_n psi_n(z) z / sum_n psi_n(z),
                                    psi_n(z) = exp(-rho_n (z - mu_n)^2)

One canonical system drives the D transformed systems (one per joint) of primitives/formulations.py.
tau is the movement's duration T_f, so -tau ln(z) / alpha_z is the time since the start (the "virtual
time"; it reaches T_f when z reaches exp(-alpha_z)). Algorithm 4 writes "tau z-dot = alpha_z z" (the
sign is lost in the text's extraction); Eq. 3.5 has -alpha_z, which we use.

Shapes: N basis functions, K samples in time, D joints; times in s.
"""

from __future__ import annotations

import math

import numpy as np


def canonical_step(z: float, dt: float, tau: float, alpha_z: float) -> float:
    """The phase after `dt` s: the exact flow of Eq. 3.5, tau dz/dt = -alpha_z z, at constant tau."""
    return z * math.exp(-alpha_z * dt / tau)


def phase_at_time(t: np.ndarray | float, tau: float, alpha_z: float) -> np.ndarray:
    """z(t) = exp(-alpha_z t / tau) for constant tau; t: (K,) -> (K,)."""
    return np.exp(-alpha_z * np.asarray(t, dtype=float) / tau)


def time_of_phase(z: np.ndarray | float, tau: float, alpha_z: float) -> np.ndarray | float:
    """The (virtual) time of phase z, -tau ln(z) / alpha_z (Eq. 3.6 / 3.8); z: (K,) -> (K,)."""
    return -tau * np.log(z) / alpha_z


def basis_centers(n_basis: int, alpha_z: float) -> np.ndarray:
    """Centres mu_n (N,) of the basis functions, equally spaced in time over [0, T_f]:
    mu_n = exp(-alpha_z n / (N - 1)), from 1 down to exp(-alpha_z)."""
    return np.exp(-alpha_z * np.arange(n_basis) / (n_basis - 1))


def basis_widths(centers: np.ndarray, overlap: float) -> np.ndarray:
    """Bandwidths rho_n (N,) such that psi_n(mu_{n+1}) = overlap; the last copies its neighbour's."""
    gaps = np.diff(centers)
    widths = np.empty_like(centers)
    widths[:-1] = math.log(1.0 / overlap) / gaps**2
    widths[-1] = widths[-2]
    return widths


def basis_activations(z: np.ndarray, centers: np.ndarray, widths: np.ndarray) -> np.ndarray:
    """psi_n(z) = exp(-rho_n (z - mu_n)^2); z: (K,) -> (K, N)."""
    z = np.asarray(z, dtype=float)
    return np.exp(-widths * (z[:, None] - centers) ** 2)


def forcing_term(z: np.ndarray, weights: np.ndarray, centers: np.ndarray,
                 widths: np.ndarray) -> np.ndarray:
    """Eq. 3.7, f = sum_n w_n psi_n(z) z / sum_n psi_n(z); z: (K,), weights: (D, N) -> f: (K, D)."""
    psi = basis_activations(z, centers, widths)
    return (psi @ weights.T) * (np.asarray(z)[:, None] / psi.sum(axis=1, keepdims=True))
