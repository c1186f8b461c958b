"""The virtual hitting point solver (thesis section 2.3.3): outgoing ball velocity o, racket normal
n_rd (Eq. 2.2) and racket velocity (Eq. 2.3). Pure numpy / scipy.

1. `ballistic_outgoing_velocity`: the thesis's nonlinear system, the ball from x_hp with velocity o
   under gravity and the thesis's constant-speed drag approximation,
       p(t) = x_hp + o t - 0.5 (C |o| o + g e_z) t^2,
   must cross the net's plane y = y_net at height z_net (t_net) and reach the landing point (ball
   centre one radius above the target on the table) at t_tab: 5 equations in (o, t_net, t_tab), solved
   by scipy's MINPACK hybrid Powell method (Newton with a dogleg trust region: the globally convergent
   modification of Dennis and Schnabel the thesis names).
2. `refine_by_shooting`: Broyden's method on o (the project's one shooting solver, ball/shooting.py)
   with the full reference ball model (BallModel: drag by RK4, no approximation), residual = (landing
   x, landing y, height at the net's plane) - wanted, until within `HitConfig.tolerance`; then one
   validating flight with the table and net as surfaces checks that the ball clears the net and that
   its first impact is the table at the target. It is skipped when the shooting's own last flight
   shows that neither surface can touch the ball before it lands (`_surfaces_cannot_matter`): the
   ball hit above the table's contact height and over the net by more than its radius.
3. n_rd = (o - i) / |o - i| and the racket speed along n_rd from Eq. 2.3 (`racket_speed_for_rebound`
   with e_R of ImpactConfig.racket): v_WRacket = speed n_rd. With the thesis's racket law (tangential
   factor 1) this racket velocity turns i into o exactly.

No solution (unreachable target, the ball would hit the net, non-convergence): `NoHitSolution`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import root

from tabletennis.ball.impact import racket_speed_for_rebound
from tabletennis.ball.model import BallModel, BallState, PlaneCrossing
from tabletennis.ball.shooting import JacobianUpdate, shoot
from tabletennis.config import require_positive
from tabletennis.errors import NoHitSolution, ShootingError
from tabletennis.planning.strategy import Target


@dataclass(frozen=True)
class HitConfig:
    """Solver settings. tolerance [m]: landing and net-height error allowed after shooting (the
    design goal is under 1 cm; we stop at 2 mm). max_iterations: shooting iterations. max_flight
    [s]: longest return flight considered. fd_step [m/s]: finite-difference step of the shooting
    Jacobian. flight_step [s]: the RK4 step of the shooting and validating flights (the world's
    model at that step): 20 ms lands a 0.6 s return within 2.4e-8 m of a 0.1 ms reference and costs
    a tenth of a 2 ms flight (0.25 ms against 2.4 ms)."""

    tolerance: float = 0.002
    max_iterations: int = 12
    max_flight: float = 2.0
    fd_step: float = 1e-3
    flight_step: float = 0.02

    def __post_init__(self) -> None:
        require_positive("HitConfig", tolerance=self.tolerance, max_iterations=self.max_iterations,
                         max_flight=self.max_flight, fd_step=self.fd_step,
                         flight_step=self.flight_step)


@dataclass(frozen=True)
class HitSolution:
    """The planned hit. Vectors in W, SI units."""

    p_WHit: np.ndarray         # x_hp
    v_WHit: np.ndarray         # i, the ball's velocity at x_hp before the hit
    v_WOut: np.ndarray         # o, refined with the full ball model
    n_WRacket: np.ndarray      # n_rd (Eq. 2.2)
    racket_speed: float        # along n_rd (Eq. 2.3)
    p_WLand: np.ndarray        # where the full model lands the ball (centre)
    z_net_flown: float         # the full model's centre height over the net's plane
    landing_error: float       # |landing (x, y) - target (x, y)| [m]
    net_error: float           # |z_net_flown - z_net| [m]
    iterations: int
    jacobian: np.ndarray | None = None   # d(landing x, y, net height)/d(o) where shooting ended

    def __deepcopy__(self, memo) -> "HitSolution":
        return self   # immutable by convention

    @property
    def v_WRacket(self) -> np.ndarray:
        return self.racket_speed * self.n_WRacket


#: At most this many residual evaluations of the ballistic system (`ballistic_outgoing_velocity`).
_BALLISTIC_MAX_EVALUATIONS = 100


def _ballistic(p0, o, t, C, g):
    return p0 + o * t - 0.5 * (C * np.linalg.norm(o) * o + np.array([0.0, 0.0, g])) * t * t


def ballistic_outgoing_velocity(p_WHit, p_WLand, z_net: float, y_net: float, model: BallModel
                                ) -> tuple[np.ndarray, float, float]:
    """(o, t_net, t_tab) of the thesis's equations (module docstring, step 1).

    p_WLand: the ball centre's landing point (the target raised by one radius).
    """
    p0 = np.asarray(p_WHit, dtype=float)
    p_land = np.asarray(p_WLand, dtype=float)
    C, g = model.ball.drag_C, model.ball.gravity
    d = p_land - p0
    if not (d[1] < 0 and y_net < p0[1] and p_land[1] < y_net):
        raise NoHitSolution(f"the landing point {p_land} is not beyond the net (y_net={y_net}) "
                            f"seen from the hitting point {p0}")
    # The start: the drag-free flight through both points (y is linear in t, so the net is passed
    # at the fraction r of the flight time, and the net's height fixes that time in closed form);
    # a 6 m/s straight-line time when the net's height is below that flight's reach.
    r = (y_net - p0[1]) / d[1]
    lift = 2.0 * (z_net - p0[2] - r * d[2]) / (g * r * (1.0 - r))
    t_tab0 = float(np.sqrt(lift)) if lift > 0.0 else float(np.linalg.norm(d)) / 6.0
    o0 = d / t_tab0 + 0.5 * np.array([0.0, 0.0, g]) * t_tab0
    t_net0 = t_tab0 * r

    def residual(u):
        o, t_net, t_tab = u[:3], u[3], u[4]
        pn = _ballistic(p0, o, t_net, C, g)
        pt = _ballistic(p0, o, t_tab, C, g)
        return np.array([pn[1] - y_net, pn[2] - z_net, *(pt - p_land)])

    def jacobian(u):
        # d/do of _ballistic: t I - C t^2 / 2 (|o| I + o o^T / |o|); d/dt: o - (C |o| o + g e_z) t.
        o, t_net, t_tab = u[:3], u[3], u[4]
        s = max(float(np.linalg.norm(o)), 1e-12)
        D = s * np.eye(3) + np.outer(o, o) / s
        acc = C * s * o + np.array([0.0, 0.0, g])
        J = np.zeros((5, 5))
        J[:2, :3] = (t_net * np.eye(3) - 0.5 * C * t_net ** 2 * D)[1:]
        J[:2, 3] = (o - acc * t_net)[1:]
        J[2:, :3] = t_tab * np.eye(3) - 0.5 * C * t_tab ** 2 * D
        J[2:, 4] = o - acc * t_tab
        return J

    # From that start a solvable system takes 13-15 evaluations (76 recorded solves); one with no
    # solution ran 150-530 before giving up: 100 bounds what a failure costs.
    sol = root(residual, np.r_[o0, t_net0, t_tab0], jac=jacobian, method="hybr",
               options={"maxfev": _BALLISTIC_MAX_EVALUATIONS})
    o, t_net, t_tab = sol.x[:3], float(sol.x[3]), float(sol.x[4])
    if not (sol.success and np.max(np.abs(residual(sol.x))) < 1e-6 and 0 < t_net < t_tab):
        raise NoHitSolution(f"the ballistic system has no solution for the hitting point {p0}, "
                            f"landing {p_land}, z_net {z_net}: {sol.message}")
    return o, t_net, t_tab


def _shoot(model: BallModel, p0, o, y_net: float, z_land: float, t_max: float):
    """(landing centre, the crossing of the net's plane) of the full model's drag flight, no
    surfaces."""
    res = model.simulate(BallState.make(0.0, p0, o), t_max, surfaces=(),
                         planes=(PlaneCrossing("net", 1, y_net), PlaneCrossing("land", 2, z_land)),
                         stop_on=("land",))
    net = [c for c in res.crossings if c.name == "net"]
    if res.stopped_by != "land" or not net:
        return None
    return res.final.p, net[0]


def _surfaces_cannot_matter(model: BallModel, p0, net_crossing) -> bool:
    """Whether the table and the net cannot touch the shooting's flight (no surfaces, no spin)
    before it lands, so that its landing is the first impact: the validating flight would add
    nothing. It starts with the ball's centre above the table's contact height, and the height of a
    spin-free flight has no interior minimum (where v_z = 0, z'' = -g), so it stays above until it
    comes down at the landing; and it crosses the net's plane above the net's top by more than the
    ball's radius, plus what its descent and its acceleration (gravity and drag) can take away
    over the net's thickness and a radius either side, plus 1 mm."""
    scene, ball = model.scene, model.ball
    if p0[2] <= scene.table_top_z + ball.radius:
        return False
    v = net_crossing.v
    vy = abs(float(v[1]))
    if vy < 1e-3:
        return False
    half = 0.5 * scene.net_thickness + ball.radius
    dt = half / vy
    accel = ball.gravity + ball.drag_C * float(v @ v)
    drop = abs(float(v[2])) * dt + 0.5 * accel * dt * dt
    return float(net_crossing.p[2]) - drop - ball.radius > scene.net_top_z + 1e-3


def refine_by_shooting(p_WHit, o0, target: Target, model: BallModel,
                       config: HitConfig | None = None, jacobian: np.ndarray | None = None,
                       flights: dict | None = None) -> tuple[np.ndarray, int, np.ndarray]:
    """(o, iterations, the last Jacobian): o such that the full model's flight lands at the target
    and crosses the net at z_net. jacobian: a start for Broyden's updates (a previous solve's), else
    forward differences at o0. flights: if given, filled with each flown o's (landing centre, net
    crossing), keyed by o.tobytes()."""
    config = config or HitConfig()
    scene = model.scene
    p0 = np.asarray(p_WHit, dtype=float)
    z_land = scene.table_top_z + model.ball.radius
    wanted = np.array([target.p_WTarget[0], target.p_WTarget[1], target.z_net])

    def residual(o):
        shot = _shoot(model, p0, o, scene.y_net, z_land, config.max_flight)
        if shot is None:
            return None
        if flights is not None:
            flights[o.tobytes()] = shot
        p_land, net = shot
        return np.array([p_land[0], p_land[1], float(net.p[2])]) - wanted

    o = np.asarray(o0, dtype=float).copy()
    try:
        res = shoot(residual, o, tolerance=config.tolerance, max_steps=config.max_iterations,
                    update=JacobianUpdate.BROYDEN, fd_step=config.fd_step, jacobian=jacobian)
    except ShootingError as e:
        raise NoHitSolution(f"shooting from the ballistic guess o={o}: {e} (it never comes "
                            "down to the table)") from None
    if not res.converged:
        raise NoHitSolution(f"shooting did not converge: residual {res.residual} m after "
                            f"{config.max_iterations} iterations")
    return res.x, res.steps, res.jacobian


def racket_for_rebound(v_WHit, v_WOut, e_R: float) -> tuple[np.ndarray, float]:
    """(n_rd, speed): Eq. 2.2's normal and Eq. 2.3's racket speed along it (v_WHit = i, v_WOut = o)."""
    i = np.asarray(v_WHit, dtype=float)
    o = np.asarray(v_WOut, dtype=float)
    d = o - i
    norm = float(np.linalg.norm(d))
    if norm < 1e-9:
        raise NoHitSolution("the outgoing velocity equals the incoming one: no racket normal")
    n = d / norm
    return n, racket_speed_for_rebound(i, o, n, e_R)


def solve_hit(p_WHit, v_WHit, target: Target, model: BallModel,
              config: HitConfig | None = None, warm: HitSolution | None = None) -> HitSolution:
    """The whole virtual hitting point solve (module docstring). Raises NoHitSolution.

    warm: a solution for the same target from a nearby hitting point (a re-plan, or the neighbouring
    candidate of a search). Shooting then starts from its outgoing velocity and Jacobian instead of
    the ballistic guess and forward differences (2-3 flights instead of 8-11); if that does not
    converge, the solve starts over cold. The answer meets the same tolerance either way."""
    config = config or HitConfig()
    scene = model.scene
    p0 = np.asarray(p_WHit, dtype=float)
    if target.z_net <= scene.net_top_z + model.ball.radius:
        raise NoHitSolution(f"z_net={target.z_net} does not clear the net (top at "
                            f"{scene.net_top_z}, ball radius {model.ball.radius})")
    p_land = np.array([target.p_WTarget[0], target.p_WTarget[1],
                       scene.table_top_z + model.ball.radius])
    if model.max_step != config.flight_step:
        model = model.variant(max_step=config.flight_step)
    shot, flights = None, {}
    if warm is not None and warm.jacobian is not None:
        try:
            shot = refine_by_shooting(p0, warm.v_WOut, target, model, config, warm.jacobian,
                                      flights)
        except NoHitSolution:
            shot = None
    if shot is None:
        o0, _, _ = ballistic_outgoing_velocity(p0, p_land, target.z_net, scene.y_net, model)
        shot = refine_by_shooting(p0, o0, target, model, config, flights=flights)
    o, iterations, jacobian = shot
    flown = flights.get(o.tobytes())
    if (flown is not None and _surfaces_cannot_matter(model, p0, flown[1])
            and scene.on_opponent_half(flown[0])):
        # The validating flight would be this flight up to its first impact, the landing.
        p_WLand, z_net_flown = flown[0], float(flown[1].p[2])
    else:
        # Validate with the real surfaces: clears the net, first impact the table at the target.
        res = model.simulate(BallState.make(0.0, p0, o), config.max_flight,
                             surfaces=("table", "net"),
                             planes=(PlaneCrossing("net", 1, scene.y_net),), max_impacts=1)
        if not res.impacts or res.impacts[0].surface != "table":
            raise NoHitSolution(f"the return flight from {p0} with o={o} meets "
                                f"{res.impacts[0].surface if res.impacts else 'nothing'} first")
        p_WLand = res.impacts[0].p
        if not scene.on_opponent_half(p_WLand):
            raise NoHitSolution(f"the return lands at {p_WLand}, off the opponent's court")
        z_net_flown = float(res.crossings[0].p[2]) if res.crossings else float("nan")
    n, speed = racket_for_rebound(v_WHit, o, model.impacts.racket.normal_restitution)
    return HitSolution(
        p_WHit=p0.copy(), v_WHit=np.asarray(v_WHit, dtype=float).copy(), v_WOut=o, n_WRacket=n,
        racket_speed=speed, p_WLand=np.array(p_WLand, dtype=float), z_net_flown=z_net_flown,
        landing_error=float(np.linalg.norm(p_WLand[:2] - target.p_WTarget[:2])),
        net_error=abs(z_net_flown - target.z_net), iterations=iterations, jacobian=jacobian)
