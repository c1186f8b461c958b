"""The three transformed systems (thesis Section 3.2.3), their amplitude scaling eta and their moving
targets, written with v = tau * dy/dt, tau the movement's duration T_f and f the forcing term of
primitives/canonical.py:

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

Every moving target reaches g_f at t = tau (Eq. 3.6's g^0 = g_f - tau g-dot_f says so). Targets are
stored as polynomials (6, D) in a local time (`target_coefficients`, `line_coefficients`, or the
MUELLING quintic built by primitives/integration.py's initial_state / change_goal).

Notes on the text (the extraction of the thesis is garbled in places; reconstructed as follows):
- Algorithm 4 writes "beta_y (g - theta) + g-dot - tau theta-dot" (tau lost on g-dot); Eq. 3.9 has
  tau g-dot, which we use.
- Algorithm 3 writes "tau y-dot = v-dot"; Eq. 3.8 has tau y-dot = v, which we use.
- The thesis only writes Ijspeert's form implicitly ("if g-dot is set to zero, [Eq. 3.6] corresponds to
  the original formulation of Ijspeert except for the first term (1 - z)"); that is the form above.
- eta's "a" is "the amplitude of the demonstrated movement". Read literally with a signed amplitude,
  (1 + a)^2 vanishes for a demonstration moving by -1 rad and eta is not symmetric under mirroring a
  joint. `AmplitudeScaling.DEMO_DIRECTION` (the default) measures both amplitudes along the
  demonstration's direction, eta = (1 + s (g_f - y_0))^2 / (1 + |a|)^2 with s = sign(a): it is the
  thesis's formula exactly for a >= 0 and the same formula on the mirrored joint for a < 0.
  `AmplitudeScaling.LITERAL` is the formula as printed.

Shapes: D joints; positions in rad, velocities rad/s, accelerations rad/s^2, times s.
"""

from __future__ import annotations

import numpy as np

from tabletennis.errors import DmpError
from tabletennis.primitives.config import AmplitudeScaling, Formulation
from tabletennis.primitives.primitive import DmpPrimitive


def amplitude_scaling(primitive: DmpPrimitive, goal_position: np.ndarray,
                      start_position: np.ndarray) -> np.ndarray:
    """eta (D,) for the current goal g_f and start y_0 (both (D,)).

    IJSPEERT, KOBER: eta = g_f - y_0 (Eq. 3.6's text). MUELLING: eta = (1 + g_f - y_0)^2 / (1 + a)^2
    (Eq. 3.8), with the amplitudes read as `config.amplitude_scaling` says (module docstring).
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
