"""The ball's flight: gravity, quadratic air drag (thesis Eq. 2.1) and optional Magnus lift. Pure numpy.

    a(v, w) = g - C |v| v + K_M (w x v),   C = c_w rho A / (2 m)

Spin w is constant in flight (no air torque is modelled). Two integrators:
  * `symplectic_euler_step`: the thesis's discrete form of Eq. (2.1), first order; what the thesis's
    EKF uses.
  * `rk4_step`: classical Runge-Kutta, fourth order; the reference integrator everything else uses.
"""

from __future__ import annotations

import math

import numpy as np

from tabletennis.ball.params import BallParams


def acceleration(v: np.ndarray, w: np.ndarray, ball: BallParams) -> np.ndarray:
    """Acceleration of the ball [m/s^2]; v, w of shape (3,) or (N, 3)."""
    v = np.asarray(v, dtype=float)
    if v.ndim == 1:   # the common single-ball case, on floats: numpy's per-call cost dominates here
        vx, vy, vz = float(v[0]), float(v[1]), float(v[2])
        c = -ball.drag_C * math.sqrt(vx * vx + vy * vy + vz * vz)
        ax, ay, az = c * vx, c * vy, c * vz - ball.gravity
        k = ball.magnus_K
        if k != 0.0:
            wx, wy, wz = float(w[0]), float(w[1]), float(w[2])
            ax += k * (wy * vz - wz * vy)
            ay += k * (wz * vx - wx * vz)
            az += k * (wx * vy - wy * vx)
        return np.array([ax, ay, az])
    else:
        speed = np.sqrt(np.einsum("...i,...i->...", v, v))[..., None]
    a = -ball.drag_C * speed * v
    a[..., 2] -= ball.gravity
    k = ball.magnus_K
    if k != 0.0:
        a = a + k * np.cross(w, v)
    return a


def symplectic_euler_step(p: np.ndarray, v: np.ndarray, dt: float,
                          ball: BallParams) -> tuple[np.ndarray, np.ndarray]:
    """One step of the thesis's Eq. (2.1): v+ = v + a(v) dt, p+ = p + v+ dt (no spin)."""
    v_next = v + acceleration(v, np.zeros(3), ball) * dt
    return p + v_next * dt, v_next


def rk4_step(p: np.ndarray, v: np.ndarray, w: np.ndarray, h: float,
             ball: BallParams) -> tuple[np.ndarray, np.ndarray]:
    """One classical RK4 step of the free flight over h seconds."""
    k1v = acceleration(v, w, ball)
    v2 = v + 0.5 * h * k1v
    k2v = acceleration(v2, w, ball)
    v3 = v + 0.5 * h * k2v
    k3v = acceleration(v3, w, ball)
    v4 = v + h * k3v
    k4v = acceleration(v4, w, ball)
    p_next = p + h / 6.0 * (v + 2.0 * v2 + 2.0 * v3 + v4)
    v_next = v + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
    return p_next, v_next


def fly(p: np.ndarray, v: np.ndarray, w: np.ndarray, duration: float, ball: BallParams,
        max_step: float = 2e-3) -> tuple[np.ndarray, np.ndarray]:
    """Free flight (no contacts) over `duration` seconds (negative flies backwards)."""
    p = np.asarray(p, dtype=float)
    v = np.asarray(v, dtype=float)
    w = np.asarray(w, dtype=float)
    n = max(1, int(np.ceil(abs(duration) / max_step - 1e-9)))
    h = duration / n
    for _ in range(n):
        p, v = rk4_step(p, v, w, h, ball)
    return p, v


def hermite(p0: np.ndarray, v0: np.ndarray, p1: np.ndarray, v1: np.ndarray, h: float,
            s: float) -> np.ndarray:
    """Cubic Hermite interpolation of position at fraction s in [0, 1] of a step of length h."""
    s2 = s * s
    s3 = s2 * s
    return ((2 * s3 - 3 * s2 + 1) * p0 + (s3 - 2 * s2 + s) * h * v0
            + (-2 * s3 + 3 * s2) * p1 + (s3 - s2) * h * v1)
