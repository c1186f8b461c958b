"""Dynamical-system motor primitives for striking (thesis Section 3.2.3), as pure numpy functions.

One canonical system drives D transformed systems, one per joint (DoF):

    canonical system (Eq. 3.5)      tau * dz/dt = -alpha_z * z,               z(0) = 1
    forcing term (Eq. 3.7)          f(z) = sum_n w_n psi_n(z) z / sum_n psi_n(z),
                                    psi_n(z) = exp(-rho_n (z - mu_n)^2)

and three transformed systems, written with v = tau * dy/dt:

    IJSPEERT (Ijspeert et al. 2002; the thesis's "original formulation", i.e. Eq. 3.6 without the
    (1 - z) gate and with g-dot = 0):
        tau v' = alpha_y (beta_y (g_f - y) - v) + eta f(z),                eta = g_f - y_0
    KOBER (Kober et al. 2010, thesis Eq. 3.6):
        tau v' = (1 - z) alpha_y (beta_y (g - y) + g-dot_f tau - v) + eta f(z), eta = g_f - y_0
        g = g^0 - g-dot_f tau ln(z) / alpha_z,  g^0 = g_f - tau g-dot_f   (a linear moving target)
    MUELLING (the thesis's modified hitting primitive, Eq. 3.8):
        tau v' = alpha_y (beta_y (g - y) + g-dot tau - v) + g-ddot tau^2 + eta f(z),
        eta = (1 + g_f - y_0)^2 / (1 + a)^2, a = the demonstration's amplitude,
        g, g-dot, g-ddot: a fifth-order polynomial (tabletennis.quintic) in t = -tau ln(z) / alpha_z
        from (y_0, y-dot_0, y-ddot_0) at t = 0 to (g_f, g-dot_f, 0) at t = T_f; after T_f it goes on
        with its end acceleration, 0, held: the line with slope g-dot_f (Eq. 3.8's "velocity and
        acceleration is set constant outside the interval [0, T_f]"; t never precedes 0).

Here tau is the movement's duration T_f: -tau ln(z)/alpha_z is then the time since the start, and every
moving target reaches g_f at t = tau (Eq. 3.6's g^0 = g_f - tau g-dot_f says so).

Notes on the text (the extraction of the thesis is garbled in places; reconstructed as follows):
- Algorithm 4 writes "tau z-dot = alpha_z z" (sign lost) and "beta_y (g - theta) + g-dot - tau
  theta-dot" (tau lost on g-dot); Eqs. 3.5 and 3.9 have -alpha_z and tau g-dot, which we use.
- Algorithm 3 writes "tau y-dot = v-dot"; Eq. 3.8 has tau y-dot = v, which we use.
- The thesis only writes Ijspeert's form implicitly ("if g-dot is set to zero, [Eq. 3.6] corresponds to
  the original formulation of Ijspeert except for the first term (1 - z)"); that is the form above.
- eta's "a" is "the amplitude of the demonstrated movement". Read literally with a signed amplitude,
  (1 + a)^2 vanishes for a demonstration moving by -1 rad and eta is not symmetric under mirroring a
  joint. `AmplitudeScaling.DEMO_DIRECTION` (the default) measures both amplitudes along the
  demonstration's direction, eta = (1 + s (g_f - y_0))^2 / (1 + |a|)^2 with s = sign(a): it is the
  thesis's formula exactly for a >= 0 and the same formula on the mirrored joint for a < 0.
  `AmplitudeScaling.LITERAL` is the formula as printed.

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

Array shapes: D joints, N basis functions, K samples in time. Positions in rad, velocities rad/s,
accelerations rad/s^2, times s.
"""

from __future__ import annotations

import dataclasses
import enum
import functools
import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from tabletennis.config import require_in_range, require_positive
from tabletennis.errors import ConfigError, DmpError
from tabletennis.quintic import evaluate, quintic_coefficients


class Formulation(enum.Enum):
    """Which transformed system a primitive uses (see the module docstring)."""

    IJSPEERT = "ijspeert"
    KOBER = "kober"
    MUELLING = "muelling"


class Regression(enum.Enum):
    """How imitation learning fits the weights."""

    LWR = "lwr"                      # locally weighted regression per basis, Eq. 3.12 / Algorithm 4
    LEAST_SQUARES = "least_squares"  # one global least-squares fit of Eq. 3.7 (for comparison)


class AmplitudeScaling(enum.Enum):
    """How MUELLING's eta reads the amplitudes (see the module docstring)."""

    DEMO_DIRECTION = "demo_direction"
    LITERAL = "literal"


@dataclass(frozen=True)
class DmpConfig:
    """The DMP's constants. Loadable with tabletennis.config.from_dict / load_yaml."""

    # Canonical system decay (Eq. 3.5), dimensionless: z(T_f) = exp(-alpha_z) ~ 0.05. The thesis gives no
    # value; 3 is the usual choice that lets z (and with it f) nearly vanish at the end (Ijspeert 2002).
    alpha_z: float = 3.0
    # Spring-damper gains of the transformed systems, dimensionless. beta_y = alpha_y / 4 makes them
    # critically damped, as the thesis requires ("chosen such that the system is critically damped");
    # 25 / 6.25 are Ijspeert et al.'s (2013) and Kober et al.'s (2010) values.
    alpha_y: float = 25.0
    beta_y: float = 6.25
    # Number of Gaussian basis functions per joint (Eq. 3.7); centres equally spaced in time over
    # [0, T_f]. The thesis gives no number. LWR's fitting error falls roughly as 1 / N^2; with 50 (and
    # the overlap below) the synthetic 0.5 s strokes of demos.py are reproduced to ~0.1 mrad RMSE and
    # ~5 mrad/s at T_f (benchmarks/dmp_accuracy.py prints the figures).
    n_basis: int = 50
    # Width rule: each basis function falls to this value at its neighbour's centre,
    # rho_n = ln(1 / basis_overlap) / (mu_{n+1} - mu_n)^2 (the last one copies its neighbour's width).
    # LWR fits each basis alone, so narrower bases (smaller overlap) fit better: 0.3 halves the error
    # at T_f of 0.5 without visible ripple in the acceleration.
    basis_overlap: float = 0.3
    # Integration step of rollouts and the DmpSource's update period, s (issue 5: 500 Hz - 1 kHz).
    time_step: float = 0.001
    regression: Regression = Regression.LWR
    amplitude_scaling: AmplitudeScaling = AmplitudeScaling.DEMO_DIRECTION

    def __post_init__(self) -> None:
        require_positive("DmpConfig", alpha_z=self.alpha_z, alpha_y=self.alpha_y, beta_y=self.beta_y,
                         time_step=self.time_step)
        if isinstance(self.n_basis, bool) or not isinstance(self.n_basis, int) or self.n_basis < 2:
            raise ConfigError(f"DmpConfig.n_basis must be an integer >= 2, got {self.n_basis!r}")
        require_in_range("DmpConfig", "basis_overlap", self.basis_overlap, 0.0, 1.0)
        if not 0.0 < self.basis_overlap < 1.0:
            raise ConfigError(
                f"DmpConfig.basis_overlap must lie strictly inside (0, 1), got {self.basis_overlap!r}")
        if self.time_step > 0.1:
            raise ConfigError(f"DmpConfig.time_step must be at most 0.1 s, got {self.time_step!r}")
        if not isinstance(self.regression, Regression):
            raise ConfigError(f"DmpConfig.regression must be a Regression, got {self.regression!r}")
        if not isinstance(self.amplitude_scaling, AmplitudeScaling):
            raise ConfigError(
                f"DmpConfig.amplitude_scaling must be an AmplitudeScaling, "
                f"got {self.amplitude_scaling!r}")


# Input checks -------------------------------------------------------------------------------------

def _as_vector(name: str, value, n: int | None = None) -> np.ndarray:
    """`value` as a finite float vector (n,) (a copy); raises DmpError naming `name` otherwise."""
    a = np.array(value, dtype=float, copy=True)
    if a.ndim != 1 or (n is not None and a.shape[0] != n):
        want = f"({n},)" if n is not None else "(D,)"
        raise DmpError(f"{name} must have shape {want}, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise DmpError(f"{name} must be finite, got {a}")
    return a


def _as_duration(name: str, value) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise DmpError(f"{name} must be a number of seconds, got {value!r}") from None
    if not (math.isfinite(v) and v > 0.0):
        raise DmpError(f"{name} must be a positive finite number of seconds, got {value!r}")
    return v


# Canonical system and basis functions -------------------------------------------------------------

def canonical_step(z: float, dt: float, tau: float, alpha_z: float) -> float:
    """The phase after `dt` s: the exact flow of Eq. 3.5, tau dz/dt = -alpha_z z, at constant tau."""
    return z * math.exp(-alpha_z * dt / tau)


def phase_at_time(t: np.ndarray | float, tau: float, alpha_z: float) -> np.ndarray:
    """z(t) = exp(-alpha_z t / tau) for constant tau; t: (K,) -> (K,)."""
    return np.exp(-alpha_z * np.asarray(t, dtype=float) / tau)


def time_of_phase(z: np.ndarray | float, tau: float, alpha_z: float) -> np.ndarray | float:
    """The (virtual) time of phase z, -tau ln(z) / alpha_z (Eq. 3.6 / 3.8); z: (K,) -> (K,)."""
    return -tau * np.log(z) / alpha_z


def basis_centers(n_basis: int, alpha_z: float) -> np.ndarray:
    """Centres mu_n (N,) of the basis functions, equally spaced in time over [0, T_f]:
    mu_n = exp(-alpha_z n / (N - 1)), from 1 down to exp(-alpha_z)."""
    return np.exp(-alpha_z * np.arange(n_basis) / (n_basis - 1))


def basis_widths(centers: np.ndarray, overlap: float) -> np.ndarray:
    """Bandwidths rho_n (N,) such that psi_n(mu_{n+1}) = overlap; the last copies its neighbour's."""
    gaps = np.diff(centers)
    widths = np.empty_like(centers)
    widths[:-1] = math.log(1.0 / overlap) / gaps**2
    widths[-1] = widths[-2]
    return widths


def basis_activations(z: np.ndarray, centers: np.ndarray, widths: np.ndarray) -> np.ndarray:
    """psi_n(z) = exp(-rho_n (z - mu_n)^2); z: (K,) -> (K, N)."""
    z = np.asarray(z, dtype=float)
    return np.exp(-widths * (z[:, None] - centers) ** 2)


def forcing_term(z: np.ndarray, weights: np.ndarray, centers: np.ndarray,
                 widths: np.ndarray) -> np.ndarray:
    """Eq. 3.7, f = sum_n w_n psi_n(z) z / sum_n psi_n(z); z: (K,), weights: (D, N) -> f: (K, D)."""
    psi = basis_activations(z, centers, widths)
    return (psi @ weights.T) * (np.asarray(z)[:, None] / psi.sum(axis=1, keepdims=True))


# The learned primitive ----------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class DmpPrimitive:
    """A learned primitive: its formulation, constants, weights and the demonstration's boundary values.

    weights: (D, N); start_position / start_velocity / start_acceleration: the demonstration's values at
    t = 0, (D,); goal_position / goal_velocity: at T_f (the g_f, g-dot_f it was learned with), (D,);
    duration: the demonstration's T_f, s.
    """

    formulation: Formulation
    config: DmpConfig
    weights: np.ndarray
    start_position: np.ndarray
    start_velocity: np.ndarray
    start_acceleration: np.ndarray
    goal_position: np.ndarray
    goal_velocity: np.ndarray
    duration: float

    def __post_init__(self) -> None:
        if not isinstance(self.formulation, Formulation):
            raise DmpError(f"formulation must be a Formulation, got {self.formulation!r}")
        if not isinstance(self.config, DmpConfig):
            raise DmpError(f"config must be a DmpConfig, got {self.config!r}")
        w = np.array(self.weights, dtype=float)
        if w.ndim != 2 or w.shape[1] != self.config.n_basis:
            raise DmpError(f"weights must have shape (D, {self.config.n_basis}), got {w.shape}")
        if not np.all(np.isfinite(w)):
            raise DmpError("weights must be finite")
        w.setflags(write=False)
        object.__setattr__(self, "weights", w)
        for name in ("start_position", "start_velocity", "start_acceleration", "goal_position",
                     "goal_velocity"):
            v = _as_vector(name, getattr(self, name), w.shape[0])
            v.setflags(write=False)
            object.__setattr__(self, name, v)
        object.__setattr__(self, "duration", _as_duration("duration", self.duration))

    @property
    def n_dofs(self) -> int:
        return self.weights.shape[0]

    @property
    def amplitude(self) -> np.ndarray:
        """The demonstration's amplitude a = g_f - y_0 (D,), rad."""
        return self.goal_position - self.start_position

    @functools.cached_property
    def centers(self) -> np.ndarray:
        return basis_centers(self.config.n_basis, self.config.alpha_z)

    @functools.cached_property
    def widths(self) -> np.ndarray:
        return basis_widths(self.centers, self.config.basis_overlap)

    def replace(self, **changes) -> "DmpPrimitive":
        return dataclasses.replace(self, **changes)


def stack_primitives(primitives: Sequence[DmpPrimitive]) -> DmpPrimitive:
    """L primitives of D joints as one primitive of L*D joints (primitive-major), sharing one canonical
    system: how a mixture of primitives is run. They must share formulation and config; the stacked
    duration is the mean of theirs (one canonical system has one tau)."""
    primitives = list(primitives)
    if not primitives:
        raise DmpError("stack_primitives needs at least one primitive")
    first = primitives[0]
    for i, p in enumerate(primitives):
        if p.formulation is not first.formulation or p.config != first.config:
            raise DmpError(f"primitive {i} has formulation {p.formulation.value} / config {p.config}, "
                           f"primitive 0 has {first.formulation.value} / {first.config}")
        if p.n_dofs != first.n_dofs:
            raise DmpError(f"primitive {i} has {p.n_dofs} joints, primitive 0 has {first.n_dofs}")
    if len(primitives) == 1:
        return first
    cat = lambda name: np.concatenate([getattr(p, name) for p in primitives])  # noqa: E731
    return DmpPrimitive(
        formulation=first.formulation, config=first.config,
        weights=np.concatenate([p.weights for p in primitives], axis=0),
        start_position=cat("start_position"), start_velocity=cat("start_velocity"),
        start_acceleration=cat("start_acceleration"), goal_position=cat("goal_position"),
        goal_velocity=cat("goal_velocity"), duration=float(np.mean([p.duration for p in primitives])))


# Transformed systems ------------------------------------------------------------------------------

def amplitude_scaling(primitive: DmpPrimitive, goal_position: np.ndarray,
                      start_position: np.ndarray) -> np.ndarray:
    """eta (D,) for the current goal g_f and start y_0 (both (D,)).

    IJSPEERT, KOBER: eta = g_f - y_0 (Eq. 3.6's text). MUELLING: eta = (1 + g_f - y_0)^2 / (1 + a)^2
    (Eq. 3.8), with the amplitudes read as `config.amplitude_scaling` says (see the module docstring).
    """
    span = goal_position - start_position
    if primitive.formulation is not Formulation.MUELLING:
        return span
    a = primitive.amplitude
    if primitive.config.amplitude_scaling is AmplitudeScaling.LITERAL:
        return (1.0 + span) ** 2 / (1.0 + a) ** 2
    direction = np.where(a < 0.0, -1.0, 1.0)
    return (1.0 + direction * span) ** 2 / (1.0 + np.abs(a)) ** 2


def target_coefficients(formulation: Formulation, goal_position: np.ndarray,
                        goal_velocity: np.ndarray, tau: float) -> np.ndarray:
    """The stateless target polynomials (6, D) of IJSPEERT (g = g_f) and KOBER (Eq. 3.6:
    g = g^0 + g-dot_f t, g^0 = g_f - tau g-dot_f, i.e. g^0 - g-dot_f tau ln(z)/alpha_z), on [0, tau]."""
    if formulation is Formulation.IJSPEERT:
        return line_coefficients(goal_position, np.zeros_like(goal_position))
    if formulation is Formulation.KOBER:
        return line_coefficients(goal_position - tau * goal_velocity, goal_velocity)
    raise DmpError("MUELLING's target is a re-planned quintic; use initial_state / change_goal")


def line_coefficients(position: np.ndarray, velocity: np.ndarray) -> np.ndarray:
    """The target polynomial (6, D) of the line position + velocity u (both (D,)) in its local time u."""
    b = np.zeros((6, position.shape[0]))
    b[0], b[1] = position, velocity
    return b


def transformed_acceleration(formulation: Formulation, z: float, y: np.ndarray, yd: np.ndarray,
                             g: np.ndarray, gd: np.ndarray, gdd: np.ndarray, eta_f: np.ndarray,
                             tau: float, alpha_y: float, beta_y: float) -> np.ndarray:
    """y-ddot (D,) = v-dot / tau of the transformed system at phase z, position y, velocity y-dot (D,),
    target g, g-dot, g-ddot (D,) and eta * f(z) (D,). With v = tau y-dot, tau v-dot = tau^2 y-ddot:

    IJSPEERT  tau^2 y'' = alpha_y (beta_y (g_f - y) - tau y') + eta f
    KOBER     tau^2 y'' = (1 - z) alpha_y (beta_y (g - y) + g-dot_f tau - tau y') + eta f     (Eq. 3.6)
    MUELLING  tau^2 y'' = alpha_y (beta_y (g - y) + g-dot tau - tau y') + g-ddot tau^2 + eta f  (Eq. 3.8)
    """
    if formulation is Formulation.IJSPEERT:
        rhs = alpha_y * (beta_y * (g - y) - tau * yd) + eta_f
    elif formulation is Formulation.KOBER:
        rhs = (1.0 - z) * alpha_y * (beta_y * (g - y) + tau * (gd - yd)) + eta_f
    else:
        rhs = alpha_y * (beta_y * (g - y) + tau * (gd - yd)) + tau * tau * gdd + eta_f
    return rhs / (tau * tau)


# Execution state and its pure update functions ----------------------------------------------------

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
    pick = lambda name, v, default: _as_vector(name, default if v is None else v, D)  # noqa: E731
    y0 = pick("start_position", start_position, primitive.start_position)
    yd0 = pick("start_velocity", start_velocity, primitive.start_velocity)
    ydd0 = pick("start_acceleration", start_acceleration, primitive.start_acceleration)
    gf = pick("goal_position", goal_position, primitive.goal_position)
    gdf = pick("goal_velocity", goal_velocity, primitive.goal_velocity)
    tau = _as_duration("duration", primitive.duration if duration is None else duration)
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
    (g_f, g-dot_f, 0) over the remaining time (see the module docstring); at or after T_f the target
    becomes the line through the new g_f with slope g-dot_f. KOBER / IJSPEERT recompute their targets.
    """
    D = primitive.n_dofs
    gf = state.goal_position if goal_position is None else _as_vector("goal_position", goal_position, D)
    gdf = state.goal_velocity if goal_velocity is None else _as_vector("goal_velocity", goal_velocity, D)
    tau = state.duration if duration is None else _as_duration("duration", duration)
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
    t_end = state.duration if t_end is None else _as_duration("t_end", t_end)
    dt = primitive.config.time_step if dt is None else _as_duration("dt", dt)
    n = max(1, math.ceil(t_end / dt - 1e-9))
    h = np.full(n, dt)
    h[-1] = t_end - dt * (n - 1)
    z, Y, Yd, Ydd = _run(primitive, state, h)
    return Rollout(t=np.concatenate([[0.0], np.cumsum(h)]), phase=z, position=Y, velocity=Yd,
                   acceleration=Ydd)


# Imitation learning (Algorithm 4) -----------------------------------------------------------------

def _demo_arrays(t, q, qd, qdd, min_samples: int):
    t = np.asarray(t, dtype=float)
    q = np.asarray(q, dtype=float)
    if t.ndim != 1:
        raise DmpError(f"demonstration times must have shape (K,), got {t.shape}")
    if q.ndim != 2 or q.shape[0] != t.shape[0]:
        raise DmpError(f"demonstration positions must have shape (K, D) = ({t.shape[0]}, D), "
                       f"got {q.shape}")
    if t.shape[0] < min_samples:
        raise DmpError(f"demonstration has {t.shape[0]} samples; at least {min_samples} are needed "
                       f"(2 per basis function)")
    for name, a in (("times", t), ("positions", q)):
        if not np.all(np.isfinite(a)):
            raise DmpError(f"demonstration {name} must be finite")
    if not np.all(np.diff(t) > 0.0):
        bad = int(np.argmin(np.diff(t)))
        raise DmpError(f"demonstration times must increase strictly; t[{bad}] = {t[bad]} >= "
                       f"t[{bad + 1}] = {t[bad + 1]}")
    # Missing derivatives: second-order finite differences (exact for quadratics, any sampling).
    qd = np.gradient(q, t, axis=0, edge_order=2) if qd is None else np.asarray(qd, dtype=float)
    qdd = np.gradient(qd, t, axis=0, edge_order=2) if qdd is None else np.asarray(qdd, dtype=float)
    for name, a in (("velocities", qd), ("accelerations", qdd)):
        if a.shape != q.shape:
            raise DmpError(f"demonstration {name} must have shape {q.shape} like the positions, "
                           f"got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise DmpError(f"demonstration {name} must be finite")
    return t - t[0], q, qd, qdd


def reference_forcing(formulation: Formulation, config: DmpConfig, t: np.ndarray, q: np.ndarray,
                      qd: np.ndarray, qdd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The phases z_t (K,) and the forcing f_t^ref (K, D) that make the transformed system reproduce a
    demonstration sampled at t (K,) from 0 to T_f, with positions / velocities / accelerations (K, D).

    MUELLING: f_ref = tau^2 q'' - alpha_y (beta_y (g - q) + tau g' - tau q') - tau^2 g'' (Eq. 3.9),
    g the quintic from the demonstration's first to its last sample (eta = 1 on the demonstration).
    KOBER / IJSPEERT: Eq. 3.6 solved for f, divided by the demonstration's eta = g_f - y_0.
    """
    tau = float(t[-1])
    z = phase_at_time(t, tau, config.alpha_z)   # Eq. 3.5 integrated exactly at constant tau
    gf, gdf = q[-1], qd[-1]
    if formulation is Formulation.MUELLING:
        b = quintic_coefficients(duration=tau, p_i=q[0], v_i=qd[0], a_i=qdd[0], p_f=gf, v_f=gdf,
                                 a_f=0.0)
        g, gd, gdd = evaluate(b, t, duration=tau)
        f = tau**2 * qdd - config.alpha_y * (config.beta_y * (g - q) + tau * (gd - qd)) - tau**2 * gdd
        return z, f
    eta = gf - q[0]
    flat = np.abs(eta) < 1e-9
    if np.any(flat):
        raise DmpError(
            f"joint(s) {np.flatnonzero(flat).tolist()} end where they start (g_f - y_0 = "
            f"{eta[flat].tolist()} rad); {formulation.value}'s scaling eta = g_f - y_0 cannot represent "
            f"such a demonstration (the thesis's Eq. 3.8 form can)")
    if formulation is Formulation.KOBER:
        g = gf + gdf * (t[:, None] - tau)
        attractor = (1.0 - z)[:, None] * config.alpha_y * (config.beta_y * (g - q) + tau * (gdf - qd))
    else:
        attractor = config.alpha_y * (config.beta_y * (gf - q) - tau * qd)
    return z, (tau**2 * qdd - attractor) / eta


def fit_weights(z: np.ndarray, f_ref: np.ndarray, centers: np.ndarray, widths: np.ndarray,
                regression: Regression) -> np.ndarray:
    """Weights (D, N) fitting Eq. 3.7 to f_ref (K, D) at phases z (K,).

    LWR (Eq. 3.12): w_n = (z^T Psi_n z)^-1 z^T Psi_n f_ref, one local fit per basis function.
    LEAST_SQUARES: one global fit of the normalised basis, min ||X w - f_ref||, X = z psi / sum psi.
    """
    psi = basis_activations(z, centers, widths)                                     # (K, N)
    if regression is Regression.LWR:
        den = psi.T @ (z * z)                                                       # (N,)
        num = (psi * z[:, None]).T @ f_ref                                          # (N, D)
        if np.any(den <= 1e-300):
            raise DmpError("a basis function has no demonstration samples in its support")
        return (num / den[:, None]).T
    X = psi * (z / psi.sum(axis=1))[:, None]
    w, *_ = np.linalg.lstsq(X, f_ref, rcond=None)
    return w.T


def learn_primitive(t, q, qd=None, qdd=None, *, formulation: Formulation = Formulation.MUELLING,
                    config: DmpConfig | None = None) -> DmpPrimitive:
    """Imitation learning (Algorithm 4) from one demonstration of the hitting movement.

    t: (K,) sample times, s, strictly increasing, any rate (need not be uniform); the movement runs
    from t[0] to the hitting time t[-1] = T_f. q, qd, qdd: (K, D) joint positions, velocities,
    accelerations; missing derivatives are estimated by finite differences of q. g_f = q[-1] and
    g-dot_f = qd[-1] (Algorithm 4's first line).
    """
    config = DmpConfig() if config is None else config
    if not isinstance(formulation, Formulation):
        raise DmpError(f"formulation must be a Formulation, got {formulation!r}")
    t, q, qd, qdd = _demo_arrays(t, q, qd, qdd, min_samples=2 * config.n_basis)
    z, f_ref = reference_forcing(formulation, config, t, q, qd, qdd)
    centers = basis_centers(config.n_basis, config.alpha_z)
    weights = fit_weights(z, f_ref, centers, basis_widths(centers, config.basis_overlap),
                          config.regression)
    return DmpPrimitive(formulation=formulation, config=config, weights=weights, start_position=q[0],
                        start_velocity=qd[0], start_acceleration=qdd[0], goal_position=q[-1],
                        goal_velocity=qd[-1], duration=float(t[-1]))


# A thin stateful wrapper --------------------------------------------------------------------------

class Dmp:
    """A primitive and its running state, for scripts and tests (the DmpSource keeps the state in its
    Context instead). All the maths is in the functions above.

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
