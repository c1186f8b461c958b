"""Aerodynamic force on the ball (drag, optional Magnus) and the ball's true-state readout.

Both systems sit between the plant and the rest of the diagram and do one thing each.

The ball's plant state is the free body's [q (qw qx qy qz x y z), v (w_WB, v_WB)] (13 numbers).

Half-step stagger (event mode): the discrete plant integrates the ball by symplectic Euler,
v+ = v + h a, p+ = p + h v+, which drifts positions by a h t / 2. Keeping the plant's ball velocity half
a step behind the true one (v_plant = v - h a / 2) makes the same update a leapfrog, second order. The
force is then evaluated at the true velocity v = v_plant + h a / 2, and every reader gets the true
velocity from `BallStateReadout`. In compliant mode (continuous plant) `half_step` is 0 and nothing is
staggered. The world writes states into the plant with `to_plant_velocity`, the inverse of the readout.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.multibody.tree import BodyIndex
from pydrake.systems.framework import BasicVector, LeafSystem

from tabletennis.ball.flight import acceleration
from tabletennis.ball.params import BallParams

BALL_STATE_SIZE = 13   # free body: quaternion, position, angular velocity, velocity


def true_velocity(v_plant: np.ndarray, w: np.ndarray, ball: BallParams, half_step: float,
                  held: bool = False) -> np.ndarray:
    """The ball's velocity at the plant's sample time, from the plant's (staggered) velocity.

    Solves v_plant = v - h/2 a(v) for v by fixed-point iteration (contraction h/2 |da/dv| ~ 1e-3), so
    that it is the exact inverse of `to_plant_velocity` to ~1e-12 m/s.
    """
    if half_step == 0.0 or held:
        return np.asarray(v_plant, dtype=float)
    v = v_plant + half_step * acceleration(v_plant, w, ball)
    return v_plant + half_step * acceleration(v, w, ball)


def to_plant_velocity(v: np.ndarray, w: np.ndarray, ball: BallParams, half_step: float) -> np.ndarray:
    """The staggered velocity to write into the plant for a ball whose true velocity is v."""
    if half_step == 0.0:
        return np.asarray(v, dtype=float)
    return v - half_step * acceleration(v, w, ball)


class BallAero(LeafSystem):
    """Drag -m C |v| v and Magnus m K_M (w x v) on the ball, as an externally applied force.

    Input ports:
        ball_plant_state: the ball's 13-vector plant state.
    Output ports:
        spatial_forces: list[ExternallyAppliedSpatialForce] for the plant's applied-force input.
    Parameters (numeric, in the Context):
        hold (1): 1 parks the ball: the force cancels gravity and drag is off (the world also zeroes
            the ball's velocity). 0 in play.
    """

    def __init__(self, ball_body_index: BodyIndex, ball: BallParams, half_step: float = 0.0):
        super().__init__()
        self._body_index = ball_body_index
        self._ball = ball
        self._half_step = float(half_step)
        self._state_port = self.DeclareVectorInputPort("ball_plant_state", BALL_STATE_SIZE)
        self._hold_index = self.DeclareNumericParameter(BasicVector([1.0]))
        self.DeclareAbstractOutputPort(
            "spatial_forces",
            lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
            self._calc_forces)

    @property
    def hold_parameter_index(self) -> int:
        return self._hold_index

    def set_hold(self, context, held: bool) -> None:
        context.get_mutable_numeric_parameter(self._hold_index).SetAtIndex(0, 1.0 if held else 0.0)

    def _calc_forces(self, context, output) -> None:
        # Plain floats: this runs at every plant step / integrator stage, and numpy's per-call
        # overhead on 3-vectors would dominate it.
        x = self._state_port.Eval(context)
        held = context.get_numeric_parameter(self._hold_index).GetAtIndex(0) > 0.5
        ball = self._ball
        m = ball.mass
        if held:
            f = (0.0, 0.0, m * ball.gravity)
        else:
            wx, wy, wz, vx, vy, vz = x[7], x[8], x[9], x[10], x[11], x[12]
            C, K, g = ball.drag_C, ball.magnus_K, ball.gravity
            for _ in range(2 if self._half_step else 0):   # the stagger (see true_velocity)
                ax, ay, az = _aero_acceleration(vx, vy, vz, wx, wy, wz, C, K)
                vx = x[10] + self._half_step * ax
                vy = x[11] + self._half_step * ay
                vz = x[12] + self._half_step * (az - g)
            ax, ay, az = _aero_acceleration(vx, vy, vz, wx, wy, wz, C, K)
            f = (m * ax, m * ay, m * az)
        force = ExternallyAppliedSpatialForce()
        force.body_index = self._body_index
        force.p_BoBq_B = np.zeros(3)
        force.F_Bq_W = SpatialForce(tau=np.zeros(3), f=np.array(f))
        output.set_value([force])


def _aero_acceleration(vx, vy, vz, wx, wy, wz, C, K):
    """Drag + Magnus acceleration (no gravity), the same as flight.acceleration, on floats."""
    speed = math.sqrt(vx * vx + vy * vy + vz * vz)
    ax, ay, az = -C * speed * vx, -C * speed * vy, -C * speed * vz
    if K:
        ax += K * (wy * vz - wz * vy)
        ay += K * (wz * vx - wx * vz)
        az += K * (wx * vy - wy * vx)
    return ax, ay, az


class BallStateReadout(LeafSystem):
    """The ball's true state [p_WBall, v_WBall, w_WBall] (9) from its plant state.

    Input ports:
        ball_plant_state: the ball's 13-vector plant state.
    Output ports:
        ball_state: [p_WBall (3), v_WBall (3), w_WBall (3)], SI units, world frame.
    """

    def __init__(self, ball: BallParams, half_step: float = 0.0):
        super().__init__()
        self._ball = ball
        self._half_step = float(half_step)
        self._state_port = self.DeclareVectorInputPort("ball_plant_state", BALL_STATE_SIZE)
        self._hold_index = self.DeclareNumericParameter(BasicVector([1.0]))
        self.DeclareVectorOutputPort("ball_state", 9, self._calc)

    def set_hold(self, context, held: bool) -> None:
        context.get_mutable_numeric_parameter(self._hold_index).SetAtIndex(0, 1.0 if held else 0.0)

    def _calc(self, context, output) -> None:
        x = self._state_port.Eval(context)
        held = context.get_numeric_parameter(self._hold_index).GetAtIndex(0) > 0.5
        w = x[7:10]
        v = true_velocity(x[10:13], w, self._ball, self._half_step, held)
        output.SetFromVector(np.concatenate([x[4:7], v, w]))
