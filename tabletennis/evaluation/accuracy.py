"""Accuracy of primitives at the hitting time under goal changes (thesis Table 3.2, Figs. 3.4 / 3.5).

Two errors at T_f. The *desired* one is the DMP's own output against the goal (`final_errors`,
`perturbation_errors`): what the thesis's Table 3.2 reports ("the mean errors in the desired position
and velocity"), with no robot in it. The *executed* one is what the arm does with that output
(`StrokeExecutor`): the stroke played as the reference of the inverse-dynamics controller in the
world (the WAM with its motors' torque-speed envelope), the joints' state at T_f against the goal.

Used by the tests and by benchmarks/dmp_accuracy.py, so both measure the same thing.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterator, Sequence

import numpy as np
from pydrake.systems.primitives import LogVectorOutput
from pydrake.trajectories import PiecewisePolynomial

from tabletennis.control.controller import ControllerConfig, add_arm_controller, track_trajectory
from tabletennis.planning.limits import Feasibility, FeasibilityConfig
from tabletennis.primitives.integration import change_goal, initial_state, rollout
from tabletennis.primitives.primitive import DmpPrimitive
from tabletennis.world.actuators import available_torque
from tabletennis.world.config import WorldConfig
from tabletennis.world.world import World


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


@dataclass(frozen=True, eq=False)
class Stroke:
    """A sampled joint trajectory from t = 0: t (K,) s; position, velocity, acceleration (K, D)."""

    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray


def goal_change_rollout(primitive: DmpPrimitive, goal_position: np.ndarray,
                        goal_velocity: np.ndarray, *, change_at: float = 0.0,
                        dt: float | None = None) -> Stroke:
    """Runs `primitive` from its demonstration's start towards its demonstrated goal and switches to
    (goal_position, goal_velocity) (D,) `change_at` seconds after the start (0: before it starts);
    returns the whole run to T_f (at the change, the sample after it)."""
    state = initial_state(primitive)
    parts = []
    if change_at > 0.0:
        first = rollout(primitive, state, t_end=change_at, dt=dt)
        parts.append((first.t[:-1], first.position[:-1], first.velocity[:-1],
                      first.acceleration[:-1]))
        state = state.replace(phase=float(first.phase[-1]), position=first.position[-1],
                              velocity=first.velocity[-1], acceleration=first.acceleration[-1])
    state = change_goal(primitive, state, goal_position=goal_position, goal_velocity=goal_velocity)
    rest = rollout(primitive, state, t_end=primitive.duration - change_at, dt=dt)
    parts.append((rest.t + change_at, rest.position, rest.velocity, rest.acceleration))
    t, q, qd, qdd = (np.concatenate(x) for x in zip(*parts))
    return Stroke(t=t, position=q, velocity=qd, acceleration=qdd)


def final_errors(primitive: DmpPrimitive, goal_position: np.ndarray, goal_velocity: np.ndarray, *,
                 change_at: float = 0.0, dt: float | None = None) -> FinalErrors:
    """The errors at T_f of the run `goal_change_rollout` samples (same arguments), and the peak
    |acceleration| over it (both sides of the goal change included)."""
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


def perturbation_trials(primitives: Sequence[DmpPrimitive], setup: PerturbationSetup, *,
                        n_trials: int, seed: int
                        ) -> Iterator[tuple[DmpPrimitive, np.ndarray, np.ndarray]]:
    """Table 3.2's trials: (primitive, goal_position, goal_velocity) for `n_trials` rollouts (cycling
    through `primitives`), each with per-joint goal shifts drawn uniformly from the setup's ranges by
    a generator seeded with `seed` (the first k trials are the same whatever n_trials is)."""
    rng = np.random.default_rng(seed)
    for k in range(n_trials):
        p = primitives[k % len(primitives)]
        dg = rng.uniform(*setup.position_range, p.n_dofs)
        dgd = rng.uniform(*setup.velocity_range, p.n_dofs)
        yield p, p.goal_position + dg, p.goal_velocity + dgd


def perturbation_errors(primitives: Sequence[DmpPrimitive], setup: PerturbationSetup, *,
                        n_trials: int, seed: int, dt: float | None = None) -> PerturbationResult:
    """Table 3.2's experiment: the desired errors at T_f over `perturbation_trials`."""
    pos, vel = [], []
    for p, g, gd in perturbation_trials(primitives, setup, n_trials=n_trials, seed=seed):
        e = final_errors(p, g, gd, dt=dt)
        pos.append(e.position)
        vel.append(e.velocity)
    pos, vel = np.concatenate(pos), np.concatenate(vel)
    return PerturbationResult(setup=setup, n_rollouts=n_trials, pos_err=float(pos.mean()),
                              pos_std=float(pos.std()), vel_err=float(vel.mean()),
                              vel_std=float(vel.std()))


# Executed on the arm ------------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class ExecutedErrors:
    """One stroke played through the world. position, velocity: |q(T_f) - g_f|, |q-dot(T_f) -
    g-dot_f| per joint (7,) [rad, rad/s]; saturation: the share of the stroke each joint's motor gave
    all the torque it could at its speed (7,); infeasible: why the stroke as planned is not one the
    arm can run (planning/limits.py: positions, speeds, torques), '' if it is."""

    position: np.ndarray
    velocity: np.ndarray
    saturation: np.ndarray
    infeasible: str


class _Samples:
    """A sampled stroke as the `t0, t1, at(t)` trajectory planning/limits.py checks."""

    def __init__(self, stroke: Stroke):
        self._s = stroke
        self.t0, self.t1 = float(stroke.t[0]), float(stroke.t[-1])

    def at(self, t: float):
        s = self._s
        return tuple(np.array([np.interp(t, s.t, x[:, j]) for j in range(x.shape[1])])
                     for x in (s.position, s.velocity, s.acceleration))


class StrokeExecutor:
    """Plays 7-joint strokes through the world and the inverse-dynamics controller (one world, reset
    for each stroke; the ball parked): the stroke is the controller's reference (cubic Hermite
    through its samples), the arm starts at rest at its first sample."""

    def __init__(self, world: WorldConfig | None = None, controller: ControllerConfig | None = None,
                 feasibility: FeasibilityConfig | None = None):
        self.world = w = World(world or WorldConfig())
        ctrl = add_arm_controller(w.builder, w, controller)
        self._source = track_trajectory(w.builder, ctrl, self._reference(
            Stroke(np.array([0.0, 1.0]), np.zeros((2, 7)), np.zeros((2, 7)), np.zeros((2, 7)))))
        self._arm = LogVectorOutput(w.arm_state_output, w.builder, publish_period=2e-3)
        self._tau = LogVectorOutput(w.motors.GetOutputPort("torque"), w.builder,
                                    publish_period=2e-3)
        w.finalize()
        self.feasibility = Feasibility(feasibility or FeasibilityConfig(), w.arm_limits,
                                       scene=w.config.scene)

    @staticmethod
    def _reference(stroke: Stroke) -> PiecewisePolynomial:
        return PiecewisePolynomial.CubicHermite(stroke.t, stroke.position.T, stroke.velocity.T)

    def execute(self, stroke: Stroke, goal_position: np.ndarray,
                goal_velocity: np.ndarray) -> ExecutedErrors:
        """Runs `stroke` (starting at rest, t from 0) to its last sample; errors against the goal."""
        w = self.world
        self._source.UpdateTrajectory(self._reference(stroke))
        w.reset(stroke.position[0], np.zeros(7))
        ctx = w.simulator.get_mutable_context()
        for log in (self._arm, self._tau):
            log.FindMutableLog(ctx).Clear()
        w.advance_to(float(stroke.t[-1]))
        q = w.plant.GetPositions(w.plant_context, w.handles.wam)
        v = w.plant.GetVelocities(w.plant_context, w.handles.wam)
        x, tau = self._arm.FindLog(ctx).data(), self._tau.FindLog(ctx).data()
        lim = w.arm_limits
        lo, hi = available_torque(x[7:].T, lim.tau_max, lim.v_max)
        at_limit = (tau.T >= hi - 1e-6) | (tau.T <= lo + 1e-6)
        return ExecutedErrors(position=np.abs(q - goal_position),
                              velocity=np.abs(v - goal_velocity),
                              saturation=at_limit.mean(axis=0),
                              infeasible=self.feasibility.check(_Samples(stroke)))
