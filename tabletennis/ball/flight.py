"""The ball's flight: gravity, quadratic air drag (thesis Eq. 2.1) and optional Magnus lift. Pure numpy.

    a(v, w) = g - C |v| v + K_M (w x v),   C = c_w rho A / (2 m)

Spin w is constant in flight (no air torque is modelled). Two integrators:
  * `symplectic_euler_step`: the thesis's discrete form of Eq. (2.1), first order; what the thesis's
    EKF uses.
  * `rk4_step`: classical Runge-Kutta, fourth order; the reference integrator everything else uses
    (its arithmetic, `rk4_floats`, compiled with numba: scalar steps no array expression batches).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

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


@njit(cache=True)
def _acc(ux, uy, uz, C, g, k, wx, wy, wz):
    """acceleration() on floats: the RK4 stages' hot path (numpy's per-call cost dominates 3-vectors)."""
    c = -C * math.sqrt(ux * ux + uy * uy + uz * uz)
    ax, ay, az = c * ux, c * uy, c * uz - g
    if k != 0.0:
        ax += k * (wy * uz - wz * uy)
        ay += k * (wz * ux - wx * uz)
        az += k * (wx * uy - wy * ux)
    return ax, ay, az


@njit(cache=True)
def rk4_floats(px, py, pz, vx, vy, vz, wx, wy, wz, h, C, g, k):
    """One classical RK4 step of the free flight on floats, compiled (numba, no fastmath: the
    operations of this source in its order, so the same numbers as the source run by Python;
    `rk4_floats.py_func` is that, tests/ball/test_free_flight.py compares them): (p+, v+) as six
    floats. C, g, k: BallParams.drag_C, gravity, magnus_K (w is not read when k is 0)."""
    hh = 0.5 * h
    a1x, a1y, a1z = _acc(vx, vy, vz, C, g, k, wx, wy, wz)
    v2x, v2y, v2z = vx + hh * a1x, vy + hh * a1y, vz + hh * a1z
    a2x, a2y, a2z = _acc(v2x, v2y, v2z, C, g, k, wx, wy, wz)
    v3x, v3y, v3z = vx + hh * a2x, vy + hh * a2y, vz + hh * a2z
    a3x, a3y, a3z = _acc(v3x, v3y, v3z, C, g, k, wx, wy, wz)
    v4x, v4y, v4z = vx + h * a3x, vy + h * a3y, vz + h * a3z
    a4x, a4y, a4z = _acc(v4x, v4y, v4z, C, g, k, wx, wy, wz)
    h6 = h / 6.0
    return (px + h6 * (vx + 2.0 * v2x + 2.0 * v3x + v4x),
            py + h6 * (vy + 2.0 * v2y + 2.0 * v3y + v4y),
            pz + h6 * (vz + 2.0 * v2z + 2.0 * v3z + v4z),
            vx + h6 * (a1x + 2.0 * a2x + 2.0 * a3x + a4x),
            vy + h6 * (a1y + 2.0 * a2y + 2.0 * a3y + a4y),
            vz + h6 * (a1z + 2.0 * a2z + 2.0 * a3z + a4z))


def rk4_step(p: np.ndarray, v: np.ndarray, w: np.ndarray, h: float,
             ball: BallParams) -> tuple[np.ndarray, np.ndarray]:
    """One classical RK4 step of the free flight over h seconds (`rk4_floats` on the vectors'
    entries)."""
    k = ball.magnus_K
    wx, wy, wz = (float(w[0]), float(w[1]), float(w[2])) if k != 0.0 else (0.0, 0.0, 0.0)
    px, py, pz, vx, vy, vz = rk4_floats(float(p[0]), float(p[1]), float(p[2]), float(v[0]),
                                        float(v[1]), float(v[2]), wx, wy, wz, float(h),
                                        ball.drag_C, ball.gravity, k)
    return np.array([px, py, pz]), np.array([vx, vy, vz])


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
