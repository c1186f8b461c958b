"""Aerodynamic force on the ball (drag, optional Magnus) and the ball's true-state readout.

Both sit between the plant and the rest of the diagram and do one thing each. In event mode neither
is a Python system: every Python LeafSystem in a diagram costs a call into Python at every simulator
step (the simulator asks each system for its witness functions), measured at about a tenth of the
event-mode step. There the force is a ConstantVectorSource whose value the event engine sets
(`HeldBallAero`), and the readout is made of Drake's C++ blocks.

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
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem, OutputPort
from pydrake.systems.primitives import Adder, ConstantVectorSource, MatrixGain, Multiplexer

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


def aero_force(x: np.ndarray, held: bool, ball: BallParams, half_step: float,
               lead: float = 0.0) -> tuple[float, float, float]:
    """Aerodynamic force [N] on the ball, `lead` seconds after the time of its plant state x (13).

    held: the ball is parked; the force then cancels gravity. half_step: the stagger (h / 2, or 0).
    The lead flight is one midpoint (RK2) step, ~1e-8 m/s for leads of a few ms. Plain floats: this
    runs at every integrator stage in compliant mode, and numpy's per-call cost on 3-vectors would
    dominate it.
    """
    m = ball.mass
    if held:
        return (0.0, 0.0, m * ball.gravity)
    wx, wy, wz, vx, vy, vz = x[7], x[8], x[9], x[10], x[11], x[12]
    C, K, g = ball.drag_C, ball.magnus_K, ball.gravity
    for _ in range(2 if half_step else 0):   # the stagger (see true_velocity)
        ax, ay, az = _aero_acceleration(vx, vy, vz, wx, wy, wz, C, K)
        vx = x[10] + half_step * ax
        vy = x[11] + half_step * ay
        vz = x[12] + half_step * (az - g)
    if lead > 0.0:
        ax, ay, az = _aero_acceleration(vx, vy, vz, wx, wy, wz, C, K)
        half = 0.5 * lead
        mx, my, mz = vx + half * ax, vy + half * ay, vz + half * (az - g)
        ax, ay, az = _aero_acceleration(mx, my, mz, wx, wy, wz, C, K)
        vx, vy, vz = vx + lead * ax, vy + lead * ay, vz + lead * (az - g)
    ax, ay, az = _aero_acceleration(vx, vy, vz, wx, wy, wz, C, K)
    return (m * ax, m * ay, m * az)


def _aero_acceleration(vx, vy, vz, wx, wy, wz, C, K):
    """Drag + Magnus acceleration (no gravity), the same as flight.acceleration, on floats."""
    speed = math.sqrt(vx * vx + vy * vy + vz * vz)
    ax, ay, az = -C * speed * vx, -C * speed * vy, -C * speed * vz
    if K:
        ax += K * (wy * vz - wz * vy)
        ay += K * (wz * vx - wx * vz)
        az += K * (wx * vy - wy * vx)
    return ax, ay, az


class BallAero(LeafSystem):
    """Drag -m C |v| v and Magnus m K_M (w x v) on the ball, as a generalized force that follows the
    ball's state at every integrator stage (compliant mode).

    The ball's generalized velocities are [w_WB, v_WB] (world frame), so its generalized forces are
    [torque, force] in the world frame.

    Input ports:
        ball_plant_state: the ball's 13-vector plant state.
    Output ports:
        generalized_force: the plant's generalized forces (num_velocities), zero except the ball's.
    Parameters (numeric, in the Context):
        hold (1): 1 parks the ball: the force cancels gravity and drag is off. 0 in play.
    """

    def __init__(self, num_velocities: int, ball_force_index: int, ball: BallParams):
        super().__init__()
        self._f0 = int(ball_force_index)   # index of the ball's force x in the generalized forces
        self._ball = ball
        self._state_port = self.DeclareVectorInputPort("ball_plant_state", BALL_STATE_SIZE)
        self._hold_index = self.DeclareNumericParameter(BasicVector([1.0]))
        self.DeclareVectorOutputPort("generalized_force", num_velocities, self._calc)

    def set_hold(self, context, held: bool) -> None:
        context.get_mutable_numeric_parameter(self._hold_index).SetAtIndex(0, 1.0 if held else 0.0)

    def _calc(self, context, output) -> None:
        held = context.get_numeric_parameter(self._hold_index).GetAtIndex(0) > 0.5
        f = aero_force(self._state_port.Eval(context), held, self._ball, 0.0)
        out = output.get_mutable_value()
        out[:] = 0.0
        out[self._f0:self._f0 + 3] = f


class HeldBallAero:
    """Event mode: the aerodynamic force held over a few plant steps, set by the event engine.

    The force lives in a ConstantVectorSource's value (a numeric parameter of its Context), so the
    plant reads it without calling Python. `refresh(context, x, held, steps)` sets it for the next
    `steps` plant steps from the ball's plant state x now. A (staggered) plant step at t_k applies the
    force of time t_k, so the time-centred value for steps t, t + h, ..., t + (steps - 1) h is the
    force at their mean time t + (steps - 1) h / 2: the flight stays second order in the hold (3e-5 m
    off the reference after 0.35 s for 5 steps of 2 ms). The engine refreshes after every write of the
    ball's state.
    """

    def __init__(self, builder: DiagramBuilder, num_velocities: int, ball_force_index: int,
                 ball: BallParams, half_step: float):
        self._f0 = int(ball_force_index)
        self._ball = ball
        self._half_step = float(half_step)
        self._value = np.zeros(num_velocities)
        self.source = builder.AddSystem(ConstantVectorSource(self._value))
        self.source.set_name("ball_aero_held")

    def get_output_port(self) -> OutputPort:
        return self.source.get_output_port()

    def refresh(self, source_context, x: np.ndarray, held: bool, steps: int) -> None:
        lead = (steps - 1) * self._half_step   # (steps - 1) h / 2
        self._value[self._f0:self._f0 + 3] = aero_force(x, held, self._ball, self._half_step, lead)
        self.source.get_mutable_source_value(source_context).SetFromVector(self._value)


def add_ball_state_readout(builder: DiagramBuilder, ball_plant_state: OutputPort,
                           generalized_force: OutputPort, num_velocities: int,
                           ball_force_index: int, ball: BallParams, half_step: float) -> OutputPort:
    """Adds the ball's true-state readout; returns its output port `ball_state`.

    ball_state: [p_WBall (3), v_WBall (3), w_WBall (3)], SI units, world frame. Drake C++ blocks:
        v_WBall = v_plant + h/2 (F / m + g), with F the applied aerodynamic force, undoes the stagger
        (exactly for a force held over the step, to ~1e-4 m/s otherwise); with half_step = 0 the
        plant's velocity is passed through.
    """
    n_in = BALL_STATE_SIZE + num_velocities
    D = np.zeros((9, n_in))
    D[0:3, 4:7] = np.eye(3)       # p_WBall from q = [quaternion, position]
    D[3:6, 10:13] = np.eye(3)     # v from v = [w, v]
    D[6:9, 7:10] = np.eye(3)      # w
    offset = np.zeros(9)
    if half_step:
        f0 = BALL_STATE_SIZE + ball_force_index
        D[3:6, f0:f0 + 3] = half_step / ball.mass * np.eye(3)
        offset[5] = -half_step * ball.gravity
    mux = builder.AddSystem(Multiplexer([BALL_STATE_SIZE, num_velocities]))
    mux.set_name("ball_state_inputs")
    gain = builder.AddSystem(MatrixGain(D))
    gain.set_name("ball_state_readout")
    const = builder.AddSystem(ConstantVectorSource(offset))
    const.set_name("ball_state_gravity_half_step")
    add = builder.AddSystem(Adder(2, 9))
    add.set_name("ball_state")
    builder.Connect(ball_plant_state, mux.get_input_port(0))
    builder.Connect(generalized_force, mux.get_input_port(1))
    builder.Connect(mux.get_output_port(), gain.get_input_port())
    builder.Connect(gain.get_output_port(), add.get_input_port(0))
    builder.Connect(const.get_output_port(), add.get_input_port(1))
    return add.get_output_port()
