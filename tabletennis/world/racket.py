"""Contact geometry of the racket blade and its motion inside one plant step. Pure numpy.

The blade is a solid cylinder (disc) of radius `radius` and thickness `thickness`, centred on the racket
frame R whose z axis is the blade normal. The gap of the ball (centre p, radius r) is the distance from
its centre to the disc minus r; the contact normal points from the closest point of the disc to the
centre, so face and rim hits are handled alike.

Inside a plant step the racket pose is interpolated between the step's end poses: position linearly
(error a h^2 / 8, 0.1 mm at 234 m/s^2 and 2 ms) and orientation along the geodesic; its velocity the same
way. A prototype measured the coarse-step arm 0.3-1.3 mm ahead of a fine reference at 1 ms
(docs/reference-data.md D2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class BladeGeometry:
    radius: float      # m
    thickness: float   # m


def blade_gap(p_R: np.ndarray, blade: BladeGeometry, ball_radius: float) -> tuple[float, np.ndarray]:
    """Gap [m] and contact normal (in R) of a ball whose centre is p_R in the racket frame."""
    x, y, z = float(p_R[0]), float(p_R[1]), float(p_R[2])
    rho = math.hypot(x, y)
    half = 0.5 * blade.thickness
    # Closest point of the solid cylinder.
    if rho > blade.radius:
        cx, cy = x * blade.radius / rho, y * blade.radius / rho
    else:
        cx, cy = x, y
    cz = min(max(z, -half), half)
    d = np.array([x - cx, y - cy, z - cz])
    dist = math.sqrt(float(d @ d))
    if dist > 1e-12:
        return dist - ball_radius, d / dist
    # Centre inside the blade (deep penetration): push out through the nearer face.
    n = np.array([0.0, 0.0, 1.0 if z >= 0.0 else -1.0])
    return -(half - abs(z)) - ball_radius, n


def _skew(u: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -u[2], u[1]], [u[2], 0.0, -u[0]], [-u[1], u[0], 0.0]])


def _rotation_log(R: np.ndarray) -> np.ndarray:
    """Axis-angle vector of a rotation matrix (angle < pi)."""
    c = max(-1.0, min(1.0, 0.5 * (np.trace(R) - 1.0)))
    theta = math.acos(c)
    if theta < 1e-9:
        return np.zeros(3)
    k = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]]) / (2.0 * math.sin(theta))
    return theta * k


def _rotation_exp(u: np.ndarray) -> np.ndarray:
    theta = float(np.linalg.norm(u))
    if theta < 1e-12:
        return np.eye(3)
    K = _skew(u / theta)
    return np.eye(3) + math.sin(theta) * K + (1.0 - math.cos(theta)) * K @ K


@dataclass(frozen=True)
class RacketMotion:
    """The racket frame's pose and spatial velocity at the two ends of a step [t0, t1]."""

    t0: float
    t1: float
    R_WR0: np.ndarray
    p_WR0: np.ndarray
    R_WR1: np.ndarray
    p_WR1: np.ndarray
    v_WR0: np.ndarray
    w_WR0: np.ndarray
    v_WR1: np.ndarray
    w_WR1: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "_log", _rotation_log(self.R_WR0.T @ self.R_WR1))

    @property
    def rotation_angle(self) -> float:
        return float(np.linalg.norm(self._log))

    def pose(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        s = (t - self.t0) / (self.t1 - self.t0)
        return (self.R_WR0 @ _rotation_exp(s * self._log),
                self.p_WR0 + s * (self.p_WR1 - self.p_WR0))

    def velocity_at(self, t: float, p_WC: np.ndarray) -> np.ndarray:
        """Velocity of the racket's material point at world position p_WC at time t."""
        s = (t - self.t0) / (self.t1 - self.t0)
        _, p_WR = self.pose(t)
        v = self.v_WR0 + s * (self.v_WR1 - self.v_WR0)
        w = self.w_WR0 + s * (self.w_WR1 - self.w_WR0)
        return v + np.cross(w, p_WC - p_WR)

    def gap(self, t: float, p_WBall: np.ndarray, blade: BladeGeometry,
            ball_radius: float) -> tuple[float, np.ndarray]:
        """Gap and world-frame contact normal of the ball at time t."""
        R, p = self.pose(t)
        g, n_R = blade_gap(R.T @ (p_WBall - p), blade, ball_radius)
        return g, R @ n_R
