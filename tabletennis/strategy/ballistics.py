"""The strategy package's only door into the ball model (`tabletennis.ball`).

Two things need the ball's flight:

1. Planning a stroke: for a hit point and a candidate bounce point on the far court, which launch
   velocities land there, how fast and how steeply the ball then meets the table, and how high it
   crosses the net. `FlightTable` answers that for many candidates at once from a lookup of master
   flights that the reference `BallModel` flew once: without spin the flight stays in the vertical plane
   of its launch, and gravity and drag do not depend on where the ball is, so a flight launched from the
   origin with speed s and elevation theta, shifted to the hit point and turned towards the target, *is*
   the flight from the hit point (the lookup's only approximation is linear interpolation between grid
   flights, which the executed flight then absorbs as a small execution error).
2. Executing it: `fly_stroke` flies the launched ball with `BallModel.simulate` through its table,
   net and floor impacts until the receiver can play it. The rally's outcome is decided on that flight.

World frame (tabletennis.frames): x along the net, -y towards the far end, z up; the near court is
y in [y_net, y_robot_end], the far court y in [y_opponent_end, y_net].
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np

from tabletennis.ball.model import BallModel, BallState, PlaneCrossing
from tabletennis.ball.params import BallParams, ImpactConfig
from tabletennis.config import require_positive
from tabletennis.errors import ConfigError
from tabletennis.frames import SceneConfig


@dataclass(frozen=True)
class BallisticsConfig:
    """The master-flight lookup and the executed flights. SI units.

    max_step: the BallModel's RK4 step [s]; over a 0.8 s stroke 20 ms agrees with 2 ms to within 1 um
        in landing point and time (measured) at a fifth of the cost.
    speeds: launch speeds of the master flights, (lowest, highest, count) [m/s].
    elevations: launch elevations above the horizontal, (lowest, highest, count) [rad].
    sample_dt: time between recorded samples of a master flight [s] (one simulate call each).
    x_step: ground-distance spacing the master flights are resampled at [m] (linear interpolation
        of z(x) at this spacing errs by < 0.2 mm for speeds above 2 m/s).
    x_max, drop_max, t_max: a master flight is flown until it is x_max ahead, drop_max below its
        launch height, or t_max has passed.
    flight_horizon: longest executed flight [s].
    ball, impacts, scene: the physics the simulated players' balls fly with (the thesis's
        constants: the human players of chapter 4 play on the same table with the same ball).
    """

    ball: BallParams = field(default_factory=BallParams)
    impacts: ImpactConfig = field(default_factory=ImpactConfig)
    scene: SceneConfig = field(default_factory=SceneConfig)
    max_step: float = 2e-2
    speeds: tuple[float, float, int] = (1.5, 21.0, 40)
    elevations: tuple[float, float, int] = (-0.6, 0.9, 31)
    sample_dt: float = 0.01
    x_step: float = 0.02
    x_max: float = 4.4
    drop_max: float = 1.3
    t_max: float = 2.0
    flight_horizon: float = 3.0

    def __post_init__(self) -> None:
        require_positive("BallisticsConfig", max_step=self.max_step, sample_dt=self.sample_dt,
                         x_step=self.x_step, x_max=self.x_max, drop_max=self.drop_max,
                         t_max=self.t_max, flight_horizon=self.flight_horizon)
        for name in ("speeds", "elevations"):
            lo, hi, n = getattr(self, name)
            if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi and int(n) == n and n >= 2):
                raise ConfigError(f"BallisticsConfig.{name} must be (lowest, highest, count >= 2) "
                                  f"with lowest < highest, got {getattr(self, name)!r}")
        if self.speeds[0] <= 0:
            raise ConfigError(f"BallisticsConfig.speeds must be positive, got {self.speeds!r}")
        lo, hi, _ = self.elevations
        if not (-0.5 * np.pi < lo and hi < 0.5 * np.pi):
            raise ConfigError(f"BallisticsConfig.elevations must lie inside (-pi/2, pi/2), "
                              f"got {self.elevations!r}")


@dataclass(frozen=True)
class Geometry:
    """The scene numbers the strategy needs, read once from SceneConfig and BallParams."""

    table_top_z: float
    table_half_width: float
    y_near_end: float
    y_net: float
    y_far_end: float
    net_top_z: float
    ball_radius: float

    @staticmethod
    def make(scene: SceneConfig | None = None, ball: BallParams | None = None) -> "Geometry":
        s, b = scene or SceneConfig(), ball or BallParams()
        return Geometry(s.table_top_z, 0.5 * s.table_width, s.y_robot_end, s.y_net,
                        s.y_opponent_end, s.net_top_z, b.radius)

    @property
    def z_land(self) -> float:
        """z of the ball's centre when it touches the playing surface."""
        return self.table_top_z + self.ball_radius


@dataclass(frozen=True)
class Candidates:
    """Launches that land on given targets, one per (target c, elevation row k); arrays (C, K).

    feasible: a speed on the grid lands there and the ball's centre clears the net's top by a radius.
    v_launch (C, K, 3): launch velocity in W [m/s]. speed_land [m/s], alpha_z_land [rad] (descent
    angle below the horizontal, > 0), t_flight [s], z_net [m]: centre height at the net's plane.
    """

    feasible: np.ndarray
    v_launch: np.ndarray
    speed_land: np.ndarray
    alpha_z_land: np.ndarray
    t_flight: np.ndarray
    z_net: np.ndarray


class FlightTable:
    """Master flights of the reference ball model on a (speed, elevation) grid, resampled over
    ground distance: Z, VH, VZ, T of shape (J speeds, K elevations, M distances), NaN past a flight's
    end. Build with `FlightTable.build` (cached per config: ~3 s of BallModel flights)."""

    def __init__(self, config: BallisticsConfig, speeds: np.ndarray, elevations: np.ndarray,
                 x: np.ndarray, z: np.ndarray, vh: np.ndarray, vz: np.ndarray, t: np.ndarray,
                 geometry: Geometry):
        self.config, self.speeds, self.elevations, self.x = config, speeds, elevations, x
        self.z, self.vh, self.vz, self.t, self.geometry = z, vh, vz, t, geometry
        # Landings of every master flight for launch heights on a 1 cm grid, interpolated in solve.
        self.drops = np.arange(-0.25, config.drop_max - 0.05, 0.01)
        per = [_landings(self, d) for d in self.drops]
        self._land = {key: np.stack([p[key] for p in per]) for key in per[0]}

    @staticmethod
    def build(config: BallisticsConfig | None = None) -> "FlightTable":
        return _build_table(config or BallisticsConfig())

    def solve(self, p_WHit: np.ndarray, p_WTargets: np.ndarray) -> Candidates:
        """Launches from the hit point p_WHit (3,) that land on p_WTargets (C, 2) (x, y on the table),
        for every elevation row of the table; targets must lie across the net from the hit point."""
        p_WHit = np.asarray(p_WHit, dtype=float)
        tg = np.atleast_2d(np.asarray(p_WTargets, dtype=float))
        g = self.geometry
        drop = float(p_WHit[2] - g.z_land)
        land = self._landings_at(drop)                        # each (J, K)
        d_xy = tg - p_WHit[None, :2]
        D = np.hypot(d_xy[:, 0], d_xy[:, 1])                  # (C,)
        dy = p_WHit[1] - tg[:, 1]
        across = (p_WHit[1] - g.y_net) * (tg[:, 1] - g.y_net) < 0
        frac_net = np.where(across, (p_WHit[1] - g.y_net) / np.where(dy == 0, 1.0, dy), np.nan)
        d_net = D * frac_net
        C, K = len(tg), len(self.elevations)
        J = len(self.speeds)
        Dm = np.where(np.isfinite(land["D"]), land["D"], np.inf)
        Dm = np.maximum.accumulate(Dm, axis=0)               # landing distance grows with speed
        i = (Dm[None, :, :] <= D[:, None, None]).sum(axis=1) - 1          # (C, K)
        ii = np.clip(i, 0, J - 2)
        kk = np.broadcast_to(np.arange(K), (C, K))
        D0, D1 = Dm[ii, kk], Dm[ii + 1, kk]
        with np.errstate(invalid="ignore"):            # inf - inf past a row's longest flight
            span = D1 - D0
        valid = ((i >= 0) & (i < J - 1) & np.isfinite(D1) & (span > 0) & across[:, None])
        w = np.where(valid, (D[:, None] - D0) / np.where(valid, span, 1.0), 0.0)
        lerp = lambda a: np.where(valid, (1 - w) * a[ii, kk] + w * a[ii + 1, kk], np.nan)  # noqa: E731
        xs = np.nan_to_num(d_net, nan=0.0)[:, None] / self.config.x_step
        m0 = np.clip(np.floor(xs).astype(int), 0, self.x.size - 2)
        wm = xs - m0
        z_at = lambda j: (1 - wm) * self.z[j, kk, m0] + wm * self.z[j, kk, m0 + 1]  # noqa: E731
        out = {"s": lerp(np.broadcast_to(self.speeds[:, None], (J, K))),
               "speed": lerp(land["speed"]), "alpha": lerp(land["alpha"]), "t": lerp(land["t"]),
               "znet": np.where(valid, p_WHit[2] + (1 - w) * z_at(ii) + w * z_at(ii + 1), np.nan)}
        feasible = np.isfinite(out["s"]) & (out["znet"] > g.net_top_z + g.ball_radius)
        u = d_xy / np.where(D > 0, D, 1.0)[:, None]               # (C, 2) ground track
        c, s = np.cos(self.elevations), np.sin(self.elevations)
        v = np.empty((C, K, 3))
        v[..., 0] = out["s"] * u[:, None, 0] * c[None, :]
        v[..., 1] = out["s"] * u[:, None, 1] * c[None, :]
        v[..., 2] = out["s"] * s[None, :]
        return Candidates(feasible, v, out["speed"], out["alpha"], out["t"], out["znet"])


    def _landings_at(self, drop: float) -> dict[str, np.ndarray]:
        """_landings for any drop, linear between the precomputed 1 cm grid (NaN if either is)."""
        if not (self.drops[0] <= drop <= self.drops[-1]):
            raise ConfigError(f"FlightTable: hit point {drop:.3f} m above the landing height is "
                              f"outside [{self.drops[0]:.2f}, {self.drops[-1]:.2f}] m")
        x = (drop - self.drops[0]) / 0.01
        i = min(int(x), len(self.drops) - 2)
        w = x - i
        return {k: (1 - w) * a[i] + w * a[i + 1] for k, a in self._land.items()}


def _landings(table: FlightTable, drop: float) -> dict[str, np.ndarray]:
    """Where every master flight comes down through z = -drop (descending): distance D, speed,
    descent angle, time; (J, K) arrays, NaN where the flight never gets there."""
    z, vz = table.z, table.vz
    below = (z <= -drop) & (vz < 0)
    m = np.argmax(below, axis=2)
    found = below.any(axis=2) & (m > 0)
    m = np.maximum(m, 1)
    take = lambda a, mm: np.take_along_axis(a, mm[..., None], axis=2)[..., 0]   # noqa: E731
    z0, z1 = take(z, m - 1), take(z, m)
    w = np.clip((z0 + drop) / np.where(z0 != z1, z0 - z1, 1.0), 0.0, 1.0)
    lerp = lambda a: (1 - w) * take(a, m - 1) + w * take(a, m)   # noqa: E731
    vh, vzl, t = lerp(table.vh), lerp(table.vz), lerp(table.t)
    D = (m - 1 + w) * table.config.x_step
    nan = lambda a: np.where(found, a, np.nan)   # noqa: E731
    return {"D": nan(D), "speed": nan(np.hypot(vh, vzl)), "alpha": nan(np.arctan2(-vzl, vh)),
            "t": nan(t)}


@functools.lru_cache(maxsize=4)
def _build_table(config: BallisticsConfig) -> FlightTable:
    model = BallModel(config.ball, config.impacts, config.scene, max_step=config.max_step)
    speeds = np.linspace(*config.speeds[:2], int(config.speeds[2]))
    elevations = np.linspace(*config.elevations[:2], int(config.elevations[2]))
    x = np.arange(0.0, config.x_max + 0.5 * config.x_step, config.x_step)
    shape = (speeds.size, elevations.size, x.size)
    Z, VH, VZ, T = (np.full(shape, np.nan) for _ in range(4))
    for j, s in enumerate(speeds):
        for k, th in enumerate(elevations):
            state = BallState.make(0.0, [0.0, 0.0, 0.0], [0.0, s * np.cos(th), s * np.sin(th)])
            rec = [(0.0, 0.0, 0.0, state.v[1], state.v[2])]
            while True:
                state = model.simulate(state, state.t + config.sample_dt, surfaces=()).final
                rec.append((state.t, state.p[1], state.p[2], state.v[1], state.v[2]))
                if (state.p[1] > config.x_max or state.p[2] < -config.drop_max
                        or state.t > config.t_max):
                    break
            r = np.array(rec)
            inside = x <= r[-1, 1]
            for arr, col in ((T, 0), (Z, 2), (VH, 3), (VZ, 4)):
                arr[j, k, inside] = np.interp(x[inside], r[:, 1], r[:, col])
    return FlightTable(config, speeds, elevations, x, Z, VH, VZ, T,
                       Geometry.make(config.scene, config.ball))


# Executed flights ---------------------------------------------------------------------------------

@dataclass(frozen=True)
class Bounce:
    """One impact of an executed flight: surface, time [s], ball centre p (3,), velocity before."""

    surface: str
    t: float
    p: np.ndarray
    v: np.ndarray


@dataclass(frozen=True)
class Flight:
    """An executed stroke: the impacts in time order, and where the receiver meets the ball (the
    first of: its hitting plane, a second table bounce, dropping below the table top, the floor).
    reach_t / reach_p / reach_v: that moment, the ball's centre and velocity (None if never)."""

    bounces: tuple[Bounce, ...]
    reach_t: float | None
    reach_p: np.ndarray | None
    reach_v: np.ndarray | None


@functools.lru_cache(maxsize=4)
def _model(config: "BallisticsConfig") -> BallModel:
    return BallModel(config.ball, config.impacts, config.scene, max_step=config.max_step)


def fly_stroke(t0: float, p_WHit: np.ndarray, v_WLaunch: np.ndarray, y_receiver: float,
               config: BallisticsConfig | None = None) -> Flight:
    """Flies a struck ball from p_WHit at t0 with v_WLaunch through the table, net and floor until it
    crosses the receiver's hitting plane y = y_receiver, falls below the table top or meets the floor;
    a second table bounce on the far side also ends it for the receiver (he plays it there). At most
    four impacts are flown: by then the stroke is decided (a ball rolling on the table would otherwise
    bounce without end)."""
    config = config or BallisticsConfig()
    model = _model(config)
    g = Geometry.make()
    res = model.simulate(BallState.make(t0, p_WHit, v_WLaunch), t0 + config.flight_horizon,
                         surfaces=("table", "net", "floor"),
                         planes=(PlaneCrossing("receiver", 1, y_receiver),
                                 PlaneCrossing("drop", 2, g.table_top_z)),
                         stop_on=("receiver", "drop", "floor"), max_impacts=4)
    bounces = tuple(Bounce(i.surface, i.t, i.p.copy(), i.v_before.copy()) for i in res.impacts)
    reach = [(c.t, c.p, c.v) for c in res.crossings]
    tables = [b for b in bounces if b.surface == "table"]
    if len(tables) >= 2:
        reach.append((tables[1].t, tables[1].p, tables[1].v))
    floors = [b for b in bounces if b.surface == "floor"]
    if floors:
        reach.append((floors[0].t, floors[0].p, floors[0].v))
    if not reach:
        return Flight(bounces, None, None, None)
    t, p, v = min(reach, key=lambda e: e[0])
    return Flight(tuple(b for b in bounces if b.t <= t + 1e-12), float(t), np.array(p),
                  np.array(v))
