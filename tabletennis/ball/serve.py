"""Serve solving: the launch velocity that sends the ball through a requested bounce and crossing.

A serve is *requested* as the point where the ball's centre crosses the robot's end plane
y = y_robot_end, p_WTarget = (x, y_robot_end, z), plus the y of its bounce on the robot's half.
`solve_serve` finds the launch velocity that makes the reference ball model (model.py) fly exactly
through that bounce and crossing, then flies the result again with the full model (table and net boxes,
floor) and rejects it with a `ServeError` unless it clears the net, bounces once on the robot's half and
crosses the end plane where asked. Pure numpy / scipy; the launcher (world/launcher.py) turns its
configuration into seeded requests for this solver.

Why the bounce is an unknown the caller fixes: a launch velocity has three components, the crossing
point only two, so the crossing alone leaves a one-parameter family of serves (flat and fast to high
and slow). The balls must bounce on the robot's half first (they are served, not volleyed), and the
y of that bounce is the third equation that makes the launch solve square.

The spin's axis (spin.py) follows the straight line from the launcher to the requested target, fixed
before the solve (a ball gun's head turns with its aim, and the solve stays square).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq, minimize_scalar

from tabletennis.ball.events import Geometry
from tabletennis.ball.model import BallModel, BallState, PlaneCrossing
from tabletennis.ball.shooting import JacobianUpdate, shoot
from tabletennis.config import require_nonnegative, require_positive
from tabletennis.errors import ServeError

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
    reference_step: the RK4 step [s] of the validating flights with the full model (or the model's
        own step, if that is coarser) (10 ms: a serve's crossing within about 1e-9 m of a 2 ms
        flight, at a fifth of its cost; the shooting converges to 1e-8 m on it).
    """

    net_clearance: float = 0.02
    table_margin: float = 0.02
    tolerance: float = 1e-3
    max_speed: float = 15.0
    horizon: float = 3.0
    reference_step: float = 0.01

    def __post_init__(self) -> None:
        require_nonnegative("ServeChecks", net_clearance=self.net_clearance,
                            table_margin=self.table_margin)
        require_positive("ServeChecks", tolerance=self.tolerance, max_speed=self.max_speed,
                         horizon=self.horizon, reference_step=self.reference_step)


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
    p_WLaunch = _finite_vector("p_WLaunch", p_WLaunch, 3)
    w = np.zeros(3) if w_WBall is None else _finite_vector("w_WBall", w_WBall, 3)
    x_t, z_t = _finite_vector("target_xz_W", target_xz_W, 2)
    y_b = float(_finite_vector("y_WBounce", [y_WBounce], 1)[0])
    if not (isinstance(t0, (int, float)) and math.isfinite(t0)):
        raise ServeError(f"solve_serve: the launch time t0 must be a finite number of seconds, got "
                         f"{t0!r}")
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
    # The search stages fly the table's open plane (smooth in the launch velocity) at a coarse step.
    coarse = model.variant(max_step=max(model.max_step, _COARSE_STEP), geometry=Geometry.OPEN_TABLE)
    reference = model.variant(max_step=max(model.max_step, checks.reference_step))
    flights = [0]

    def residual(v):
        flights[0] += 1
        return _residual(coarse, t0, p_WLaunch, v, w, checks.horizon) - target

    heading = np.array([x_t - p_WLaunch[0], scene.y_robot_end - p_WLaunch[1]])
    heading /= np.linalg.norm(heading)
    failures = []
    for v_guess in _planar_guesses(coarse, t0, p_WLaunch, heading, w, y_b, z_t, checks, flights):
        # Stage 2: Newton on all three components with the coarse model (sidespin curves the path
        # off the straight heading the guess assumed).
        newton = shoot(residual, v_guess, tolerance=_COARSE_TOL, max_steps=_NEWTON_ITERATIONS,
                       update=JacobianUpdate.REFRESH_WHEN_SLOW)
        if not newton.converged:
            failures.append(f"Newton from v_WLaunch={np.round(v_guess, 3).tolist()} m/s did not "
                            f"converge (last miss {np.max(np.abs(newton.residual)):.2e} m)")
            continue
        # Stage 3: chord steps with the reference model, reusing the coarse Jacobian. Each step
        # flies the full model (table and net boxes, floor), which over the table's interior gives
        # the same bounce and crossing as the residual, so the flight that checks convergence also
        # validates the serve.
        validated = {}

        def reference_residual(v):
            flights[0] += 1
            sol, err = _validate(reference, BallState.make(t0, p_WLaunch, v, w), target, checks,
                                 flights[0])
            validated["sol"] = sol
            return err

        try:
            chord = shoot(reference_residual, newton.x, tolerance=_SOLVE_TOL,
                          max_steps=_NEWTON_ITERATIONS - 1, update=JacobianUpdate.CHORD,
                          jacobian=newton.jacobian)
        except _Invalid as e:
            failures.append(str(e))
            continue
        miss = float(np.max(np.abs(chord.residual)))
        if chord.converged or miss <= checks.tolerance:
            return validated["sol"]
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


def _finite_vector(name: str, value, n: int) -> np.ndarray:
    """`value` as a finite float vector of n entries, or a ServeError naming it."""
    try:
        a = np.array(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ServeError(f"solve_serve: {name} must be {n} numbers, got {value!r}") from None
    if a.shape != (n,) or not np.all(np.isfinite(a)):
        raise ServeError(f"solve_serve: {name} must be {n} finite numbers, got {value!r}")
    return a


def _fall(model: BallModel, t0: float, p: np.ndarray, v: np.ndarray, w: np.ndarray,
          horizon: float):
    """The table impact where the ball first comes down to the open table plane, or None."""
    res = model.simulate(BallState.make(t0, p, v, w), t0 + horizon, surfaces=("table",),
                         stop_on=("table",))
    return res.impacts[0] if res.impacts else None


def _residual(model: BallModel, t0: float, p: np.ndarray, v: np.ndarray, w: np.ndarray,
              horizon: float) -> np.ndarray:
    """(y of the bounce, x and z of the end-plane crossing) over the open table plane, shape (3,).

    Flies the ball with `model` (Geometry.OPEN_TABLE) down to the table's plane, through its bounce
    there, and on to the end plane y = y_robot_end. Over the table's interior that is exactly what the
    full model does, and it is smooth in v. A flight that never comes down, or never reaches the end
    plane after the bounce, returns 100 m entries.
    """
    b = _fall(model, t0, p, v, w, horizon)
    if b is None:
        return np.array([1e2, 1e2, 1e2])
    rise = model.simulate(BallState.make(b.t, b.p, b.v_after, b.w_after), b.t + horizon,
                          surfaces=(), planes=(PlaneCrossing("end", 1, model.scene.y_robot_end),),
                          stop_on=("end",))
    if rise.stopped_by != "end":
        return np.array([b.p[1], 1e2, -1e2])
    c = rise.final
    return np.array([b.p[1], c.p[0], c.p[2]])


def _planar_guesses(model: BallModel, t0: float, p0: np.ndarray, heading: np.ndarray,
                    w: np.ndarray, y_b: float, z_t: float, checks: ServeChecks,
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
    d_z = model.scene.table_top_z + model.ball.radius - p0[2]   # drop to the table plane [m], < 0

    def direction(t1):
        """Unit launch direction and speed of the drag-free serve reaching the bounce after t1."""
        v = np.array([d_h / t1 * heading[0], d_h / t1 * heading[1], d_z / t1 + 0.5 * g * t1])
        speed = float(np.linalg.norm(v))
        return v / speed, speed

    def bounce_miss(u, speed):
        flights[0] += 0.5   # half a flight: only the descent is flown
        b = _fall(model, t0, p0, speed * u, w, checks.horizon)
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
        return _residual(model, t0, p0, v, w, checks.horizon)[2] - z_t, v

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


