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
    """Drag -m C |v| v and Magnus m K_M (w x v) on the ball, as a generalized force.

    The ball's generalized velocities are [w_WB, v_WB] (world frame), so its generalized forces are
    [torque, force] in the world frame.

    Two ways to evaluate it:
      * direct (sampled = False; compliant mode): the force follows the ball's state at every
        integrator stage.
      * sampled (sampled = True; event mode): the force is a discrete state that the event engine
        sets with `refresh(context, steps)` for the next `steps` plant steps and that is held over
        them, so the Python code runs once per few steps instead of at every step (it cost about 25
        us of a 75 us step). A (staggered) plant step at t_k applies the force of time t_k, so the
        time-centred value for steps t, t + h, ..., t + (steps - 1) h is the force at their mean time
        t + (steps - 1) h / 2, reached by flying the ball there with the reference model: the flight
        stays second order. The engine refreshes after every write of the ball's state.

    Input ports:
        ball_plant_state: the ball's 13-vector plant state.
    Output ports:
        generalized_force: the plant's generalized forces (num_velocities), zero except the ball's.
    Parameters (numeric, in the Context):
        hold (1): 1 parks the ball: the force cancels gravity and drag is off (the world also zeroes
            the ball's velocity). 0 in play.
    State (sampled only): the held force on the ball [N] (3).
    """

    def __init__(self, num_velocities: int, ball_force_index: int, ball: BallParams,
                 half_step: float = 0.0, sampled: bool = False):
        super().__init__()
        self._f0 = int(ball_force_index)   # index of the ball's force x in the generalized forces
        self._ball = ball
        self._half_step = float(half_step)
        self._sampled = sampled
        self._state_port = self.DeclareVectorInputPort("ball_plant_state", BALL_STATE_SIZE)
        self._hold_index = self.DeclareNumericParameter(BasicVector([1.0]))
        if sampled:
            self._force_state = self.DeclareDiscreteState(3)
            self.DeclareVectorOutputPort("generalized_force", num_velocities, self._output_held,
                                         prerequisites_of_calc={self.xd_ticket()})
        else:
            self.DeclareVectorOutputPort("generalized_force", num_velocities, self._output_direct)

    def set_hold(self, context, held: bool) -> None:
        context.get_mutable_numeric_parameter(self._hold_index).SetAtIndex(0, 1.0 if held else 0.0)

    # The force ------------------------------------------------------------------------------------
    def _force(self, context, lead: float = 0.0) -> tuple[float, float, float]:
        """Force on the ball, `lead` seconds after the context's time (flown there if lead > 0)."""
        x = self._state_port.Eval(context)
        held = context.get_numeric_parameter(self._hold_index).GetAtIndex(0) > 0.5
        ball = self._ball
        m = ball.mass
        if held:
            return (0.0, 0.0, m * ball.gravity)
        wx, wy, wz, vx, vy, vz = x[7], x[8], x[9], x[10], x[11], x[12]
        C, K, g = ball.drag_C, ball.magnus_K, ball.gravity
        for _ in range(2 if self._half_step else 0):   # the stagger (see true_velocity)
            ax, ay, az = _aero_acceleration(vx, vy, vz, wx, wy, wz, C, K)
            vx = x[10] + self._half_step * ax
            vy = x[11] + self._half_step * ay
            vz = x[12] + self._half_step * (az - g)
        if lead > 0.0:   # fly there: one midpoint (RK2) step, ~1e-8 m/s for leads of a few ms
            ax, ay, az = _aero_acceleration(vx, vy, vz, wx, wy, wz, C, K)
            half = 0.5 * lead
            mx, my, mz = vx + half * ax, vy + half * ay, vz + half * (az - g)
            ax, ay, az = _aero_acceleration(mx, my, mz, wx, wy, wz, C, K)
            vx, vy, vz = vx + lead * ax, vy + lead * ay, vz + lead * (az - g)
        ax, ay, az = _aero_acceleration(vx, vy, vz, wx, wy, wz, C, K)
        return (m * ax, m * ay, m * az)

    def _write(self, output, f) -> None:
        out = output.get_mutable_value()
        out[:] = 0.0
        out[self._f0:self._f0 + 3] = f

    def _output_direct(self, context, output) -> None:
        self._write(output, self._force(context))

    def _output_held(self, context, output) -> None:
        self._write(output, context.get_discrete_state(self._force_state).value())

    def refresh(self, context, steps: int) -> None:
        """Sets the held force for the next `steps` plant steps from the ball's state now."""
        if not self._sampled:
            return
        lead = (steps - 1) * self._half_step   # (steps - 1) h / 2
        f = self._force(context, lead=lead)
        context.get_mutable_discrete_state(self._force_state).SetFromVector(f)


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
