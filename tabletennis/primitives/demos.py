"""Synthetic 7-DoF striking demonstrations, standing in for kinesthetic teach-in recordings.

A demonstration is the hitting stage of a forehand stroke: the arm starts at rest, swings back, then
swings forward through the hitting posture with a non-zero joint velocity at the hitting time T_f (the
thesis's demonstrations are cut at ball-racket contact, Section 3.3.3). Each joint's path, with
s = t / T_f in [0, 1], is

    q(s) = q_0 + a h(s) + v_f T_f k(s) + b B(s) + W(s)

    h(s) = s - sin(2 pi s) / (2 pi)         a smooth step 0 -> 1 with zero end velocities (amplitude a)
    k(s) = 0.8 (-4 s^3 + 7 s^4 - 3 s^5)     the final velocity v_f (k(1) = 0, k'(1) = 1); its dip below
         + 0.2 (s^4 - s^3)                  zero is the backswing; the second part leaves a small
                                            acceleration at the hit, k''(1) = 1.2
    B(s) = sin(pi s)^3 (1 - s)              an extra early backswing of size b
    W(s) = sin(pi s)^4 sum_k c_k sin(k pi s + phi_k)   a small seeded "hand" wobble

All terms vanish with their first two derivatives at s = 0, so the stroke starts at rest with zero
acceleration; it is not a polynomial, so no DMP target reproduces it without its forcing term.
Derivatives are analytic (rad, rad/s, rad/s^2).

The strokes are ones our WAM can execute (tests/primitives/test_demos.py): every demonstration of
seeds 0-9 at the default 0.5 s stays inside the joint limits, uses at most 59 % of a joint's speed
limit and 30 % of the torque its motor gives at that speed (planning/limits.py), keeps every link
10 cm from the table and from the arm, and played through the world and the inverse-dynamics
controller ends within 1 mrad of its goal with no joint at its torque limit. (An earlier set, with
J1 swinging 0.9 rad to 2.5 rad/s from a generic posture, needed 1.1-1.7x J1's speed limit and put
the racket into the table and against the upper arm: executed, it ended 0.17-0.22 rad from its goals
on average, with J1 and J6 at their torque limits for up to 63 % and 51 % of the stroke.)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from tabletennis.errors import DmpError

N_JOINTS = 7
# Nominal per-joint values of the stroke (WAM joints 1..7); each demonstration scales them by a seeded
# factor in [0.8, 1.2] so that a library of demonstrations differs like repeated teach-in strokes.
# The stroke is a wide forehand the WAM in our scene can run (module docstring): it starts at the
# stroke library's wide-forehand backswing posture (planning/strokes.py), where every link is 10 cm
# clear of the table and of the arm itself, and meets the hitting plane (y = -0.15 to -0.25 m) with
# the blade facing the opponent, moving at 1.6-2.1 m/s towards it.
_START_POSITION = np.array([0.73, 0.36, 0.92, 2.08, -1.89, -0.14, 0.17])     # rad
_AMPLITUDE = np.array([-0.25, -0.15, -0.30, 0.15, -0.15, -0.15, -0.12])      # rad, q(T_f) - q(0)
_FINAL_VELOCITY = np.array([-1.2, 0.6, -1.5, -0.5, -0.5, 1.0, -0.4])         # rad/s at T_f
_BACKSWING = np.array([0.04, -0.05, 0.05, 0.03, 0.03, -0.03, 0.03])          # rad
_WOBBLE = 0.01                                                               # rad, size of W


@dataclass(frozen=True, eq=False)
class Demonstration:
    """A sampled joint trajectory: t (K,) s from 0 to T_f; position, velocity, acceleration (K, D)."""

    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])

    @property
    def n_dofs(self) -> int:
        return self.position.shape[1]


def _terms(s: np.ndarray):
    """(value, d/ds, d2/ds2) of h, k, B and the wobble envelope P = sin(pi s)^4; each (K,)."""
    two_pi = 2.0 * math.pi
    h = (s - np.sin(two_pi * s) / two_pi, 1.0 - np.cos(two_pi * s), two_pi * np.sin(two_pi * s))
    k = (0.8 * (-4 * s**3 + 7 * s**4 - 3 * s**5) + 0.2 * (s**4 - s**3),
         0.8 * (-12 * s**2 + 28 * s**3 - 15 * s**4) + 0.2 * (4 * s**3 - 3 * s**2),
         0.8 * (-24 * s + 84 * s**2 - 60 * s**3) + 0.2 * (12 * s**2 - 6 * s))
    S, C, pi = np.sin(math.pi * s), np.cos(math.pi * s), math.pi
    B = (S**3 * (1 - s),
         3 * pi * S**2 * C * (1 - s) - S**3,
         3 * pi**2 * (1 - s) * (2 * S * C**2 - S**3) - 6 * pi * S**2 * C)
    P = (S**4, 4 * pi * S**3 * C, 4 * pi**2 * (3 * S**2 * C**2 - S**4))
    return h, k, B, P


def striking_demonstration(*, seed: int = 0, duration: float = 0.5, rate_hz: float = 500.0,
                           near_zero_amplitude_joints: Sequence[int] = (),
                           near_zero_amplitude: float = 0.005) -> Demonstration:
    """One seeded 7-DoF striking demonstration sampled at `rate_hz` over [0, duration] (s).

    Joints listed in `near_zero_amplitude_joints` end `near_zero_amplitude` rad from where they start
    (yet swing back and forth and have a final velocity): the thesis's Fig. 3.5 case.
    """
    if not (math.isfinite(duration) and duration > 0.0):
        raise DmpError(f"duration must be a positive number of seconds, got {duration!r}")
    if not (math.isfinite(rate_hz) and rate_hz > 0.0):
        raise DmpError(f"rate_hz must be a positive number, got {rate_hz!r}")
    n = int(round(duration * rate_hz))
    if n < 2:
        raise DmpError(f"duration {duration} s at {rate_hz} Hz gives fewer than 3 samples")
    rng = np.random.default_rng(seed)
    scale = lambda: rng.uniform(0.8, 1.2, N_JOINTS)  # noqa: E731
    a, vf, b = _AMPLITUDE * scale(), _FINAL_VELOCITY * scale(), _BACKSWING * scale()
    for j in near_zero_amplitude_joints:
        if not 0 <= j < N_JOINTS:
            raise DmpError(f"near_zero_amplitude_joints has {j}; joints are 0..{N_JOINTS - 1}")
        a[j] = near_zero_amplitude
    wobble_c = rng.normal(0.0, _WOBBLE, (3, N_JOINTS))
    wobble_phi = rng.uniform(0.0, 2.0 * math.pi, (3, N_JOINTS))

    t = np.linspace(0.0, duration, n + 1)
    s = t / duration
    (h, h1, h2), (k, k1, k2), (B, B1, B2), (P, P1, P2) = _terms(s)
    col = lambda x: x[:, None]  # noqa: E731
    Q = np.zeros((n + 1, N_JOINTS))
    Q1, Q2 = np.zeros_like(Q), np.zeros_like(Q)
    for m in range(3):
        w = (m + 1) * math.pi
        arg = w * col(s) + wobble_phi[m]
        Q += wobble_c[m] * np.sin(arg)
        Q1 += wobble_c[m] * w * np.cos(arg)
        Q2 -= wobble_c[m] * w * w * np.sin(arg)
    q = _START_POSITION + a * col(h) + vf * duration * col(k) + b * col(B) + col(P) * Q
    dq_ds = a * col(h1) + vf * duration * col(k1) + b * col(B1) + col(P1) * Q + col(P) * Q1
    d2q_ds2 = (a * col(h2) + vf * duration * col(k2) + b * col(B2)
               + col(P2) * Q + 2.0 * col(P1) * Q1 + col(P) * Q2)
    return Demonstration(t=t, position=q, velocity=dq_ds / duration,
                         acceleration=d2q_ds2 / duration**2)


def demonstration_library(n: int, *, seed: int = 0, **kwargs) -> list[Demonstration]:
    """`n` demonstrations with seeds seed, seed + 1, ... (other arguments as striking_demonstration)."""
    return [striking_demonstration(seed=seed + i, **kwargs) for i in range(n)]
