"""DmpSource: a LeafSystem that plays a hitting primitive, or a mixture of them, as desired joint states.

A thin adapter around tabletennis.primitives.integration: the running DMP state (phase z, y, y-dot,
y-ddot, the start y_0, the goal g_f, g-dot_f and duration tau it is running with, the moving target's
polynomial) lives in the Context as discrete state and is advanced by a periodic discrete update every
`config.time_step` seconds (1 kHz by default); a running movement's steps are rolled out 64 at a time
(integration.steps_ahead, the same maps: ~5 us a step against ~0.25 ms for one step alone) and handed
out one an update, and rolled out again from the present state after a change of goal or duration.
Discrete rather than continuous state because
(1) the primitive is integrated by the same exact-phase RK4 step as the offline rollouts, so the
system and `rollout` give the same numbers; (2) a goal or duration change re-plans the moving
target, a jump in the polynomial's coefficients that is a discrete event, not an ODE; (3) the
inverse-dynamics controller downstream samples the reference at a fixed rate like a robot's servo loop.

Timing: the update that sees `start` go sets z = 1 at that time t_s; the update at t_s + k dt sets the
state to the DMP at k dt, and the outputs hold it until the next update (sample and hold, so right
after Simulator.AdvanceTo(t_s + k dt), before that update has run, they still show (k - 1) dt).

A mixture (the MoMP, thesis Eq. 3.1) of L primitives of D joints runs as one stacked primitive of L*D
joints on one canonical system (or, with `combine=True`, as the one primitive of D joints that moves
exactly as their weighted average, momp.combine_primitives: its cost does not grow with L; the
weights are then latched at the movement's start only, since that primitive cannot follow a change of
weights while the primitives run); the outputs are the mixture-weighted averages of the L primitives'
positions, velocities and accelerations. The weights, like every input, are latched into the state at
each update of a running movement and at its start (while the source holds its start every primitive
holds the same posture, so the weights do not matter and are not read), so no output depends directly
on an input (no algebraic loops).

Input ports (all optional; unconnected ones take the default in brackets):
    goal_position      (D,)  g_f, rad [each primitive's demonstrated goal]
    goal_velocity      (D,)  g-dot_f, rad/s [demonstrated]
    duration           (1,)  T_f from the start, s [the (mean) demonstrated duration]
    start              (1,)  >= 0.5 starts the movement; it then runs on (latched). Until then the source
                             holds start_position at rest [starts at the first update]
    reset              (1,)  >= 0.5 ends a running movement: the source goes back to holding
                             start_position at rest, and a later `start` starts afresh from z = 1
                             (how one source plays one stroke per ball) [never]
    start_position     (D,)  the joint positions to start from, rad [the demonstrations' mean start]
    mixture_weights    (L,)  non-negative weights gamma_i of the L primitives, normalised here [equal]
Goal, goal velocity and duration may change at any time, before or during the movement (they are
read when it starts and at every update while it runs). While the source holds its start, an update
whose start posture is the one it holds changes nothing (and costs little: a player's source waits
most of the time).

Output ports:
    desired_position      (D,)   rad
    desired_velocity      (D,)   rad/s
    desired_acceleration  (D,)   rad/s^2
    desired_state         (2D,)  [position; velocity], for InverseDynamicsController's desired_state
    phase                 (1,)   z in (0, 1]; 1 until started
    started               (1,)   1 once started, else 0
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
from pydrake.systems.framework import BasicVector, Context, DiscreteValues, LeafSystem

from tabletennis.errors import DmpError
from tabletennis.primitives.integration import (
    N_STATE_FIXED, DmpState, change_goal, initial_state, state_from_vector, state_to_vector,
    steps_ahead)
from tabletennis.primitives.momp import combine_primitives
from tabletennis.primitives.primitive import DmpPrimitive, stack_primitives

_AHEAD = 64   # steps of a running movement rolled out at once (`DmpSource._next`)


class DmpSource(LeafSystem):
    """Plays L >= 1 primitives of D joints (see the module docstring for ports and state)."""

    def __init__(self, primitives: DmpPrimitive | Sequence[DmpPrimitive], *,
                 time_step: float | None = None, combine: bool = False):
        super().__init__()
        primitives = [primitives] if isinstance(primitives, DmpPrimitive) else list(primitives)
        self._stacked = stack_primitives(primitives)           # immutable model, not state
        self._primitives = tuple(primitives)
        self._L = len(primitives)
        self._D = primitives[0].n_dofs
        self._combine = bool(combine)
        self._n = self._D if self._combine else self._L * self._D   # joints the state runs
        self._combined = (None, None)   # the last combined primitive and its key (see _model)
        self._ahead = None   # (model, the states rolled out ahead, the last handed out; `_next`)
        self._dt = float(self._stacked.config.time_step if time_step is None else time_step)
        if not (np.isfinite(self._dt) and self._dt > 0.0):
            raise DmpError(f"time_step must be a positive number of seconds, got {time_step!r}")
        D, L = self._D, self._L
        self._default_start = self._stacked.start_position.reshape(L, D).mean(axis=0)

        goal, goal_velocity = self._stacked.goal_position, self._stacked.goal_velocity
        if self._combine:   # the combined state runs D joints: the demonstrations' mean goal
            goal, goal_velocity = goal.reshape(L, D).mean(axis=0), goal_velocity.reshape(L, D).mean(0)
        waiting = self._waiting_state(self._default_start, goal, goal_velocity,
                                      self._stacked.duration)
        self._dmp_index = self.DeclareDiscreteState(state_to_vector(waiting))
        # [started (0 / 1), start time (s), normalised mixture weights (L)]
        self._mode_index = self.DeclareDiscreteState(
            np.concatenate([[0.0, 0.0], np.full(L, 1.0 / L)]))
        self.DeclarePeriodicDiscreteUpdateEvent(period_sec=self._dt, offset_sec=0.0,
                                                update=self._update)

        self._goal_position = self.DeclareVectorInputPort("goal_position", D)
        self._goal_velocity = self.DeclareVectorInputPort("goal_velocity", D)
        self._duration = self.DeclareVectorInputPort("duration", 1)
        self._start = self.DeclareVectorInputPort("start", 1)
        self._reset = self.DeclareVectorInputPort("reset", 1)
        self._start_position = self.DeclareVectorInputPort("start_position", D)
        self._mixture_weights = self.DeclareVectorInputPort("mixture_weights", L)

        state_only = {self.xd_ticket()}
        self.DeclareVectorOutputPort("desired_position", D, self._calc_position,
                                     prerequisites_of_calc=state_only)
        self.DeclareVectorOutputPort("desired_velocity", D, self._calc_velocity,
                                     prerequisites_of_calc=state_only)
        self.DeclareVectorOutputPort("desired_acceleration", D, self._calc_acceleration,
                                     prerequisites_of_calc=state_only)
        self.DeclareVectorOutputPort("desired_state", 2 * D, self._calc_state,
                                     prerequisites_of_calc=state_only)
        self.DeclareVectorOutputPort("phase", 1, self._calc_phase, prerequisites_of_calc=state_only)
        self.DeclareVectorOutputPort("started", 1, self._calc_started, prerequisites_of_calc=state_only)

    @property
    def primitive(self) -> DmpPrimitive:
        """The stacked primitive (L*D joints) this system runs."""
        return self._stacked

    @property
    def time_step(self) -> float:
        return self._dt

    def dmp_state(self, context: Context) -> DmpState:
        """The stacked DmpState held in `context` (for tests and logging)."""
        return state_from_vector(context.get_discrete_state(self._dmp_index).get_value(), self._n)

    # Update -------------------------------------------------------------------------------------

    def _tile(self, v: np.ndarray) -> np.ndarray:
        return np.asarray(v, dtype=float) if self._combine else np.tile(v, self._L)

    def _model(self, weights: np.ndarray, start, goal_position) -> DmpPrimitive:
        """The primitive the state runs: the stacked one, or (combine) the primitives combined for
        these weights, start and goal (momp.combine_primitives; the last one is kept, a cache of a
        pure function)."""
        if not self._combine:
            return self._stacked
        key = (weights.tobytes(), np.asarray(start).tobytes(), np.asarray(goal_position).tobytes())
        if self._combined[1] != key:
            self._combined = (combine_primitives(self._primitives, weights, start, goal_position),
                              key)
        return self._combined[0]

    def _start_state(self, start, goal_position, goal_velocity, duration,
                     weights: np.ndarray | None = None) -> DmpState:
        """z = 1 at `start` (D,), at rest, with the given goal (as the state holds it) and duration."""
        rest = np.zeros(self._n)
        weights = np.full(self._L, 1.0 / self._L) if weights is None else weights
        model = self._model(weights, self._tile(start), goal_position)
        return initial_state(model, start_position=self._tile(start), start_velocity=rest,
                             start_acceleration=rest, goal_position=goal_position,
                             goal_velocity=goal_velocity, duration=duration)

    def _waiting_state(self, start, goal_position, goal_velocity, duration) -> DmpState:
        """Holding `start` at rest: the start state with zero acceleration."""
        state = self._start_state(start, goal_position, goal_velocity, duration)
        return state.replace(acceleration=np.zeros_like(state.acceleration))

    def _read_goal(self, context: Context, state: DmpState):
        gp = (self._tile(self._goal_position.Eval(context)) if self._goal_position.HasValue(context)
              else state.goal_position)
        gv = (self._tile(self._goal_velocity.Eval(context)) if self._goal_velocity.HasValue(context)
              else state.goal_velocity)
        tau = (float(self._duration.Eval(context)[0]) if self._duration.HasValue(context)
               else state.duration)
        return gp, gv, tau

    def _read_weights(self, context: Context, current: np.ndarray) -> np.ndarray:
        if not self._mixture_weights.HasValue(context):
            return current
        w = np.asarray(self._mixture_weights.Eval(context), dtype=float)
        if not np.all(np.isfinite(w)) or np.any(w < 0.0) or w.sum() <= 0.0:
            raise DmpError(f"DmpSource mixture_weights must be finite, non-negative and not all zero, "
                           f"got {w}")
        return w / w.sum()

    def _update(self, context: Context, discrete_state: DiscreteValues) -> None:
        mode = context.get_discrete_state(self._mode_index).get_value().copy()
        started = mode[0] > 0.5
        x = context.get_discrete_state(self._dmp_index).get_value()
        if started and self._reset.HasValue(context) and self._reset.Eval(context)[0] >= 0.5:
            started, mode[0] = False, 0.0
            x = x.copy()
            x[0] = 2.0   # no waiting state matches: rebuilt below
        if not started:
            start = (np.asarray(self._start_position.Eval(context), dtype=float)
                     if self._start_position.HasValue(context) else self._default_start)
            go = (not self._start.HasValue(context)) or self._start.Eval(context)[0] >= 0.5
            if not go and self._holds(x, start):
                if mode[0] != self._mode_value(context)[0]:
                    discrete_state.get_mutable_vector(self._mode_index).SetFromVector(mode)
                return   # holding the same start: nothing to recompute
            state = state_from_vector(x, self._n)
            goal_position, goal_velocity, duration = self._read_goal(context, state)
            if go:
                mode[2:] = self._read_weights(context, mode[2:])
                # z = 1 at this update, so the output at start time + k dt is the DMP at k dt.
                state = self._start_state(start, goal_position, goal_velocity, duration, mode[2:])
                mode[0], mode[1] = 1.0, context.get_time()
            else:
                state = self._waiting_state(start, goal_position, goal_velocity, duration)
        else:
            state = state_from_vector(x, self._n)
            goal_position, goal_velocity, duration = self._read_goal(context, state)
            if not self._combine:
                mode[2:] = self._read_weights(context, mode[2:])
            model = self._model(mode[2:], state.start_position, goal_position)
            if (duration != state.duration or not np.array_equal(goal_position, state.goal_position)
                    or not np.array_equal(goal_velocity, state.goal_velocity)):
                state = change_goal(model, state, goal_position=goal_position,
                                    goal_velocity=goal_velocity, duration=duration)
                x = state_to_vector(state)
            discrete_state.get_mutable_vector(self._dmp_index).SetFromVector(self._next(model, x,
                                                                                        state))
            discrete_state.get_mutable_vector(self._mode_index).SetFromVector(mode)
            return
        discrete_state.get_mutable_vector(self._dmp_index).SetFromVector(state_to_vector(state))
        discrete_state.get_mutable_vector(self._mode_index).SetFromVector(mode)

    def _next(self, model: DmpPrimitive, x: np.ndarray, state: DmpState) -> np.ndarray:
        """The state vector one step after x (the running `state`, goal and duration as it holds
        them): from the steps rolled out ahead when x is the last one handed out of them for this
        model, else from a new roll-out of `_AHEAD` steps from x (integration.steps_ahead; one step
        alone costs ~0.25 ms of numpy, 64 at once ~5 us a step). The steps ahead depend only on x
        and the model: a change of goal or duration changes x, a reset or a start restarts."""
        ahead = self._ahead
        if (ahead is not None and ahead[0] is model and ahead[2] + 1 < len(ahead[1])
                and np.array_equal(x, ahead[1][ahead[2]])):
            k = ahead[2] + 1
        else:
            ahead, k = (model, np.vstack([x, steps_ahead(model, state, self._dt, _AHEAD)]), 0), 1
        self._ahead = (model, ahead[1], k)
        return ahead[1][k]

    def _mode_value(self, context: Context) -> np.ndarray:
        return context.get_discrete_state(self._mode_index).get_value()

    def _holds(self, x: np.ndarray, start) -> bool:
        """Whether the state vector x is a waiting state holding `start` (D,) already (the goal and
        duration it was built with do not matter before the start: every primitive holds the start
        at rest; they are read when the movement starts)."""
        n = self._n
        held = x[N_STATE_FIXED + 3 * n:N_STATE_FIXED + 4 * n]   # y_0, see state_to_vector
        return x[0] == 1.0 and np.array_equal(held, self._tile(start))

    # Outputs ------------------------------------------------------------------------------------

    def _mix(self, context: Context, block: int) -> np.ndarray:
        """Mixture average of one (L*D,) block of the stacked state: 0 position, 1 velocity, 2 accel."""
        x = context.get_discrete_state(self._dmp_index).get_value()
        n = self._n
        start = N_STATE_FIXED + block * n     # see dmp.state_to_vector's layout
        if self._combine:
            return x[start:start + n]
        values = x[start:start + n].reshape(self._L, self._D)
        weights = context.get_discrete_state(self._mode_index).get_value()[2:]
        return weights @ values

    def _calc_position(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(self._mix(context, 0))

    def _calc_velocity(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(self._mix(context, 1))

    def _calc_acceleration(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(self._mix(context, 2))

    def _calc_state(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(np.concatenate([self._mix(context, 0), self._mix(context, 1)]))

    def _calc_phase(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector([context.get_discrete_state(self._dmp_index).get_value()[0]])

    def _calc_started(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector([context.get_discrete_state(self._mode_index).get_value()[0]])
