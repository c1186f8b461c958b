"""The WAM's motors: the torque each joint can get falls with its speed, between controller and plant.

A joint's drive is a DC motor behind a current-limited amplifier on a fixed supply. Its torque is
k_t i with i = (V - k_e w) / R: at the supply voltage the torque available in the direction of motion
falls linearly with speed, from the stall torque at rest to zero at the no-load speed w_0, and beyond
w_0 the back EMF brakes the joint; the amplifier's current limit caps the torque at the effort limit
tau_max either way (the linear torque-speed line of a DC motor, e.g. Spong, Hutchinson & Vidyasagar,
*Robot Modeling and Control*, 2006, section 6.2). With the stall torque taken as the effort limit
(conservative: the real stall torque of the supply is higher than the amplifier's limit) and the
no-load speed as the model's joint velocity limit (models/README.md: derived no-load bounds at
48 V), the torque a joint turning at w can receive is

    tau in [-tau_max clip(1 + w / w_0, -1, 1),  tau_max clip(1 - w / w_0, -1, 1)],

so that no command, whatever a controller or a bug asks for, can make a joint's own motor drive it past
its speed limit: at w_0 the motor can only brake. What the motors cannot stop is the rest of the
arm: gravity and the reaction of other joints' torques (the mass matrix couples them) can still
back-drive a joint beyond w_0 when the commands are violent (measured in tests/world/
test_actuators.py); the planner keeps its plans inside the limits so that the commands never are.
`available_torque` is the pure function; `MotorLimits` is the LeafSystem the world puts into its
actuation path (both impact modes).

Input ports:
    command    (7)   the torques asked for [N m], J1..J7
    arm_state  (14)  the arm's [q, v] (only v is used)
Output port:
    torque     (7)   the command clamped to what the motors give at the present speeds [N m]
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, Context, LeafSystem

from tabletennis.errors import ConfigError


def available_torque(v: np.ndarray, tau_max: np.ndarray, v_max: np.ndarray,
                     stall_ratio: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi): the torque range [N m] each joint can get at joint speeds v [rad/s] (module
    docstring); arrays of shape (..., 7) broadcast against tau_max and v_max (7,). stall_ratio: the
    supply's stall torque over the effort limit."""
    k = stall_ratio
    r = np.asarray(v, dtype=float) / v_max
    return (-tau_max * np.clip(k * (1.0 + r), -1.0, 1.0),
            tau_max * np.clip(k * (1.0 - r), -1.0, 1.0))


class MotorLimits(LeafSystem):
    """Clamps the arm's torque command to the motors' torque-speed envelope (module docstring)."""

    def __init__(self, tau_max: np.ndarray, v_max: np.ndarray, stall_ratio: float = 1.0):
        super().__init__()
        self.stall_ratio = float(stall_ratio)
        self.tau_max = np.asarray(tau_max, dtype=float).copy()
        self.v_max = np.asarray(v_max, dtype=float).copy()
        n = self.tau_max.size
        if self.v_max.shape != (n,) or not (np.all(self.tau_max > 0) and np.all(self.v_max > 0)):
            raise ConfigError(f"MotorLimits needs positive effort and speed limits of one size, got "
                              f"{self.tau_max!r} and {self.v_max!r}")
        self._k_over_v = self.stall_ratio / self.v_max   # the hot path's constants (`_calc`)
        self._command = self.DeclareVectorInputPort("command", n)
        self._state = self.DeclareVectorInputPort("arm_state", 2 * n)
        self.DeclareVectorOutputPort("torque", n, self._calc)

    def _calc(self, context: Context, out: BasicVector) -> None:
        # available_torque's envelope, inlined (evaluated every plant step: np.clip costs more
        # than the arithmetic on 7 numbers).
        n = self.tau_max.size
        u = self._command.Eval(context)
        r = self._state.Eval(context)[n:] * self._k_over_v
        k, tau = self.stall_ratio, self.tau_max
        lo = -tau * np.minimum(np.maximum(k + r, -1.0), 1.0)
        hi = tau * np.minimum(np.maximum(k - r, -1.0), 1.0)
        out.SetFromVector(np.minimum(np.maximum(u, lo), hi))
