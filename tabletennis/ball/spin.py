"""The kinds of spin a served ball carries, and their angular velocity in the world frame.

Spin (world frame, rad/s). For a ball whose horizontal heading is h (a unit vector in the x-y plane;
h = +y for a ball served straight at the robot) and z the world's up axis:
  * topspin   w = +rate (z x h): for h = +y that is about -x. The top of the ball moves forward, the
    Magnus force K_M (w x v) points down (the ball dips), and at the bounce the contact point slides
    backwards so friction kicks the ball forward (rigid-sphere impact law);
  * backspin  w = -rate (z x h): about +x for h = +y; the ball floats and checks after the bounce;
  * sidespin  w = rate z: counter-clockwise seen from above for rate > 0, Magnus force
    K_M (z x h) = -x for h = +y, i.e. the ball curves towards the robot's right (the robot faces -y).
Spin is constant in flight (flight.py); the thesis impact law leaves it untouched, the rigid-sphere law
couples it to the bounce.
"""

from __future__ import annotations

import enum
import math

import numpy as np

from tabletennis.errors import ServeError
from tabletennis.frames import UP_W


class SpinKind(enum.Enum):
    """The kind of spin a serve carries (see the module docstring for the axes)."""

    NONE = "none"
    TOP = "top"
    BACK = "back"
    SIDE = "side"


def spin_vector(kind: SpinKind, rate: float, heading_W) -> np.ndarray:
    """Angular velocity w_WBall [rad/s] of a serve with the given spin.

    Parameters
    ----------
    kind : SpinKind
    rate : float
        Spin rate [rad/s]; non-negative for top and back spin, signed for sidespin (positive is
        counter-clockwise seen from above).
    heading_W : (2,) or (3,) array
        The serve's horizontal direction in W (only x and y are used).

    Returns
    -------
    (3,) array
        w_WBall in W.
    """
    if not isinstance(kind, SpinKind):
        raise ServeError(f"spin_vector: kind must be a SpinKind, got {kind!r}")
    if not (isinstance(rate, (int, float)) and math.isfinite(rate)):
        raise ServeError(f"spin_vector: the spin rate must be a finite number of rad/s, got {rate!r}")
    if kind is SpinKind.NONE:
        return np.zeros(3)
    if kind is SpinKind.SIDE:
        return rate * UP_W
    h = np.array([heading_W[0], heading_W[1], 0.0], dtype=float)
    n = float(np.linalg.norm(h))
    if not n > 0.0:
        raise ServeError(f"spin_vector: heading {heading_W!r} has no horizontal direction")
    axis = np.cross(UP_W, h / n)    # for h = +y: -x
    return (rate if kind is SpinKind.TOP else -rate) * axis
