"""Dynamical-system motor primitives for striking (thesis Section 3.2.3), as pure numpy functions, and
the thin stateful `Dmp` wrapper. One canonical system drives D transformed systems, one per joint; a
primitive is learned from one demonstration and run towards a goal (g_f, g-dot_f) that may change while
it runs. The pieces, each in its own module of tabletennis.primitives:

    config.py        Formulation (IJSPEERT, KOBER, MUELLING), Regression, AmplitudeScaling, DmpConfig
    canonical.py     the canonical system (Eq. 3.5) and the forcing term's basis (Eq. 3.7)
    primitive.py     DmpPrimitive (a learned primitive), stack_primitives, the shared input checks
    formulations.py  the three transformed systems (Eqs. 3.6, 3.8), eta, the moving targets
    integration.py   DmpState, initial_state, change_goal, dmp_step, rollout (exact phase + RK4)
    learning.py      imitation learning (Algorithm 4): reference forcing, fit_weights, learn_primitive

The moving target of the thesis's form is the fifth-order polynomial of tabletennis.quintic. Every
public name of those modules is importable from here as well.

Array shapes: D joints, N basis functions, K samples in time. Positions in rad, velocities rad/s,
accelerations rad/s^2, times s.
"""

from __future__ import annotations

import numpy as np

from tabletennis.primitives.canonical import (basis_activations, basis_centers, basis_widths,
                                              canonical_step, forcing_term, phase_at_time,
                                              time_of_phase)
from tabletennis.primitives.config import AmplitudeScaling, DmpConfig, Formulation, Regression
from tabletennis.primitives.formulations import (amplitude_scaling, line_coefficients,
                                                 target_coefficients, transformed_acceleration)
from tabletennis.primitives.integration import (N_STATE_FIXED, DmpState, Rollout, change_goal,
                                                dmp_step, initial_state, rollout, state_from_vector,
                                                state_size, state_to_vector, steps_ahead,
                                                virtual_time)
from tabletennis.primitives.learning import fit_weights, learn_primitive, reference_forcing
from tabletennis.primitives.primitive import DmpPrimitive, stack_primitives

__all__ = [
    "AmplitudeScaling", "Dmp", "DmpConfig", "DmpPrimitive", "DmpState", "Formulation",
    "N_STATE_FIXED", "Regression", "Rollout", "amplitude_scaling", "basis_activations",
    "basis_centers", "basis_widths", "canonical_step", "change_goal", "dmp_step", "fit_weights",
    "forcing_term", "initial_state", "learn_primitive", "line_coefficients", "phase_at_time",
    "reference_forcing", "rollout", "stack_primitives", "state_from_vector", "state_size",
    "state_to_vector", "steps_ahead", "target_coefficients", "time_of_phase", "transformed_acceleration",
    "virtual_time",
]


class Dmp:
    """A primitive and its running state, for scripts and tests (the DmpSource keeps the state in its
    Context instead). All the maths is in the modules listed in this module's docstring.

        dmp = Dmp(primitive); dmp.reset(goal_position=q_hit, goal_velocity=qd_hit)
        while ...: dmp.set_goal(duration=new_T_f); q, qd, qdd = dmp.step()
    """

    def __init__(self, primitive: DmpPrimitive):
        self.primitive = primitive
        self.state = initial_state(primitive)

    def reset(self, **kwargs) -> None:
        """Back to z = 1; keyword arguments as `initial_state`."""
        self.state = initial_state(self.primitive, **kwargs)

    def set_goal(self, *, goal_position=None, goal_velocity=None, duration=None) -> None:
        self.state = change_goal(self.primitive, self.state, goal_position=goal_position,
                                 goal_velocity=goal_velocity, duration=duration)

    def step(self, dt: float | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Advances by dt (default config.time_step); returns position, velocity, acceleration (D,)."""
        self.state = dmp_step(self.primitive, self.state,
                              self.primitive.config.time_step if dt is None else dt)
        return self.state.position, self.state.velocity, self.state.acceleration

    @property
    def time(self) -> float:
        return virtual_time(self.primitive, self.state)

    def rollout(self, *, t_end: float | None = None, dt: float | None = None) -> Rollout:
        """Runs from the current state (the state is not advanced)."""
        return rollout(self.primitive, self.state, t_end=t_end, dt=dt)
