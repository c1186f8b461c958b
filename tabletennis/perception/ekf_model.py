"""The ball filter's process and measurement models, with analytic Jacobians.

Process model (thesis section 2.3.2): the spin-free flight of Eq. (2.1) in its symplectic Euler form,
from `tabletennis.ball.flight.symplectic_euler_step`,

    v+ = v + a(v) h,   p+ = p + v+ h,   a(v) = g - C |v| v,

split into equal steps h <= max_step over a prediction interval, and the thesis's table bounce
v' = eps_T v, eps_T = [e_Tx, e_Ty, -e_Tz] (`tabletennis.ball.impact.table_bounce`, THESIS law), applied
at the instant inside a step at which the ball's centre, moving on that step's straight segment
p + s v+, reaches the contact height z_c = table_top_z + radius over the table.

Jacobians (state x = [p, v], 6):
  * a plain step: dv+/dv = M = I + h A(v), A = da/dv = -C (|v| I + v v^T / |v|);
    F = [[I, h M], [0, M]].
  * a step with a bounce at tau = (z_c - p_z) / v+_z, contact point p_c = p + tau v+, after which the
    ball moves with E v+ (E = diag(e_Tx, e_Ty, -e_Tz)) for the rest h - tau:
        p_end = p + tau (I - E) v+ + h E v+,   v_end = E v+,
        dtau/dp = -e_z^T / v+_z,   dtau/dv+ = -tau e_z^T / v+_z,
        dp_end/dp  = I + (I - E) v+ dtau/dp,
        dp_end/dv+ = tau (I - E) + h E + (I - E) v+ dtau/dv+,   dv_end/dv+ = E,
    chained with dv+/dv = M. Exact for this discrete map (tests check both against finite
    differences), except on the measure-zero set where the bounce appears or disappears.

Measurement model: the camera measures the position, z = H x, H = [I 0].

The steps of a prediction that cannot bounce are taken compiled (numba, `_plain_steps`: the state
and each step's M, with the same operations in the same order, so the same numbers); the Jacobian's
products stay numpy's (OpenBLAS sums small products in an order of its own), and a step that might
bounce is taken in Python. 237 -> 58 us a transition over 20000 random ones, every one the same to
the bit; the filter was 7 % of a biomimetic serve (a sampling profiler), the flight model's Python
steps about half of it.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from tabletennis.ball.events import PLANES_START_DEPTH, Direction, PlaneSurfaces, plane_root
from tabletennis.ball.flight import acceleration, symplectic_euler_step
from tabletennis.ball.impact import table_bounce
from tabletennis.ball.params import BallParams, ImpactLaw, SurfaceCoefficients
from tabletennis.errors import EstimatorError
from tabletennis.frames import UP_W, SceneConfig

#: `transition` takes its steps that cannot bounce in `_plain_steps` (compiled); False: in Python.
_COMPILED = True

#: The measurement matrix: the camera sees the ball's position.
H_POSITION = np.hstack([np.eye(3), np.zeros((3, 3))])


@dataclass(frozen=True)
class Transition:
    """One prediction: the state after it, its Jacobian, and the table bounce inside it (if any)."""

    x: np.ndarray            # (6,) [p, v] at the end of the interval
    F: np.ndarray            # (6, 6) d x / d x0
    bounced: bool
    t_bounce: float | None   # time of the bounce after the interval's start [s]
    p_bounce: np.ndarray | None


class FilterDynamics:
    """The spin-free discrete flight of Eq. (2.1) with the table bounce, and its Jacobian.

    Parameters
    ----------
    ball : BallParams
        Flight constants; Magnus lift is switched off here whatever the flag says (the thesis's
        filter neglects spin).
    table : SurfaceCoefficients
        The table's thesis-law factors (normal_restitution e_Tz, tangential_factor e_Tx = e_Ty).
    scene : SceneConfig
        Where the table is.
    max_step : float
        Largest symplectic Euler step [s].
    """

    def __init__(self, ball: BallParams, table: SurfaceCoefficients, scene: SceneConfig,
                 max_step: float):
        if not (math.isfinite(max_step) and max_step > 0):
            raise EstimatorError(f"FilterDynamics.max_step must be positive, got {max_step!r}")
        self.ball = dataclasses.replace(ball, magnus=False)
        self.table = table
        self.scene = scene
        self.max_step = float(max_step)
        self._planes = PlaneSurfaces(scene, self.ball.radius)
        self.z_contact = self._planes.z_table
        e_t, e_n = table.tangential_factor, table.normal_restitution
        self.E = np.diag([e_t, e_t, -e_n])
        self._E_inv = np.diag([1.0 / e_t, 1.0 / e_t, -1.0 / e_n])
        self._I_E = np.eye(3) - self.E

    def drag_jacobian(self, v: np.ndarray) -> np.ndarray:
        """A = d a / d v of a(v) = g - C |v| v, (3, 3)."""
        speed = math.sqrt(float(v @ v))
        if speed < 1e-12:
            return np.zeros((3, 3))
        return -self.ball.drag_C * (speed * _I3 + np.outer(v, v) / speed)

    def _bounce_step(self, p, v, p1, v1, h, M):
        """The step's bounce, if its straight segment p + s h v1 reaches z_c over the table:
        (p_end, v_end, tau, p_c, F_step or None). The segment is the step's Hermite cubic with both
        tangents v1 (events.plane_root)."""
        s = plane_root(p, v1, p1, v1, h, 2, self.z_contact, Direction.DOWN)
        if s is None:
            return None
        tau = s * h
        p_c = p + tau * v1
        if not self._planes.over_table(p_c):
            return None
        v2 = table_bounce(v1, np.zeros(3), self.table, ImpactLaw.THESIS, self.ball)[0]
        p_end = p_c + (h - tau) * v2
        F = None
        if M is not None:
            dtau_dp = -UP_W / float(v1[2])
            dtau_dv1 = -tau * UP_W / float(v1[2])
            w = self._I_E @ v1
            F = np.zeros((6, 6))
            F[:3, :3] = _I3 + np.outer(w, dtau_dp)
            F[:3, 3:] = (tau * self._I_E + h * self.E + np.outer(w, dtau_dv1)) @ M
            F[3:, 3:] = self.E @ M
        return p_end, v2, tau, p_c, F

    def step(self, x: np.ndarray, h: float, with_jacobian: bool = True
             ) -> tuple[np.ndarray, np.ndarray | None, float | None, np.ndarray | None]:
        """One symplectic Euler step of length h: (x+, F or None, tau of a bounce or None, p_c)."""
        p, v = x[:3], x[3:]
        p1, v1 = symplectic_euler_step(p, v, h, self.ball)
        M = _I3 + h * self.drag_jacobian(v) if with_jacobian else None
        b = self._bounce_step(p, v, p1, v1, h, M)
        if b is not None:
            p_end, v2, tau, p_c, F = b
            return np.concatenate([p_end, v2]), F, tau, p_c
        F = None
        if with_jacobian:
            F = np.eye(6)
            F[:3, 3:] = h * M
            F[3:, 3:] = M
        return np.concatenate([p1, v1]), F, None, None

    def transition(self, x: np.ndarray, dt: float, with_jacobian: bool = True) -> Transition:
        """Predicts the state dt >= 0 seconds ahead, through at most one table bounce per step.

        The Jacobian is accumulated in blocks: a plain step maps F's rows [F_p; F_v] to
        [F_p + h M F_v; M F_v], one 3 x 3 by 3 x 6 product per step.
        """
        x = np.asarray(x, dtype=float)
        if x.shape != (6,) or not np.all(np.isfinite(x)):
            raise EstimatorError(f"filter state must be 6 finite numbers [p, v], got {x!r}")
        if not (math.isfinite(dt) and dt >= 0.0):
            raise EstimatorError(f"prediction interval must be a non-negative time, got {dt!r}")
        F = np.eye(6)
        if dt == 0.0:
            return Transition(x.copy(), F, False, None, None)
        n = max(1, math.ceil(dt / self.max_step - 1e-9))
        h = dt / n
        C = self.ball.drag_C
        bounced, t_b, p_b = False, None, None
        p, v = x[:3].copy(), x[3:].copy()
        if self._planes.inside_moving_down(p, v):
            # An estimate a little inside the table, moving down over it: the ball is meeting the
            # table now (events.PlaneSurfaces), not falling through it.
            v = self.E @ v
            bounced, t_b, p_b = True, 0.0, p.copy()
            if with_jacobian:
                F[3:] = self.E @ F[3:]
        k = 0
        while k < n:
            if _COMPILED:
                m, P, V, Ms = _plain_steps(p, v, h, n - k, C, self.ball.gravity, self.z_contact,
                                           not bounced, with_jacobian)
                if m:
                    if with_jacobian:
                        for M in Ms[:m]:   # numpy's products, as below (the same numbers)
                            G = M @ F[3:]
                            F[:3] += h * G
                            F[3:] = G
                    p, v = P[m], V[m]
                    k += m
                    if k == n:
                        break
            p1, v1 = symplectic_euler_step(p, v, h, self.ball)
            M = None
            if with_jacobian:
                vx, vy, vz = float(v[0]), float(v[1]), float(v[2])
                speed = math.sqrt(vx * vx + vy * vy + vz * vz)
                if speed > 1e-12:
                    M = (1.0 - h * C * speed) * _I3 - (h * C / speed) * np.outer(v, v)
                else:
                    M = _I3.copy()
            b = self._bounce_step(p, v, p1, v1, h, M) if not bounced else None
            if b is not None:
                p, v, tau, p_c, F_step = b
                bounced, t_b, p_b = True, k * h + tau, p_c
                if with_jacobian:
                    F = F_step @ F
                k += 1
                continue
            if with_jacobian:
                G = M @ F[3:]
                F[:3] += h * G
                F[3:] = G
            p, v = p1, v1
            k += 1
        return Transition(np.concatenate([p, v]), F if with_jacobian else None, bounced, t_b, p_b)


    def bounce_ambiguity(self, x: np.ndarray, P: np.ndarray) -> tuple[float, np.ndarray]:
        """How likely the estimate (x, P) is on the wrong side of a table bounce, and the velocity it
        would have on the other side: (p_other, v_other (3)).

        Near a bounce the position says little about which side the ball is on (a camera's 3 mm is
        1 ms at 3 m/s), yet the two sides' vertical velocities differ by (1 + e_Tz) |v_z|. With the
        time to (or since) the contact at the table's height, tau = (z - z_c) / |v_z|, and its
        standard deviation sigma = sqrt(P_zz) / |v_z| (to first order), the other side has
        probability Phi(-tau / sigma): a ball moving down may already have bounced, a ball moving
        up may not have yet (above 1/2 when the estimate lies inside the table). 0 away from the
        table, with no vertical speed, or deeper inside the table than events.PLANES_START_DEPTH.
        """
        vz = float(x[5])
        if abs(vz) < 1e-6 or not self._planes.over_table(x[:3]):
            return 0.0, x[3:].copy()
        depth = self.z_contact - float(x[2])
        if depth > PLANES_START_DEPTH:
            return 0.0, x[3:].copy()   # deep inside the table: no bounce explains it, a lost track
        tau = -depth / abs(vz)
        sigma = math.sqrt(max(float(P[2, 2]), 0.0)) / abs(vz)
        if sigma <= 0.0:
            p_other = 0.0 if tau >= 0.0 else 1.0
        else:
            p_other = 0.5 * math.erfc(tau / (sigma * math.sqrt(2.0)))
        if p_other < 1e-9:
            return 0.0, x[3:].copy()
        v = x[3:]
        v_other = self.E @ v if vz < 0.0 else self._E_inv @ v
        return p_other, v_other

    def bounce_map(self, vz: float) -> np.ndarray:
        """The velocity map to the other side of a bounce for a ball with vertical speed vz: E for
        one moving down (it bounces), E^-1 for one moving up (it had not bounced yet)."""
        return self.E if vz < 0.0 else self._E_inv


@njit(cache=True)
def _plain_steps(p, v, h, n, C, g, z_c, may_bounce, with_jacobian):
    """`transition`'s steps up to the first that might bounce, compiled (numba, no fastmath: the
    operations of symplectic_euler_step and of transition's M in their order, so the same numbers):
    (m, P (n + 1, 3), V (n + 1, 3), Ms (n, 3, 3)), the states after each of the first m <= n steps
    (P[0], V[0] the start) and each step's dv+/dv (with_jacobian). A step might bounce when
    may_bounce and plane_root's DOWN sign test passes for the contact height (z - z_c > 0 at its
    start, <= 0 at its end): it is left for `_bounce_step`, in Python. The flight is spin-free
    (the filter's: Magnus off)."""
    P = np.empty((n + 1, 3))
    V = np.empty((n + 1, 3))
    Ms = np.empty((n, 3, 3))
    for i in range(3):
        P[0, i], V[0, i] = p[i], v[i]
    hC = h * C
    for k in range(n):
        vx, vy, vz = V[k, 0], V[k, 1], V[k, 2]
        speed = math.sqrt(vx * vx + vy * vy + vz * vz)
        c = -C * speed
        v1x, v1y, v1z = vx + (c * vx) * h, vy + (c * vy) * h, vz + (c * vz - g) * h
        p1z = P[k, 2] + v1z * h
        if may_bounce and P[k, 2] - z_c > 0.0 >= p1z - z_c:
            return k, P, V, Ms
        P[k + 1, 0], P[k + 1, 1], P[k + 1, 2] = P[k, 0] + v1x * h, P[k, 1] + v1y * h, p1z
        V[k + 1, 0], V[k + 1, 1], V[k + 1, 2] = v1x, v1y, v1z
        if with_jacobian:
            u = (vx, vy, vz)
            if speed > 1e-12:
                a, b = 1.0 - hC * speed, hC / speed
                for i in range(3):
                    for j in range(3):
                        Ms[k, i, j] = a * (1.0 if i == j else 0.0) - b * (u[i] * u[j])
            else:
                for i in range(3):
                    for j in range(3):
                        Ms[k, i, j] = 1.0 if i == j else 0.0
    return n, P, V, Ms


_I3 = np.eye(3)
_Q_BLOCKS = (np.block([[np.eye(3), np.zeros((3, 3))], [np.zeros((3, 3)), np.zeros((3, 3))]]),
             np.block([[np.zeros((3, 3)), np.eye(3)], [np.eye(3), np.zeros((3, 3))]]),
             np.block([[np.zeros((3, 3)), np.zeros((3, 3))], [np.zeros((3, 3)), np.eye(3)]]))


def process_noise(dt: float, acceleration_psd: float) -> np.ndarray:
    """Q (6, 6) of white acceleration noise of spectral density q over dt, the same on each axis."""
    q = acceleration_psd
    pp, pv, vv = _Q_BLOCKS
    return (q * dt ** 3 / 3.0) * pp + (q * dt ** 2 / 2.0) * pv + (q * dt) * vv


def mahalanobis_sq(innovation: np.ndarray, S: np.ndarray) -> float:
    """d^2 = y^T S^-1 y of an innovation y with covariance S."""
    y = np.asarray(innovation, dtype=float)
    return float(y @ np.linalg.solve(S, y))


def initial_state(z: np.ndarray, t: np.ndarray, ball: BallParams, R: np.ndarray,
                  velocity_std: float) -> tuple[np.ndarray, np.ndarray]:
    """A track's first state and covariance from measurements z (k >= 2, 3) at times t (k,).

    The state refers to the last measurement's time: p = z_last, v = the chord velocity between the
    first and last measurements, moved to the last time by half the chord's duration of drag and
    gravity, a(v) T / 2 (exact for constant acceleration). Covariance: the chord's propagation of the
    measurement noise R (p: R, v: 2 R / T^2, cross R / T) plus velocity_std^2 on the velocity.
    """
    z = np.asarray(z, dtype=float)
    t = np.asarray(t, dtype=float)
    T = float(t[-1] - t[0])
    if not T > 0.0:
        raise EstimatorError(f"initial_state needs increasing measurement times, got {t!r}")
    v_chord = (z[-1] - z[0]) / T
    v = v_chord + 0.5 * T * acceleration(v_chord, np.zeros(3), ball)
    P = np.zeros((6, 6))
    P[:3, :3] = R
    P[:3, 3:] = R / T
    P[3:, :3] = R / T
    P[3:, 3:] = 2.0 * R / T ** 2 + velocity_std ** 2 * np.eye(3)
    return np.concatenate([z[-1], v]), P
