"""Running a primitive: its state (`DmpState`, and as a flat vector for the DmpSource's Context), the
start (`initial_state`), goal and duration changes mid-motion (`change_goal`), one step (`dmp_step`)
and a sampled run (`rollout`). Pure numpy; the equations are those of primitives/canonical.py and
primitives/formulations.py.

Changing the goal or the duration mid-motion. The phase z is a state, so a new tau only changes how fast
z decays from now on (the thesis's reason for integrating Eq. 3.5 rather than using exp(-alpha_z t/tau)).
The virtual time t = -tau ln(z)/alpha_z then means "the time on the new time scale"; the target reaches
g_f when z reaches exp(-alpha_z), i.e. after the remaining tau (1 - t_old / tau_old). For MUELLING we
re-plan the polynomial from the target's current position, velocity and acceleration to the new
(g_f, g-dot_f, 0) over the remaining time, so g stays twice differentiable and the tracking error
e = y - g, which obeys tau^2 e'' = -alpha_y (beta_y e + tau e') + eta f(z) whatever g is, is not kicked.
(Recomputing the polynomial from (y_0, y-dot_0, y-ddot_0) instead would make g jump.) KOBER's and
IJSPEERT's targets are functions of the current goal parameters, as they are written, so their targets
jump when the goal changes. The same equation for e explains MUELLING's accuracy: with the goal set
before the start, e(t) is eta times the demonstration's e, so the error at T_f is eta times the
reproduction error there, whatever g_f and g-dot_f are. KOBER's e starts at y_0 - g_f + tau g-dot_f and
its gated spring has T_f to pull that back; a late change leaves it little time.

Integration: dmp_step advances the phase by the exact flow of Eq. 3.5 over the step (tau is constant
within a step) and (y, y-dot) by classic fourth-order Runge-Kutta, with the target and the forcing term
evaluated at the exact phases of the stage times. The transformed systems are linear in (y, y-dot), so
each RK4 step is an affine map; `rollout` builds the maps of all its steps at once and only the 2 x 2
recursion runs step by step (the same numbers as repeated dmp_step).

Shapes: D joints, K samples in time; positions in rad, velocities rad/s, accelerations rad/s^2, times s.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from tabletennis.errors import DmpError
from tabletennis.primitives.canonical import forcing_term, time_of_phase
from tabletennis.primitives.config import Formulation
from tabletennis.primitives.formulations import (amplitude_scaling, line_coefficients,
                                                 target_coefficients, transformed_acceleration)
from tabletennis.primitives.primitive import DmpPrimitive, as_duration, as_vector
from tabletennis.quintic import evaluate, quintic_coefficients


@dataclass(frozen=True, eq=False)
class DmpState:
    """Everything that changes while a primitive runs (what the DmpSource keeps in its Context).

    phase: z; position / velocity / acceleration: y, y-dot, y-ddot (D,) (velocity in real time, so a new
    tau does not make it jump); start_position: y_0 (D,), for eta; goal_position / goal_velocity: g_f,
    g-dot_f (D,); duration: tau = T_f, s; target_coefficients: (6, D), the target polynomial in the local
    time u = t - target_start; target_start, target_end: the virtual times (s) it spans.
    """

    phase: float
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    start_position: np.ndarray
    goal_position: np.ndarray
    goal_velocity: np.ndarray
    duration: float
    target_coefficients: np.ndarray
    target_start: float
    target_end: float

    def replace(self, **changes) -> "DmpState":
        return dataclasses.replace(self, **changes)


N_STATE_FIXED = 4   # phase, duration, target_start, target_end


def state_size(n_dofs: int) -> int:
    """Length of `state_to_vector`'s output for D joints: 4 + 12 D."""
    return N_STATE_FIXED + 12 * n_dofs


def state_to_vector(state: DmpState) -> np.ndarray:
    """DmpState as a flat vector (4 + 12 D,): [z, tau, target_start, target_end, y, y', y'', y_0, g_f,
    g-dot_f, target_coefficients (row-major)]."""
    return np.concatenate([
        [state.phase, state.duration, state.target_start, state.target_end],
        state.position, state.velocity, state.acceleration, state.start_position,
        state.goal_position, state.goal_velocity, state.target_coefficients.ravel()])


def state_from_vector(x: np.ndarray, n_dofs: int) -> DmpState:
    """Inverse of `state_to_vector`."""
    x = np.asarray(x, dtype=float)
    if x.shape != (state_size(n_dofs),):
        raise DmpError(f"a DMP state vector for {n_dofs} joints has shape ({state_size(n_dofs)},), "
                       f"got {x.shape}")
    D = n_dofs
    blocks = [x[N_STATE_FIXED + k * D:N_STATE_FIXED + (k + 1) * D].copy() for k in range(6)]
    return DmpState(phase=float(x[0]), duration=float(x[1]), target_start=float(x[2]),
                    target_end=float(x[3]), position=blocks[0], velocity=blocks[1],
                    acceleration=blocks[2], start_position=blocks[3], goal_position=blocks[4],
                    goal_velocity=blocks[5],
                    target_coefficients=x[N_STATE_FIXED + 6 * D:].reshape(6, D).copy())


def virtual_time(primitive: DmpPrimitive, state: DmpState) -> float:
    """-tau ln(z) / alpha_z: the time since the start on the current time scale, s."""
    return float(time_of_phase(state.phase, state.duration, primitive.config.alpha_z))


def _target_at(state: DmpState, t: np.ndarray):
    """The target's position, velocity, acceleration (K, D) at the virtual times t (K,) (s): its
    polynomial in u = t - target_start over [0, target_end - target_start], continued past the end
    with the end's acceleration held (tabletennis.quintic's rule). The targets end with zero
    acceleration, so they move on as a line; the virtual time never precedes target_start."""
    return evaluate(state.target_coefficients, np.asarray(t) - state.target_start,
                    duration=state.target_end - state.target_start)


def _acceleration_at_state(primitive: DmpPrimitive, state: DmpState) -> np.ndarray:
    cfg = primitive.config
    t = virtual_time(primitive, state)
    g, gd, gdd = _target_at(state, np.array([t]))
    eta = amplitude_scaling(primitive, state.goal_position, state.start_position)
    f = forcing_term(np.array([state.phase]), primitive.weights, primitive.centers, primitive.widths)[0]
    return transformed_acceleration(primitive.formulation, state.phase, state.position, state.velocity,
                                    g[0], gd[0], gdd[0], eta * f, state.duration, cfg.alpha_y,
                                    cfg.beta_y)


def initial_state(primitive: DmpPrimitive, *, start_position=None, start_velocity=None,
                  start_acceleration=None, goal_position=None, goal_velocity=None,
                  duration=None) -> DmpState:
    """The state at z = 1. Unset arguments take the demonstration's values (all vectors (D,)).

    For MUELLING the target polynomial runs from (y_0, y-dot_0, y-ddot_0) to (g_f, g-dot_f, 0) over tau.
    """
    D = primitive.n_dofs
    pick = lambda name, v, default: as_vector(name, default if v is None else v, D)  # noqa: E731
    y0 = pick("start_position", start_position, primitive.start_position)
    yd0 = pick("start_velocity", start_velocity, primitive.start_velocity)
    ydd0 = pick("start_acceleration", start_acceleration, primitive.start_acceleration)
    gf = pick("goal_position", goal_position, primitive.goal_position)
    gdf = pick("goal_velocity", goal_velocity, primitive.goal_velocity)
    tau = as_duration("duration", primitive.duration if duration is None else duration)
    if primitive.formulation is Formulation.MUELLING:
        b = quintic_coefficients(duration=tau, p_i=y0, v_i=yd0, a_i=ydd0, p_f=gf, v_f=gdf, a_f=0.0)
    else:
        b = target_coefficients(primitive.formulation, gf, gdf, tau)
    state = DmpState(phase=1.0, position=y0, velocity=yd0, acceleration=np.zeros(D),
                     start_position=y0, goal_position=gf, goal_velocity=gdf, duration=tau,
                     target_coefficients=b, target_start=0.0, target_end=tau)
    return state.replace(acceleration=_acceleration_at_state(primitive, state))


# A goal change closer than this to the (new) hitting time switches the target to its held line.
_MIN_REPLAN_TIME = 1e-6   # s


def change_goal(primitive: DmpPrimitive, state: DmpState, *, goal_position=None, goal_velocity=None,
                duration=None) -> DmpState:
    """The state after the planner changes g_f, g-dot_f (D,) and / or tau (s) at the current phase.

    MUELLING re-plans its target from the target's current position, velocity and acceleration to
    (g_f, g-dot_f, 0) over the remaining time (module docstring); at or after T_f the target
    becomes the line through the new g_f with slope g-dot_f. KOBER / IJSPEERT recompute their targets.
    """
    D = primitive.n_dofs
    gf = state.goal_position if goal_position is None else as_vector("goal_position", goal_position, D)
    gdf = state.goal_velocity if goal_velocity is None else as_vector("goal_velocity", goal_velocity, D)
    tau = state.duration if duration is None else as_duration("duration", duration)
    if primitive.formulation is Formulation.MUELLING:
        t_old = virtual_time(primitive, state)
        g, gd, gdd = _target_at(state, np.array([t_old]))
        t_new = float(time_of_phase(state.phase, tau, primitive.config.alpha_z))
        remaining = tau - t_new
        if remaining > _MIN_REPLAN_TIME:
            b = quintic_coefficients(duration=remaining, p_i=g[0], v_i=gd[0], a_i=gdd[0], p_f=gf,
                                     v_f=gdf, a_f=0.0)
            start, end = t_new, tau
        else:
            b = line_coefficients(gf + gdf * (t_new - tau), gdf)
            start, end = t_new, t_new
    else:
        b, start, end = target_coefficients(primitive.formulation, gf, gdf, tau), 0.0, tau
    new = state.replace(goal_position=gf, goal_velocity=gdf, duration=tau, target_coefficients=b,
                        target_start=start, target_end=end)
    return new.replace(acceleration=_acceleration_at_state(primitive, new))


def _step_maps(primitive: DmpPrimitive, state: DmpState, h: np.ndarray):
    """RK4 steps of sizes h (n,) from `state` (its goal and tau held) as affine maps of x = (y, y-dot):
    x_{k+1} = M_k x_k + c_k, M: (n, 2, 2), c: (n, 2, D); also the phases (n + 1,) and, for the
    acceleration y-ddot = q_k - p1_k y - p2_k y-dot at the n + 1 sample times, p1, p2: (n + 1,) and
    q: (n + 1, D).

    The transformed systems are linear in (y, y-dot): y-ddot = -p1 y - p2 y-dot + q(t), with p1, p2
    shared by all joints and q the target, eta f and g-ddot terms. Everything that does not depend on
    (y, y-dot) (phases, targets, forcing) is evaluated at once for all steps, so only the 2x2 recursion
    is sequential. The maps are RK4's stage formulas applied to the affine right-hand side, with the
    target and forcing at the exact phases of the stage times (t_k, t_k + h/2, t_k + h).
    """
    cfg = primitive.config
    tau = state.duration
    n = h.shape[0]
    t_rel = np.concatenate([[0.0], np.cumsum(h)])                            # (n + 1,) sample times
    t_stage = np.concatenate([t_rel, t_rel[:-1] + 0.5 * h])                  # samples, then midpoints
    z = state.phase * np.exp(-cfg.alpha_z * t_stage / tau)
    g, gd, gdd = _target_at(state, virtual_time(primitive, state) + t_stage)
    eta = amplitude_scaling(primitive, state.goal_position, state.start_position)
    eta_f = eta * forcing_term(z, primitive.weights, primitive.centers, primitive.widths)
    gate = 1.0 - z if primitive.formulation is Formulation.KOBER else np.ones_like(z)
    # tau^2 y'' = gate alpha_y (beta_y (g - y) + tau (g' - y')) [+ tau^2 g''] + eta f  (see
    # transformed_acceleration; IJSPEERT's and KOBER's targets have g'' = 0, IJSPEERT's g' = 0)
    p1 = gate * cfg.alpha_y * cfg.beta_y / tau**2
    p2 = gate * cfg.alpha_y / tau
    q = p1[:, None] * g + p2[:, None] * gd + eta_f / tau**2
    if primitive.formulation is Formulation.MUELLING:
        q = q + gdd
    # Stage coefficients: s0 = t_k, sm = t_k + h/2, s1 = t_k + h.
    A0 = _rhs_matrix(p1[:n], p2[:n])
    Am = _rhs_matrix(p1[n + 1:], p2[n + 1:])
    A1 = _rhs_matrix(p1[1:n + 1], p2[1:n + 1])
    b0 = _rhs_offset(q[:n])
    bm = _rhs_offset(q[n + 1:])
    b1 = _rhs_offset(q[1:n + 1])
    I = np.broadcast_to(np.eye(2), (n, 2, 2))
    hh = h[:, None, None]
    # Linear part (x -> k_i), then the offset part (x = 0), of the four RK4 stages.
    K1 = A0
    K2 = Am @ (I + 0.5 * hh * K1)
    K3 = Am @ (I + 0.5 * hh * K2)
    K4 = A1 @ (I + hh * K3)
    M = I + hh / 6.0 * (K1 + 2.0 * K2 + 2.0 * K3 + K4)
    k1 = b0
    k2 = Am @ (0.5 * hh * k1) + bm
    k3 = Am @ (0.5 * hh * k2) + bm
    k4 = A1 @ (hh * k3) + b1
    c = hh / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return M, c, z[:n + 1], p1[:n + 1], p2[:n + 1], q[:n + 1]


def _rhs_matrix(p1: np.ndarray, p2: np.ndarray) -> np.ndarray:
    """d/dt (y, y') = [[0, 1], [-p1, -p2]] (y, y') + (0, q): the matrices (n, 2, 2)."""
    A = np.zeros((p1.shape[0], 2, 2))
    A[:, 0, 1] = 1.0
    A[:, 1, 0] = -p1
    A[:, 1, 1] = -p2
    return A


def _rhs_offset(q: np.ndarray) -> np.ndarray:
    """The offsets (n, 2, D): (0, q)."""
    b = np.zeros((q.shape[0], 2, q.shape[1]))
    b[:, 1] = q
    return b


def _run(primitive: DmpPrimitive, state: DmpState, h: np.ndarray):
    M, c, z, p1, p2, q = _step_maps(primitive, state, h)
    n = h.shape[0]
    X = np.empty((n + 1, 2, primitive.n_dofs))
    X[0, 0], X[0, 1] = state.position, state.velocity
    x = X[0]
    for k in range(n):
        x = M[k] @ x + c[k]
        X[k + 1] = x
    Y, Yd = X[:, 0], X[:, 1]
    Ydd = q - p1[:, None] * Y - p2[:, None] * Yd
    return z, Y, Yd, Ydd


def dmp_step(primitive: DmpPrimitive, state: DmpState, dt: float) -> DmpState:
    """The state `dt` seconds later: the phase by the exact flow of Eq. 3.5, (y, y-dot) by classic
    fourth-order Runge-Kutta with target and forcing term at the exact stage phases."""
    if not (math.isfinite(dt) and dt > 0.0):
        raise DmpError(f"dt must be a positive finite number of seconds, got {dt!r}")
    z, Y, Yd, Ydd = _run(primitive, state, np.array([float(dt)]))
    return state.replace(phase=float(z[1]), position=Y[1], velocity=Yd[1], acceleration=Ydd[1])


def steps_ahead(primitive: DmpPrimitive, state: DmpState, dt: float, n: int) -> np.ndarray:
    """The state vectors (`state_to_vector`) of the next n steps of `dmp_step` from `state`, as
    (n, 4 + 12 D): the same RK4 maps, built for all n steps at once (as `rollout`), so each agrees
    with the repeated step's to rounding (the phase and the target's time follow the step count,
    not the accumulated phase: about 1e-12 rad apart after 250 steps)."""
    if not (math.isfinite(dt) and dt > 0.0) or n < 1:
        raise DmpError(f"steps_ahead needs a positive dt and n >= 1, got dt={dt!r}, n={n!r}")
    z, Y, Yd, Ydd = _run(primitive, state, np.full(int(n), float(dt)))
    D = primitive.n_dofs
    out = np.tile(state_to_vector(state), (int(n), 1))
    out[:, 0] = z[1:]
    for k, block in enumerate((Y, Yd, Ydd)):
        out[:, N_STATE_FIXED + k * D:N_STATE_FIXED + (k + 1) * D] = block[1:]
    return out


@dataclass(frozen=True, eq=False)
class Rollout:
    """A sampled run: t (K,) s from the start; phase (K,); position, velocity, acceleration (K, D)."""

    t: np.ndarray
    phase: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray


def rollout(primitive: DmpPrimitive, state: DmpState | None = None, *, t_end: float | None = None,
            dt: float | None = None) -> Rollout:
    """Runs `state` (default: `initial_state(primitive)`) for `t_end` seconds (default: its duration)
    in steps of `dt` (default: config.time_step), goal and duration held; a shorter last step lands
    exactly on t_end. Gives the same numbers as repeated `dmp_step` (same RK4 maps, built at once)."""
    state = initial_state(primitive) if state is None else state
    t_end = state.duration if t_end is None else as_duration("t_end", t_end)
    dt = primitive.config.time_step if dt is None else as_duration("dt", dt)
    n = max(1, math.ceil(t_end / dt - 1e-9))
    h = np.full(n, dt)
    h[-1] = t_end - dt * (n - 1)
    z, Y, Yd, Ydd = _run(primitive, state, h)
    return Rollout(t=np.concatenate([[0.0], np.cumsum(h)]), phase=z, position=Y, velocity=Yd,
                   acceleration=Ydd)
