"""The ball launcher: serves onto the robot's half, solved and checked with the reference ball model.

The thesis's launcher (section 2.4.1) serves "randomly ... to the work space of the robot", so that
the ball "passes the robot's end of the table in an area of approximately 2 m x 0.75 m" (the
biomimetic player's virtual hitting plane); chapter 3 (section 3.3.3) serves "equally distributed on
an area of 1.1 m x 0.3 m" and evaluates a fixed and an oscillating launcher (Fig. 3.8). This module
reproduces those serves in our world frame W (frames.py: origin at the robot base, -y towards the
opponent, z up):

  * a serve is *requested* as the point where the ball's centre crosses the robot's end plane
    y = y_robot_end, p_WTarget = (x, y_robot_end, z), plus the y of its bounce on the robot's half;
  * `solve_serve` finds the launch velocity that makes the reference ball model (tabletennis.ball)
    fly exactly through that bounce and crossing, then flies the result again with the full model
    (table, net and floor boxes) and rejects it with a `ServeError` unless it clears the net, bounces
    once on the robot's half and crosses the end plane where asked;
  * `Launcher` turns a `LauncherConfig` into a seeded, reproducible sequence of `Serve` records
    (random over the area, fixed, oscillating, or replayed measured states, see replay.py).

Why the bounce is an unknown the caller fixes: a launch velocity has three components, the crossing
point only two, so the crossing alone leaves a one-parameter family of serves (flat and fast to high
and slow). The balls must bounce on the robot's half first (they are served, not volleyed), and the
y of that bounce is the third equation that makes the launch solve square.

Spin (world frame, rad/s). For a ball whose horizontal heading is h (a unit vector in the x-y plane;
h = +y for a ball served straight at the robot) and z the world's up axis:
  * topspin   w = +rate (z x h): for h = +y that is about -x. The top of the ball moves forward, the
    Magnus force K_M (w x v) points down (the ball dips), and at the bounce the contact point slides
    backwards so friction kicks the ball forward (rigid-sphere impact law);
  * backspin  w = -rate (z x h): about +x for h = +y; the ball floats and checks after the bounce;
  * sidespin  w = rate z: counter-clockwise seen from above for rate > 0, Magnus force
    K_M (z x h) = -x for h = +y, i.e. the ball curves towards the robot's right (the robot faces -y).
The heading used for the spin axis is the straight line from the launcher to the requested target,
fixed before the solve (a ball gun's head turns with its aim, and the solve stays square). Spin is
constant in flight (flight.py); the thesis impact law leaves it untouched, the rigid-sphere law
couples it to the bounce.
"""

from __future__ import annotations

import dataclasses
import enum
import math
from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq, minimize_scalar

from tabletennis.ball.impact import surface_impact
from tabletennis.ball.model import BallModel, BallState, PlaneCrossing
from tabletennis.ball.params import BallParams, ImpactConfig
from tabletennis.config import require_nonnegative, require_positive
from tabletennis.errors import ConfigError, ServeError
from tabletennis.frames import SceneConfig
from tabletennis.world.replay import (ReplayConfig, ReplayedState, Rejected, load_measured_states,
                                      screen_state)

#: z-axis of the world frame.
_Z_W = np.array([0.0, 0.0, 1.0])
#: Integration step [s] of the coarse copy of the model the search stages fly (RK4; its bounce and
#: crossing points differ from the 2 ms reference by about 5e-7 m, which the reference-model Newton
#: steps then remove). A flight costs about 20 of the model's steps at this size instead of 400.
_COARSE_STEP = 0.04
#: Drag-free flight times [s] to the bounce scanned for a bracket of the crossing height, log-spaced
#: from the launcher's top speed to a lob of _LOB_TIME.
_SCAN_POINTS = 10
_LOB_TIME = 1.6
#: Newton iterations per stage; the coarse stage converges quadratically, the chord steps gain 1-4
#: digits each (more for serves without spin, whose coarse Jacobian is closer to the reference one).
_NEWTON_ITERATIONS = 8
#: Convergence of the shooting [m] on the bounce y and the crossing x, z.
_SOLVE_TOL = 1e-8
#: The coarse Newton stage stops at this miss [m]; the coarse copy and the reference model differ
#: by about 5e-7 m, so the reference model's chord steps take over from there.
_COARSE_TOL = 1e-6
#: The guess stage's tolerance [m] on the bounce y, and its secant budget per launch speed.
_GUESS_TOL = 1e-3
_SECANT_ITERATIONS = 12


# Spin ----------------------------------------------------------------------------------------------

class SpinKind(enum.Enum):
    """The kind of spin a serve carries (see the module docstring for the axes)."""

    NONE = "none"
    TOP = "top"
    BACK = "back"
    SIDE = "side"


def spin_vector(kind: SpinKind, rate: float, heading_W: np.ndarray) -> np.ndarray:
    """Angular velocity w_WBall [rad/s] of a serve with the given spin.

    Parameters
    ----------
    kind : SpinKind
    rate : float
        Spin rate [rad/s]; non-negative for top and back spin, signed for sidespin (positive is
        counter-clockwise seen from above).
    heading_W : (2,) or (3,) array
        The serve's horizontal direction in W (only x and y are used).

    Returns
    -------
    (3,) array
        w_WBall in W.
    """
    if kind is SpinKind.NONE:
        return np.zeros(3)
    if kind is SpinKind.SIDE:
        return rate * _Z_W
    h = np.array([heading_W[0], heading_W[1], 0.0], dtype=float)
    n = float(np.linalg.norm(h))
    if not n > 0.0:
        raise ServeError(f"spin_vector: heading {heading_W!r} has no horizontal direction")
    axis = np.cross(_Z_W, h / n)    # for h = +y: -x
    return (rate if kind is SpinKind.TOP else -rate) * axis


# The pure solver -----------------------------------------------------------------------------------

@dataclass(frozen=True)
class ServeChecks:
    """Validation thresholds of a solved serve. Units: metres and seconds.

    net_clearance: the ball's centre must pass the net plane at least this far above net_top_z +
        ball radius (2 cm: a serve that grazes the net is a let, not a serve).
    table_margin: the bounce point (ball centre) must lie this far inside the table's edges and
        the net line (2 cm: an edge ball bounces unpredictably).
    tolerance: largest accepted miss of the requested crossing point and bounce y (1 mm; the
        solver normally stops below 1e-8 m, this only bounds a shooting that stalls).
    max_speed: the launcher's top speed [m/s] (15 m/s: faster than any ball-gun serve needs; a
        faster solution means the request is out of reach).
    horizon: longest flight [s] searched for the bounce and the crossing.
    """

    net_clearance: float = 0.02
    table_margin: float = 0.02
    tolerance: float = 1e-3
    max_speed: float = 15.0
    horizon: float = 3.0

    def __post_init__(self) -> None:
        require_nonnegative("ServeChecks", net_clearance=self.net_clearance,
                            table_margin=self.table_margin)
        require_positive("ServeChecks", tolerance=self.tolerance, max_speed=self.max_speed,
                         horizon=self.horizon)


@dataclass(frozen=True)
class ServeSolution:
    """A solved serve: the launch state and the full model's prediction of its flight.

    Attributes
    ----------
    launch : BallState
        At the launch time t0: p = p_WLaunch, v = the solved v_WLaunch, w = w_WBall. SI, frame W.
    p_WBounce : (3,) array
        Ball centre at the (first) bounce on the robot's half [m]; t_bounce its time [s].
    p_WNet : (3,) array
        Ball centre where it crosses the net plane y = y_net [m].
    p_WCross, v_WCross : (3,) arrays
        Ball centre [m] and velocity [m/s] where it crosses the end plane y = y_robot_end; t_cross
        its time [s].
    crossing_error : float
        |p_WCross - requested crossing| [m], from the validating flight.
    flights : float
        Ball-model flights the solve spent, coarse and reference (a descent-only flight of the
        search counts as half); about 40 for a typical serve, 2-3 of them with the reference model.
    """

    launch: BallState
    p_WBounce: np.ndarray
    t_bounce: float
    p_WNet: np.ndarray
    p_WCross: np.ndarray
    v_WCross: np.ndarray
    t_cross: float
    crossing_error: float
    flights: float


def solve_serve(p_WLaunch: np.ndarray, target_xz_W: tuple[float, float], y_WBounce: float,
                w_WBall: np.ndarray | None = None, *, model: BallModel,
                checks: ServeChecks = ServeChecks(), t0: float = 0.0) -> ServeSolution:
    """The launch velocity that flies the ball through a bounce at y_WBounce and a target crossing.

    Shooting with the reference model: the unknown is v_WLaunch (3), the equations are the bounce's y
    and the end-plane crossing's x and z (3). The residual flies the ball with `model` over an
    unbounded table plane (no net, no table edges) so that it is smooth in v_WLaunch: free flight to
    the plane z = table_top_z + radius, the model's table impact law there, free flight to the end
    plane. Over the table's interior that is exactly what the full model does (same steps, same
    crossing search), so the reference stage flies the full model (table and net boxes, floor)
    instead and each of its flights also validates the serve.

    Stages: (1) the launch direction and speed along the straight heading that bounce at y_WBounce
    and cross at the requested height, by one-dimensional bracketed solves with a copy of the model
    at a coarse integration step (`_planar_guesses`; several if several exist, flattest first);
    (2) Newton on all three components with that coarse copy (a forward-difference Jacobian;
    sidespin bends the path off the straight heading); (3) chord steps with the full reference
    model reusing the coarse Jacobian, until the bounce y and the crossing x, z are met to 1e-8 m,
    each flight checked by `_validate` (speed, net clearance, one bounce inside the robot's half).
    The first candidate that validates is returned. (scipy's `root` / `least_squares` on the three
    velocity components from a drag-free guess were tried first: they stall where the flat serve
    and the lob to the same bounce fold into each other, and spend 3 flights per Jacobian where
    stage 3 spends none.)

    Parameters
    ----------
    p_WLaunch : (3,) array
        Launch position [m]; on the opponent's side (y < y_net) and above the table plane.
    target_xz_W : (2,) floats
        x and z [m] in W of the requested crossing of the end plane y = y_robot_end.
    y_WBounce : float
        Requested y [m] of the bounce on the robot's half.
    w_WBall : (3,) array, optional
        Spin [rad/s]; the model flies it with Magnus only if its BallParams has magnus on.
    model : BallModel
        The reference model (its max_step is the reference integration step).
    checks : ServeChecks
    t0 : float
        Launch time [s].

    Returns
    -------
    ServeSolution

    Raises
    ------
    ServeError
        Naming the requested value and why it cannot be served.
    """
    scene = model.scene
    r = model.ball.radius
    p_WLaunch = np.asarray(p_WLaunch, dtype=float).reshape(3)
    w = np.zeros(3) if w_WBall is None else np.asarray(w_WBall, dtype=float).reshape(3)
    x_t, z_t = (float(target_xz_W[0]), float(target_xz_W[1]))
    y_b = float(y_WBounce)
    what = (f"serve to the end-plane crossing (x={x_t:.4f}, z={z_t:.4f}) m with the bounce at "
            f"y={y_b:.4f} m")
    z_contact = scene.table_top_z + r
    if not p_WLaunch[1] < scene.y_net:
        raise ServeError(f"{what}: the launch position y={p_WLaunch[1]:.4f} m is not on the "
                         f"opponent's side (y < y_net = {scene.y_net:.4f} m)")
    if not p_WLaunch[2] > z_contact:
        raise ServeError(f"{what}: the launch position z={p_WLaunch[2]:.4f} m is not above the "
                         f"table (z > {z_contact:.4f} m)")
    if not scene.y_net < y_b < scene.y_robot_end:
        raise ServeError(f"{what}: the bounce y={y_b:.4f} m is not on the robot's half "
                         f"({scene.y_net:.4f}, {scene.y_robot_end:.4f}) m")
    if not z_t > scene.table_top_z + r:
        raise ServeError(f"{what}: the crossing z={z_t:.4f} m is not above the table top plus "
                         f"the ball radius ({scene.table_top_z + r:.4f} m)")
    target = np.array([y_b, x_t, z_t])
    coarse = BallModel(model.ball, model.impacts, scene, max_step=max(model.max_step, _COARSE_STEP))
    flights = [0]

    def residual(flight_model, v):
        flights[0] += 1
        return _residual(flight_model, t0, p_WLaunch, v, w, z_contact, checks.horizon) - target

    heading = np.array([x_t - p_WLaunch[0], scene.y_robot_end - p_WLaunch[1]])
    heading /= np.linalg.norm(heading)
    failures = []
    for v_guess in _planar_guesses(coarse, t0, p_WLaunch, heading, w, z_contact, y_b, z_t,
                                   checks, flights):
        # Stage 2: Newton on all three components with the coarse model (sidespin curves the path
        # off the straight heading the guess assumed).
        v = v_guess
        err = residual(coarse, v)
        err_guess = float(np.max(np.abs(err)))
        jac = _jacobian(lambda u: residual(coarse, u), v, err)
        for _ in range(_NEWTON_ITERATIONS):
            if np.max(np.abs(err)) < _COARSE_TOL:
                break
            v = v - _solve(jac, err)
            err_next = residual(coarse, v)
            if np.max(np.abs(err_next)) > 0.1 * np.max(np.abs(err)):
                jac = _jacobian(lambda u: residual(coarse, u), v, err_next)  # slow: refresh
            err = err_next
        if not np.max(np.abs(err)) < _COARSE_TOL:
            failures.append(f"Newton from v_WLaunch={np.round(v_guess, 3).tolist()} m/s (miss "
                            f"{err_guess:.2e} m) did not converge (last miss "
                            f"{np.max(np.abs(err)):.2e} m)")
            continue
        # Stage 3: chord steps with the reference model, reusing the coarse Jacobian. Each step
        # flies the full model (table and net boxes, floor), which over the table's interior gives
        # the same bounce and crossing as the residual, so the flight that checks convergence also
        # validates the serve.
        try:
            for _ in range(_NEWTON_ITERATIONS):
                flights[0] += 1
                sol, err = _validate(model, BallState.make(t0, p_WLaunch, v, w), target, checks,
                                     flights[0])
                if np.max(np.abs(err)) < _SOLVE_TOL:
                    return sol
                v = v - _solve(jac, err)
        except _Invalid as e:
            failures.append(str(e))
            continue
        miss = float(np.max(np.abs(err)))
        if miss <= checks.tolerance:
            return sol
        failures.append(f"the shooting from v_WLaunch={np.round(v_guess, 3).tolist()} m/s did "
                        f"not converge: it misses by {miss:.2e} m (tolerance {checks.tolerance} m)")
    if not failures:
        failures.append(
            f"out of reach; no launch speed up to {checks.max_speed} m/s from p_WLaunch="
            f"{np.round(p_WLaunch, 4).tolist()} m that bounces there crosses the end plane at that "
            "height (bounces far from the end line allow only low crossings, near ones high ones)")
    raise ServeError(f"{what}: " + "; ".join(failures))


class _Invalid(Exception):
    """A solved launch state that is not the requested serve; solve_serve turns it into ServeError."""


def _solve(jac: np.ndarray, err: np.ndarray) -> np.ndarray:
    try:
        return np.linalg.solve(jac, err)
    except np.linalg.LinAlgError:
        return np.linalg.lstsq(jac, err, rcond=None)[0]


def _jacobian(f, v: np.ndarray, f0: np.ndarray, step: float = 1e-6) -> np.ndarray:
    """Forward-difference Jacobian of f at v, shape (3, 3); step in m/s."""
    jac = np.empty((3, 3))
    for k in range(3):
        dv = np.zeros(3)
        dv[k] = step
        jac[:, k] = (f(v + dv) - f0) / step
    return jac


def _fall(model: BallModel, t0: float, p: np.ndarray, v: np.ndarray, w: np.ndarray,
          z_contact: float, horizon: float) -> BallState | None:
    """The state where the ball first comes down to the table plane z = z_contact, or None."""
    res = model.simulate(BallState.make(t0, p, v, w), t0 + horizon, surfaces=(),
                         planes=(PlaneCrossing("bounce", 2, z_contact),), stop_on=("bounce",))
    return res.final if res.stopped_by == "bounce" else None


def _residual(model: BallModel, t0: float, p: np.ndarray, v: np.ndarray, w: np.ndarray,
              z_contact: float, horizon: float) -> np.ndarray:
    """(y of the bounce, x and z of the end-plane crossing) over an unbounded table plane, shape (3,).

    Flies the ball with `model` (no surfaces) down to the plane z = table_top_z + radius, applies the
    model's table impact law there (normal +z), and flies on to the end plane y = y_robot_end. Over
    the table's interior that is exactly what the full model does, and it is smooth in v. A flight
    that never comes down, or never reaches the end plane after the bounce, returns 100 m entries.
    """
    scene = model.scene
    b = _fall(model, t0, p, v, w, z_contact, horizon)
    if b is None:
        return np.array([1e2, 1e2, 1e2])
    v_after, w_after = surface_impact(b.v, b.w, _Z_W, model.impacts.table, model.impacts.law,
                                      model.ball)
    rise = model.simulate(BallState.make(b.t, b.p, v_after, w_after), b.t + horizon, surfaces=(),
                          planes=(PlaneCrossing("end", 1, scene.y_robot_end),), stop_on=("end",))
    if rise.stopped_by != "end":
        return np.array([b.p[1], 1e2, -1e2])
    c = rise.final
    return np.array([b.p[1], c.p[0], c.p[2]])


def _planar_guesses(model: BallModel, t0: float, p0: np.ndarray, heading: np.ndarray,
                    w: np.ndarray, z_contact: float, y_b: float, z_t: float, checks: ServeChecks,
                    flights: list[float]):
    """Launch velocities along the straight heading that bounce at y_b and cross at height z_t.

    Yields them flattest (shortest flight to the bounce) first. Without sidespin the ball's
    horizontal path is the straight line from the launcher to the target (drag is along the
    velocity, topspin's Magnus force lies in the vertical plane of the path, the bounce keeps the
    horizontal direction), so only the launch's direction in that vertical plane and its speed are
    unknown. For a fixed direction the bounce moves monotonically further with the speed, which
    secant steps solve; the direction is parameterised by the drag-free flight time T1 to the
    bounce (log-spaced from the launcher's top speed to a slow lob), the crossing height is scanned
    along it, and every sign change of (height - z_t) is refined with brentq; last, a bounded
    maximisation (minimisation) inside each scanned maximum below (minimum above) the target finds
    pairs of solutions that hide between two scan points near the highest (lowest) crossing a
    bounce allows. This reduces the search to robust one-dimensional solves; the fold that makes a
    direct three-dimensional Newton stall (the flat serve and the lob to the same bounce) never
    appears.
    """
    g = model.ball.gravity
    vmax = checks.max_speed
    d_h = (y_b - p0[1]) / heading[1]          # horizontal distance to the bounce [m]
    d_z = z_contact - p0[2]                   # drop to the table plane [m], < 0

    def direction(t1):
        """Unit launch direction and speed of the drag-free serve reaching the bounce after t1."""
        v = np.array([d_h / t1 * heading[0], d_h / t1 * heading[1], d_z / t1 + 0.5 * g * t1])
        speed = float(np.linalg.norm(v))
        return v / speed, speed

    def bounce_miss(u, speed):
        flights[0] += 0.5   # half a flight: only the descent is flown
        b = _fall(model, t0, p0, speed * u, w, z_contact, checks.horizon)
        return (b.p[1] if b is not None else 1e2) - y_b

    def speed_for_bounce(u, s_a):
        # Secant steps from the drag-free speed (drag makes the ball fall short: start a bit above).
        s_a = min(s_a, vmax)
        s_b = min(1.05 * s_a, vmax) if s_a < vmax else 0.95 * vmax
        f_a, f_b = bounce_miss(u, s_a), bounce_miss(u, s_b)
        for _ in range(_SECANT_ITERATIONS):
            if abs(f_b) < _GUESS_TOL:
                return s_b
            if f_b == f_a:
                return None
            s_c = s_b - f_b * (s_b - s_a) / (f_b - f_a)
            if s_c > vmax:
                if s_b == vmax:
                    return None   # short of the bounce even at top speed
                s_c = vmax
            s_c = max(s_c, 0.5 * s_b)
            s_a, f_a = s_b, f_b
            s_b, f_b = s_c, bounce_miss(u, s_c)
        return None

    def height_miss(t1):
        u, speed = direction(t1)
        speed = speed_for_bounce(u, 1.05 * speed)
        if speed is None:
            return None, None
        flights[0] += 1
        v = speed * u
        return _residual(model, t0, p0, v, w, z_contact, checks.horizon)[2] - z_t, v

    def root(t_a, f_a, t_b, f_b):
        try:
            t1 = brentq(lambda t: _unreachable_is_error(height_miss(t)[0]), t_a, t_b, xtol=2e-3)
        except _Unreachable:
            t1 = t_a if abs(f_a) < abs(f_b) else t_b
        return height_miss(t1)[1]

    t1_grid = np.geomspace(d_h / vmax, _LOB_TIME, _SCAN_POINTS)
    scan = [height_miss(t1_grid[0])[0]]
    for k in range(1, len(t1_grid)):
        scan.append(height_miss(t1_grid[k])[0])
        f_a, f_b = scan[k - 1], scan[k]
        if f_a is not None and f_b is not None and (f_a > 0.0) != (f_b > 0.0):
            v = root(t1_grid[k - 1], f_a, t1_grid[k], f_b)
            if v is not None:
                yield v
    # Two solutions close together (near the highest or lowest crossing a bounce allows) can hide
    # between two scan points: look inside each scanned extremum on the wrong side of the target.
    for k in range(1, len(t1_grid) - 1):
        f_a, f, f_b = scan[k - 1], scan[k], scan[k + 1]
        if f_a is None or f is None or f_b is None:
            continue
        sign = 1.0 if f < 0.0 else -1.0         # a maximum below the target, or a minimum above
        if not (sign * f >= sign * f_a and sign * f >= sign * f_b):
            continue
        ext = minimize_scalar(lambda t: -sign * _inf_if_none(height_miss(t)[0], sign),
                              bounds=(t1_grid[k - 1], t1_grid[k + 1]), method="bounded",
                              options={"xatol": 2e-3})
        f_ext = -sign * ext.fun
        if not sign * f_ext > 0.0:
            continue
        for t_a, fa, t_b, fb in ((t1_grid[k - 1], f_a, ext.x, f_ext), (ext.x, f_ext,
                                                                         t1_grid[k + 1], f_b)):
            v = root(t_a, fa, t_b, fb)
            if v is not None:
                yield v


def _inf_if_none(x, sign):
    return -sign * np.inf if x is None else x


class _Unreachable(Exception):
    """A direction inside a bracket whose bounce cannot be reached (only with exotic spin)."""


def _unreachable_is_error(x):
    if x is None:
        raise _Unreachable
    return x


def _validate(model: BallModel, launch: BallState, target: np.ndarray, checks: ServeChecks,
              flights: float) -> tuple[ServeSolution, np.ndarray]:
    """Flies the launch state with the full model and checks it is a serve of the requested kind.

    Returns the solution and its miss (bounce y, crossing x, crossing z) - target, shape (3,) [m];
    raises _Invalid, naming the launch velocity, if the flight is not a serve: too fast, hits the
    net or misses the table, clears the net by less than the clearance, bounces outside the robot's
    half or more than once, or never crosses the end plane.
    """
    scene = model.scene
    r = model.ball.radius
    speed = float(np.linalg.norm(launch.v))
    v_txt = np.round(launch.v, 3).tolist()
    if speed > checks.max_speed:
        raise _Invalid(f"it needs a launch speed of {speed:.2f} m/s (v_WLaunch={v_txt}), above "
                       f"the launcher's maximum {checks.max_speed} m/s")
    res = model.simulate(launch, launch.t + checks.horizon,
                         planes=(PlaneCrossing("net", 1, scene.y_net),
                                 PlaneCrossing("end", 1, scene.y_robot_end)),
                         stop_on=("end", "floor"))
    net = next((c for c in res.crossings if c.name == "net"), None)
    end = next((c for c in res.crossings if c.name == "end"), None)
    impacts = [i for i in res.impacts if end is None or i.t <= end.t]
    if impacts and impacts[0].surface == "net":
        raise _Invalid(f"v_WLaunch={v_txt} m/s hits the net at "
                       f"p={np.round(impacts[0].p, 3).tolist()} m")
    if not impacts or impacts[0].surface != "table":
        where = (f"hits the {impacts[0].surface} at p={np.round(impacts[0].p, 3).tolist()} m"
                 if impacts else "does not land before the end plane")
        raise _Invalid(f"v_WLaunch={v_txt} m/s misses the table: it {where}")
    bounce = impacts[0]
    if net is None or net.t > bounce.t:
        raise _Invalid(f"v_WLaunch={v_txt} m/s bounces at y={bounce.p[1]:.4f} m before the net")
    z_min = scene.net_top_z + r + checks.net_clearance
    if net.p[2] < z_min:
        raise _Invalid(f"v_WLaunch={v_txt} m/s passes the net at z={net.p[2]:.4f} m, below "
                       f"net top + radius + clearance = {z_min:.4f} m")
    if not scene.on_robot_half(bounce.p, margin=checks.table_margin):
        raise _Invalid(f"v_WLaunch={v_txt} m/s bounces at "
                       f"(x={bounce.p[0]:.4f}, y={bounce.p[1]:.4f}) m, not "
                       f"{checks.table_margin} m inside the robot's half")
    if len(impacts) > 1:
        raise _Invalid(f"v_WLaunch={v_txt} m/s bounces {len(impacts)} times "
                       f"({', '.join(i.surface for i in impacts)}) before the end plane")
    if end is None:
        raise _Invalid(f"v_WLaunch={v_txt} m/s never crosses the end plane "
                       f"y={scene.y_robot_end:.4f} m within {checks.horizon} s")
    err = np.array([bounce.p[1], end.p[0], end.p[2]]) - target
    sol = ServeSolution(launch=launch, p_WBounce=bounce.p.copy(), t_bounce=bounce.t,
                        p_WNet=net.p.copy(), p_WCross=end.p.copy(), v_WCross=end.v.copy(),
                        t_cross=end.t, crossing_error=float(math.hypot(err[1], err[2])),
                        flights=flights)
    return sol, err


# The launcher's configuration ----------------------------------------------------------------------

class ServeMode(enum.Enum):
    """Where serves go: the thesis's random and fixed/oscillating launchers, or measured states."""

    RANDOM = "random"            # uniform over the target area and the bounce range (thesis 2.4.1)
    FIXED = "fixed"              # always the area's centre (thesis Fig. 3.8a)
    OSCILLATING = "oscillating"  # sweeps the area's width sinusoidally (thesis Fig. 3.8b)
    REPLAY = "replay"            # measured ball states from a file (replay.py)


class PeriodUnit(enum.Enum):
    """Unit of the oscillating launcher's period."""

    SERVES = "serves"
    SECONDS = "seconds"


@dataclass(frozen=True)
class LauncherConfig:
    """The ball launcher. Lengths in metres, times in seconds, spin in rad/s.

    Launcher position (the MPI lab's ball gun: behind the opponent's end line, low over the table,
    on the table's centre line):
      launcher_x: x of the launch point [m] (0).
      launcher_distance: how far behind the opponent's end line [m] (0.2).
      launcher_height: height of the launch point above the playing surface [m] (0.25, within the
        gun's 0.15-0.3 m).

    Where the serves go, at the robot's end plane y = y_robot_end:
      target_center: (x [m], height above the playing surface [m]) of the target area's centre,
        (0, 0.45).
      target_size: (width along x, height along z) [m] of the area; (2.0, 0.75) is the thesis's
        biomimetic player's (section 2.4.1), chapter 3 uses (1.1, 0.3) (section 3.3.3).
      bounce_distance: (min, max) distance [m] of the bounce on the robot's half before the robot's
        end line, (0.2, 0.9). The bounce makes the launch solve square (module docstring). With the
        thesis's drag and impact coefficients a serve that bounces d before the end line crosses
        it at most about 0.9 m (d = 0.5) / 0.35 m (d = 0.8) / 0.17 m (d = 1.0) high (ball centre
        above the surface), and from a launcher at x = 0 only bounces at d >= 0.76 m reach
        x = +-1 m while staying on the table, so parts of the thesis's 2 m x 0.75 m area (its
        high outer corners) cannot be served at all: random mode redraws those (see `Launcher`);
        with the defaults about one request in five is redrawn (25 in a seeded batch of 100
        serves; 8 for the chapter-3 area).

    Modes:
      mode: ServeMode (random).
      oscillation_period, oscillation_unit: period of the oscillating launcher's sweep, in serves
        or seconds (10 serves).
      replay: ReplayConfig, required in replay mode.

    Spin (module docstring for the axes; Magnus lift is switched on for the solve and the
    prediction whenever a serve has spin):
      spin: SpinKind (none); spin_rate: rad/s (0; >= 0 for top and back spin, signed for side).

    Timing and randomness:
      start_time: launch time of the first serve [s] (0.5: lets the world settle).
      serve_interval: (min, max) time [s] between launches, drawn uniformly (2-4 s: the thesis's
        "random times"; long enough for a stroke of about 1 s and the return to rest).
      seed: seeds every random draw; the same seed gives the same serves.
      max_redraws: how many unservable random requests in a row are redrawn before the launcher
        gives up with a ServeError (50).
      checks: ServeChecks, the thresholds a solved serve must meet.
    """

    mode: ServeMode = ServeMode.RANDOM
    launcher_x: float = 0.0
    launcher_distance: float = 0.2
    launcher_height: float = 0.25
    target_center: tuple[float, float] = (0.0, 0.45)
    target_size: tuple[float, float] = (2.0, 0.75)
    bounce_distance: tuple[float, float] = (0.2, 0.9)
    oscillation_period: float = 10.0
    oscillation_unit: PeriodUnit = PeriodUnit.SERVES
    spin: SpinKind = SpinKind.NONE
    spin_rate: float = 0.0
    start_time: float = 0.5
    serve_interval: tuple[float, float] = (2.0, 4.0)
    seed: int = 0
    max_redraws: int = 50
    checks: ServeChecks = field(default_factory=ServeChecks)
    replay: ReplayConfig | None = None

    def __post_init__(self) -> None:
        owner = "LauncherConfig"
        if not math.isfinite(self.launcher_x):
            raise ConfigError(f"{owner}.launcher_x must be finite, got {self.launcher_x!r}")
        require_nonnegative(owner, launcher_distance=self.launcher_distance,
                            start_time=self.start_time)
        require_positive(owner, launcher_height=self.launcher_height,
                         oscillation_period=self.oscillation_period)
        cx, cz = self.target_center
        width, height = self.target_size
        if not (math.isfinite(cx) and math.isfinite(cz)):
            raise ConfigError(f"{owner}.target_center must be finite, got {self.target_center!r}")
        require_nonnegative(owner, **{"target_size[0] (width)": width,
                                      "target_size[1] (height)": height})
        if not cz - 0.5 * height > 0.0:
            raise ConfigError(
                f"{owner}: the target area's bottom, target_center[1] - target_size[1] / 2 = "
                f"{cz - 0.5 * height:.4f} m, must lie above the playing surface (> 0)")
        lo, hi = self.bounce_distance
        require_positive(owner, **{"bounce_distance[0]": lo, "bounce_distance[1]": hi})
        if lo > hi:
            raise ConfigError(f"{owner}.bounce_distance must be (min, max) with min <= max, "
                              f"got {self.bounce_distance!r}")
        lo, hi = self.serve_interval
        require_positive(owner, **{"serve_interval[0]": lo, "serve_interval[1]": hi})
        if lo > hi:
            raise ConfigError(f"{owner}.serve_interval must be (min, max) with min <= max, "
                              f"got {self.serve_interval!r}")
        if not math.isfinite(self.spin_rate):
            raise ConfigError(f"{owner}.spin_rate must be finite, got {self.spin_rate!r}")
        if self.spin is SpinKind.NONE and self.spin_rate != 0.0:
            raise ConfigError(f"{owner}.spin_rate is {self.spin_rate!r} rad/s but spin is 'none'; "
                              "set spin to 'top', 'back' or 'side'")
        if self.spin in (SpinKind.TOP, SpinKind.BACK) and self.spin_rate < 0.0:
            raise ConfigError(f"{owner}.spin_rate must be >= 0 for {self.spin.value}spin, got "
                              f"{self.spin_rate!r} (use the other kind for the opposite spin)")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ConfigError(f"{owner}.seed must be a non-negative integer, got {self.seed!r}")
        if (isinstance(self.max_redraws, bool) or not isinstance(self.max_redraws, int)
                or self.max_redraws < 0):
            raise ConfigError(f"{owner}.max_redraws must be a non-negative integer, got "
                              f"{self.max_redraws!r}")
        if self.mode is ServeMode.REPLAY and self.replay is None:
            raise ConfigError(f"{owner}: mode 'replay' needs a replay section (ReplayConfig) "
                              "naming the file of measured ball states")


# Serves --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Serve:
    """One serve: when the ball leaves the launcher, its state then, and where it will go.

    The world sets the ball to `launch` at `t_launch`; everything else is the reference model's
    prediction, for evaluation and tests. Frame W, SI units; arrays have shape (3,).

    Attributes
    ----------
    index : int
        0, 1, 2, ... in launch order.
    t_launch : float
        Launch time [s]; equals launch.t.
    launch : BallState
        p = p_WLaunch, v = v_WLaunch, w = w_WBall at t_launch.
    mode : ServeMode
    p_WTarget : (3,) array or None
        The requested crossing of the end plane (x, y_robot_end, z); None for replayed states.
    bounce_distance : float or None
        The requested bounce, in metres before the robot's end line; None for replayed states.
    p_WBounce, t_bounce
        The predicted (first) bounce on the robot's half.
    p_WCross, v_WCross, t_cross
        The predicted crossing of the robot's end plane y = y_robot_end.
    magnus : bool
        Whether the prediction flew the spin with Magnus lift; a world without it sees the same
        launch state land elsewhere if the serve spins.
    record_id : int, str or None
        The measured state's id (replay), else None.
    redraws : int
        Unservable random requests redrawn before this one (see Launcher.rejected).
    """

    index: int
    t_launch: float
    launch: BallState
    mode: ServeMode
    p_WTarget: np.ndarray | None
    bounce_distance: float | None
    p_WBounce: np.ndarray
    t_bounce: float
    p_WCross: np.ndarray
    v_WCross: np.ndarray
    t_cross: float
    magnus: bool
    record_id: int | str | None = None
    redraws: int = 0


class Launcher:
    """A seeded ball launcher: the reproducible sequence of `Serve` records a LauncherConfig asks for.

    Serve k is launched at start_time + (sum of k intervals drawn from serve_interval). Its target:
      * random: (x, height) uniform over the target area and the bounce distance uniform over the
        part of bounce_distance from which a straight path still bounces inside the table (a wide
        target needs a bounce far from the end line); a request that cannot be served (out of reach,
        net, table) is redrawn and reported in `rejected`, so the serves are uniform over the
        servable part of the area. More than max_redraws in a row raise ServeError;
      * fixed: the area's centre, bouncing at the middle of that bounce range;
      * oscillating: x = centre + width / 2 sin(2 pi phase), phase = k / period (serves) or
        t_launch / period (seconds), the centre's height, the middle of that bounce range; an
        unservable sweep point raises ServeError;
      * replay: the measured states in file order (or a seeded shuffle), screened with the model as
        they are reached; the unseeable ones are reported in `rejected`.

    Randomness: two streams spawned from the seed, one for the launch times and one for the
    targets (or the replay order), so redraws never shift the launch times. The same seed gives the
    same serves, however they are requested (`serves(n)` returns a prefix of the same sequence).

    Serves are solved at t = 0 and shifted to their launch time (the flight is time-invariant);
    solutions are cached by request, so the fixed launcher solves once.

    Parameters
    ----------
    config : LauncherConfig
    scene, ball, impacts :
        The world's table geometry, ball constants and impact laws (defaults: thesis); the
        launcher flies its serves with BallModel(ball, impacts, scene), with Magnus lift switched on
        if the config's serves spin (or, in replay mode, if ReplayConfig.magnus asks for it).
    """

    def __init__(self, config: LauncherConfig, *, scene: SceneConfig | None = None,
                 ball: BallParams | None = None, impacts: ImpactConfig | None = None):
        self.config = config
        self.scene = scene or SceneConfig()
        ball = ball or BallParams()
        replaying = config.mode is ServeMode.REPLAY
        magnus = ball.magnus or (config.replay.magnus if replaying
                                 else config.spin is not SpinKind.NONE)
        self.model = BallModel(dataclasses.replace(ball, magnus=magnus), impacts, self.scene)
        s = self.scene
        self.p_WLaunch = np.array([config.launcher_x,
                                   s.y_opponent_end - config.launcher_distance,
                                   s.table_top_z + config.launcher_height])
        if not replaying:
            self._check_geometry()
        times_seed, targets_seed = np.random.SeedSequence(config.seed).spawn(2)
        self._times_rng = np.random.default_rng(times_seed)
        self._targets_rng = np.random.default_rng(targets_seed)
        self._serves: list[Serve] = []
        self._rejected: list[Rejected] = []
        self._times = [config.start_time]
        self._cache: dict[tuple[float, float, float], ServeSolution] = {}
        if replaying:
            self._states = load_measured_states(config.replay.path)
            self._order = (self._targets_rng.permutation(len(self._states)) if config.replay.shuffle
                           else np.arange(len(self._states)))
            self._screened: dict[int, ReplayedState | Rejected] = {}
            self._cursor = 0   # next position in _order

    # Public interface --------------------------------------------------------------------------
    @property
    def rejected(self) -> list[Rejected]:
        """(id, reason) of everything not served so far: replay records the robot can never see (id
        is the record's id), or unservable random requests (id is the index of the serve that was
        redrawn)."""
        return list(self._rejected)

    def serves(self, n: int) -> list[Serve]:
        """The first n serves (computed on demand, cached).

        Raises
        ------
        ServeError
            If a serve cannot be solved, or a replay file without `cycle` has fewer than n servable
            states.
        """
        while len(self._serves) < n:
            self._serves.append(self._make_serve(len(self._serves)))
        return self._serves[:n]

    def __iter__(self) -> Iterator[Serve]:
        """All serves in order; endless except for a replay without `cycle`."""
        k = 0
        while True:
            try:
                yield self.serves(k + 1)[k]
            except _Exhausted:
                return
            k += 1

    # Geometry ----------------------------------------------------------------------------------
    def _check_geometry(self) -> None:
        c, s = self.config, self.scene
        half = 0.5 * s.table_length
        lo, hi = c.bounce_distance
        m = c.checks.table_margin
        if not (m < lo and hi < half - m):
            raise ConfigError(
                f"LauncherConfig.bounce_distance {c.bounce_distance!r} m must lie inside the robot's "
                f"half, between {m} and {half - m:.4f} m before its end line (table_margin "
                f"{m} m from the end line and the net)")

    def bounce_range(self, x_target: float) -> tuple[float, float] | None:
        """The part of bounce_distance from which a serve to x_target still bounces on the table.

        The serve's horizontal path is the straight line from the launcher to (x_target,
        y_robot_end) (exact without sidespin, see `_planar_guesses`); at the bounce it must lie
        table_margin inside the side lines. Returns (min, max) in metres before the end line, or None
        if no bounce distance in the range keeps it on the table.
        """
        c, s = self.config, self.scene
        x0, y0 = self.p_WLaunch[0], self.p_WLaunch[1]
        length = s.y_robot_end - y0           # launcher -> end line along y
        a = 0.5 * s.table_width - c.checks.table_margin
        dx = x_target - x0
        if abs(dx) < 1e-12:
            if abs(x0) > a:
                return None
            f_lo, f_hi = -np.inf, np.inf
        else:
            f_lo, f_hi = sorted(((-a - x0) / dx, (a - x0) / dx))
        # Fraction f of the way along the path at the bounce: d = (1 - f) length.
        lo = max(c.bounce_distance[0], (1.0 - f_hi) * length)
        hi = min(c.bounce_distance[1], (1.0 - f_lo) * length)
        return (lo, hi) if lo <= hi else None

    # Serving -----------------------------------------------------------------------------------
    def _launch_time(self, k: int) -> float:
        """Launch time of serve k, drawn once: a serve that failed and is asked again keeps it."""
        lo, hi = self.config.serve_interval
        while len(self._times) <= k:
            self._times.append(self._times[-1] + float(self._times_rng.uniform(lo, hi)))
        return self._times[k]

    def _make_serve(self, k: int) -> Serve:
        mode = self.config.mode
        if mode is ServeMode.REPLAY:
            return self._replay_serve(k)
        t = self._launch_time(k)
        c = self.config
        cx, cz = c.target_center
        width, height = c.target_size
        if mode is ServeMode.RANDOM:
            redraws = 0
            while True:
                u = self._targets_rng.uniform(size=3)
                x = cx + (u[0] - 0.5) * width
                z = cz + (u[1] - 0.5) * height
                rng = self.bounce_range(x)
                try:
                    if rng is None:
                        raise ServeError(self._no_bounce_message(x, z))
                    d = rng[0] + u[2] * (rng[1] - rng[0])
                    return self._solved_serve(k, t, x, z, d, redraws)
                except ServeError as e:
                    self._rejected.append(Rejected(k, str(e)))
                    redraws += 1
                    if redraws > c.max_redraws:
                        raise ServeError(
                            f"serve {k}: {redraws} random requests in a row could not be served "
                            f"(max_redraws={c.max_redraws}); is the target area {c.target_size} m "
                            f"at {c.target_center} m reachable with bounce_distance "
                            f"{c.bounce_distance} m? Last: {e}") from None
        if mode is ServeMode.FIXED:
            x = cx
        else:
            unit = t if c.oscillation_unit is PeriodUnit.SECONDS else float(k)
            phase = math.fmod(unit, c.oscillation_period) / c.oscillation_period
            x = cx + 0.5 * width * math.sin(2.0 * math.pi * phase)
        rng = self.bounce_range(x)
        if rng is None:
            raise ServeError(f"serve {k}: " + self._no_bounce_message(x, cz))
        return self._solved_serve(k, t, x, cz, 0.5 * (rng[0] + rng[1]), 0)

    def _no_bounce_message(self, x: float, z: float) -> str:
        return (f"serve to the end-plane crossing (x={x:.4f}, height {z:.4f}) m: no bounce distance "
                f"in {self.config.bounce_distance} m keeps its straight path from the launcher at "
                f"x={self.p_WLaunch[0]:.4f} m on the table")

    def _solved_serve(self, k: int, t: float, x: float, height: float, d: float,
                      redraws: int) -> Serve:
        c, s = self.config, self.scene
        z = s.table_top_z + height
        key = (x, z, d)
        sol = self._cache.get(key)   # random requests never repeat: only fixed/oscillating cache
        if sol is None:
            heading = np.array([x - self.p_WLaunch[0], s.y_robot_end - self.p_WLaunch[1]])
            w = spin_vector(c.spin, c.spin_rate, heading)
            sol = solve_serve(self.p_WLaunch, (x, z), s.y_robot_end - d, w, model=self.model,
                              checks=c.checks, t0=0.0)
            if c.mode is not ServeMode.RANDOM:
                self._cache[key] = sol
        launch = sol.launch
        return Serve(index=k, t_launch=t, launch=BallState.make(t, launch.p, launch.v, launch.w),
                     mode=c.mode, p_WTarget=np.array([x, s.y_robot_end, z]), bounce_distance=d,
                     p_WBounce=sol.p_WBounce.copy(), t_bounce=t + sol.t_bounce,
                     p_WCross=sol.p_WCross.copy(), v_WCross=sol.v_WCross.copy(),
                     t_cross=t + sol.t_cross, magnus=self.model.ball.magnus, redraws=redraws)

    def _replay_serve(self, k: int) -> Serve:
        rc = self.config.replay
        n = len(self._states)
        while True:
            if self._cursor >= n and not rc.cycle:
                raise _Exhausted(
                    f"replay of {rc.path}: only {len(self._serves)} of its {n} states can be "
                    f"served ({len(self._rejected)} rejected, see Launcher.rejected); serve {k} "
                    "was asked for (set cycle to repeat them)")
            pos = int(self._order[self._cursor % n])
            first_pass = self._cursor < n
            self._cursor += 1
            out = self._screened.get(pos)
            if out is None:
                out = screen_state(self._states[pos], self.model, start_margin=rc.start_margin,
                                   horizon=rc.horizon)
                self._screened[pos] = out
            if isinstance(out, Rejected):
                if first_pass:
                    self._rejected.append(out)
                elif len(self._rejected) == n:
                    raise _Exhausted(f"replay of {rc.path}: none of its {n} states can be served")
                continue
            t = self._launch_time(k)
            launch = out.launch
            return Serve(index=k, t_launch=t, launch=BallState.make(t, launch.p, launch.v, launch.w),
                         mode=ServeMode.REPLAY, p_WTarget=None, bounce_distance=None,
                         p_WBounce=out.p_WBounce.copy(), t_bounce=t + out.t_bounce,
                         p_WCross=out.p_WCross.copy(), v_WCross=out.v_WCross.copy(),
                         t_cross=t + out.t_cross, magnus=self.model.ball.magnus,
                         record_id=out.id)


class _Exhausted(ServeError):
    """A replay without `cycle` has no further servable state."""
