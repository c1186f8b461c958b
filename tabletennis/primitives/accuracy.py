"""Accuracy of primitives at the hitting time under goal changes (thesis Table 3.2, Figs. 3.4 / 3.5).

Used by the tests and by benchmarks/dmp_accuracy.py, so both measure the same thing.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from tabletennis.primitives.integration import change_goal, initial_state, rollout
from tabletennis.primitives.primitive import DmpPrimitive


@dataclass(frozen=True)
class PerturbationSetup:
    """One row of Table 3.2: goal shifts drawn uniformly per joint, and the thesis's resulting errors
    at T_f (means and standard deviations over all joints and trials)."""

    name: str
    position_range: tuple[float, float]     # rad, shift of g_f
    velocity_range: tuple[float, float]     # rad/s, shift of g-dot_f
    thesis_pos_err: float                   # rad
    thesis_pos_std: float
    thesis_vel_err: float                   # rad/s
    thesis_vel_std: float


# Thesis Table 3.2, "simulation analysis (5 configurations)", modified hitting primitives.
TABLE_3_2: tuple[PerturbationSetup, ...] = (
    PerturbationSetup("pos[-2,2]", (-2.0, 2.0), (0.0, 0.0), 0.0054, 0.0056, 0.1695, 0.2323),
    PerturbationSetup("pos[-1,1]", (-1.0, 1.0), (0.0, 0.0), 0.0035, 0.0030, 0.0929, 0.1083),
    PerturbationSetup("vel[-2,2]", (0.0, 0.0), (-2.0, 2.0), 0.0031, 0.0024, 0.0597, 0.0701),
    PerturbationSetup("vel[-1,1]", (0.0, 0.0), (-1.0, 1.0), 0.0028, 0.0024, 0.0566, 0.0706),
    PerturbationSetup("pos[-1,1]+vel[-2,2]", (-1.0, 1.0), (-2.0, 2.0), 0.0036, 0.0031, 0.0950, 0.0944),
)


@dataclass(frozen=True, eq=False)
class FinalErrors:
    """|y(T_f) - g_f|, |y-dot(T_f) - g-dot_f| and max_t |y-ddot| per joint, each (D,)."""

    position: np.ndarray
    velocity: np.ndarray
    peak_acceleration: np.ndarray


def final_errors(primitive: DmpPrimitive, goal_position: np.ndarray, goal_velocity: np.ndarray, *,
                 change_at: float = 0.0, dt: float | None = None) -> FinalErrors:
    """Runs `primitive` from its demonstration's start towards its demonstrated goal and switches to
    (goal_position, goal_velocity) (D,) `change_at` seconds after the start (0: before it starts);
    returns the errors at T_f."""
    state = initial_state(primitive)
    peak = np.zeros(primitive.n_dofs)
    if change_at > 0.0:
        first = rollout(primitive, state, t_end=change_at, dt=dt)
        peak = np.abs(first.acceleration).max(axis=0)
        state = state.replace(phase=float(first.phase[-1]), position=first.position[-1],
                              velocity=first.velocity[-1], acceleration=first.acceleration[-1])
    state = change_goal(primitive, state, goal_position=goal_position, goal_velocity=goal_velocity)
    rest = rollout(primitive, state, t_end=primitive.duration - change_at, dt=dt)
    peak = np.maximum(peak, np.abs(rest.acceleration).max(axis=0))
    return FinalErrors(position=np.abs(rest.position[-1] - goal_position),
                       velocity=np.abs(rest.velocity[-1] - goal_velocity), peak_acceleration=peak)


@dataclass(frozen=True)
class PerturbationResult:
    setup: PerturbationSetup
    n_rollouts: int
    pos_err: float          # rad, mean over joints and trials at T_f
    pos_std: float
    vel_err: float          # rad/s
    vel_std: float


def perturbation_errors(primitives: Sequence[DmpPrimitive], setup: PerturbationSetup, *,
                        n_trials: int, seed: int, dt: float | None = None) -> PerturbationResult:
    """Table 3.2's experiment: `n_trials` rollouts (cycling through `primitives`), each with per-joint
    goal shifts drawn uniformly from the setup's ranges by a generator seeded with `seed`."""
    rng = np.random.default_rng(seed)
    pos, vel = [], []
    for k in range(n_trials):
        p = primitives[k % len(primitives)]
        dg = rng.uniform(*setup.position_range, p.n_dofs)
        dgd = rng.uniform(*setup.velocity_range, p.n_dofs)
        e = final_errors(p, p.goal_position + dg, p.goal_velocity + dgd, dt=dt)
        pos.append(e.position)
        vel.append(e.velocity)
    pos, vel = np.concatenate(pos), np.concatenate(vel)
    return PerturbationResult(setup=setup, n_rollouts=n_trials, pos_err=float(pos.mean()),
                              pos_std=float(pos.std()), vel_err=float(vel.mean()),
                              vel_std=float(vel.std()))
