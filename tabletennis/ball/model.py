"""The reference ball model: flight (flight.py) + static surfaces (table, net, floor) + impact laws.

This is the one ball model of the project: the launcher solves serves with it, the event-mode world
resolves the impacts it finds inside a plant step with it, the hitting-point solver shoots with it, and
the predictor rolls the filter's estimate forward with a coarse variant of it. Pure numpy, but for the
flight's uneventful steps, which free_flight.py takes compiled (numba) with the same numbers.

A flight is integrated by RK4 steps of at most `max_step`; inside each step the surfaces and the planes
whose crossings are asked for are located by `events.py` (the project's one event locator) on the
step's cubic Hermite interpolant, the state at the event is integrated exactly by one RK4 step from
the step's start, and the surface's impact law (impact.py) is applied there. What the surfaces are is
the model's `Geometry` (events.py): exact boxes (the reference), planes (coarse and fast), or the table's
open plane (smooth in the launch state, for serve solving). `variant` makes a model with the same
constants and another step, geometry or Magnus switch, so that every variant flies the same physics.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from tabletennis.ball.events import (SURFACES, BoxSurfaces, Direction, Geometry, plane_root,
                                     surfaces_for)
from tabletennis.ball.flight import acceleration, rk4_step
from tabletennis.ball.free_flight import advance
from tabletennis.ball.impact import surface_impact
from tabletennis.ball.params import BallParams, ImpactConfig
from tabletennis.ball.path import FlightPath
from tabletennis.errors import ConfigError
from tabletennis.frames import SceneConfig

#: Whether `simulate` takes a flight's uneventful steps in free_flight.advance (the same numbers as
#: its Python loop, faster); False runs every step in Python (the tests compare the two).
_FREE_FLIGHT = True
_NO_KNOTS = np.zeros((0, 7))
_ARGS_KEPT = 64

__all__ = ["SURFACES", "Geometry", "BallState", "Impact", "Crossing", "FlightResult",
           "PlaneCrossing", "BallModel"]


@dataclass(frozen=True)
class BallState:
    """Ball state at time t: position p, velocity v, angular velocity w (world frame, SI)."""

    t: float
    p: np.ndarray
    v: np.ndarray
    w: np.ndarray = field(default_factory=lambda: np.zeros(3))

    @staticmethod
    def make(t: float, p, v, w=None) -> "BallState":
        return BallState(float(t), np.asarray(p, dtype=float).copy(),
                         np.asarray(v, dtype=float).copy(),
                         np.zeros(3) if w is None else np.asarray(w, dtype=float).copy())


@dataclass(frozen=True)
class Impact:
    """One impact: when, on what, where (ball centre), the contact normal, and the state change."""

    t: float
    surface: str
    p: np.ndarray
    n: np.ndarray
    v_before: np.ndarray
    v_after: np.ndarray
    w_before: np.ndarray
    w_after: np.ndarray
    v_surface: np.ndarray | None = None   # velocity of the surface's contact point (racket)
    p_WRacket: np.ndarray | None = None   # the racket frame's origin (blade centre), racket only


@dataclass(frozen=True)
class Crossing:
    """The ball's centre crossing a plane of constant coordinate (e.g. the hitting plane)."""

    t: float
    name: str
    p: np.ndarray
    v: np.ndarray


@dataclass
class FlightResult:
    final: BallState
    impacts: list[Impact]
    crossings: list[Crossing]
    stopped_by: str | None = None   # the surface or crossing that ended the flight, if any
    path: FlightPath | None = None  # the flight's knots, when simulate was asked to record them


@dataclass(frozen=True)
class PlaneCrossing:
    """A plane `axis` = `value` whose crossing (in either direction) is recorded."""

    name: str
    axis: int
    value: float


class BallModel:
    """Flight with drag (and Magnus), bounces on the table, net and floor.

    Parameters
    ----------
    ball, impacts, scene : the ball's constants, the impact laws, the table's geometry. Required: a
        model is built once from the scenario's world (`BallModel.from_world`) and handed on, never
        from defaults of its own.
    max_step : largest RK4 step [s].
    geometry : what the static surfaces are (events.Geometry).
    """

    def __init__(self, ball: BallParams, impacts: ImpactConfig, scene: SceneConfig, *,
                 max_step: float = 2e-3, geometry: Geometry = Geometry.BOXES):
        for name, value, cls in (("ball", ball, BallParams), ("impacts", impacts, ImpactConfig),
                                 ("scene", scene, SceneConfig), ("geometry", geometry, Geometry)):
            if not isinstance(value, cls):
                raise ConfigError(f"BallModel.{name} must be a {cls.__name__}, got {value!r}")
        if not (isinstance(max_step, (int, float)) and 0.0 < max_step < float("inf")):
            raise ConfigError(f"BallModel.max_step must be a positive time step, got {max_step!r}")
        self.ball = ball
        self.impacts = impacts
        self.scene = scene
        self.max_step = float(max_step)
        self.geometry = geometry
        self._surfaces = surfaces_for(geometry, scene, ball.radius)
        self._free_flight_args: dict = {}   # `_fast_args`
        # The exact gaps, whatever the geometry (the world's skip bounds and contact monitor).
        self._boxes = (self._surfaces if isinstance(self._surfaces, BoxSurfaces)
                       else BoxSurfaces(scene, ball.radius))

    @staticmethod
    def from_world(world_config, *, max_step: float = 2e-3) -> "BallModel":
        """The reference model of a WorldConfig's ball, impacts and scene."""
        return BallModel(world_config.ball, world_config.impacts, world_config.scene,
                         max_step=max_step)

    def variant(self, *, max_step: float | None = None, geometry: Geometry | None = None,
                magnus: bool | None = None) -> "BallModel":
        """A model with the same constants and another step, geometry or Magnus switch."""
        ball = self.ball if magnus is None else dataclasses.replace(self.ball, magnus=magnus)
        return BallModel(ball, self.impacts, self.scene,
                         max_step=self.max_step if max_step is None else max_step,
                         geometry=self.geometry if geometry is None else geometry)

    # Geometry -------------------------------------------------------------------------------------
    def gap(self, surface: str, p: np.ndarray) -> tuple[float, np.ndarray]:
        """Signed gap [m] between the ball (centre p) and a surface's box, and the contact normal."""
        return self._boxes.gap(surface, p)

    def gap_value(self, surface: str, p) -> float:
        """The gap of `gap` alone, on floats (the hot path of stepping and skipping)."""
        return self._boxes.gap_value(surface, p)

    # Flight -------------------------------------------------------------------------------------
    def acceleration(self, v: np.ndarray, w: np.ndarray) -> np.ndarray:
        return acceleration(v, w, self.ball)

    def simulate(self, state: BallState, t_end: float, *,
                 surfaces: tuple[str, ...] = SURFACES,
                 planes: tuple[PlaneCrossing, ...] = (),
                 stop_on: tuple[str, ...] = (),
                 max_impacts: int | None = None, record: bool = False) -> FlightResult:
        """Flies the ball from `state` to time t_end through every impact on `surfaces`.

        planes: crossings to record (either direction); stop_on: names of surfaces or planes whose
        first event ends the flight early; max_impacts: end the flight after this many impacts;
        record: also return the flight's knots as a FlightPath (path.py).
        A flight that ends on an impact ends just after it (final = the state the law produced).
        """
        for s in surfaces:
            if s not in SURFACES:
                raise ConfigError(f"unknown surface {s!r}; known: {SURFACES}")
        t, p, v, w = state.t, state.p.astype(float), state.v.astype(float), state.w.astype(float)
        impacts: list[Impact] = []
        crossings: list[Crossing] = []
        knots = _Knots(t, p, v) if record else None
        contacts = self._surfaces.tracker(p, surfaces)
        surf = contacts.contact_at_start(p, v)
        if surf is not None:
            stop = self._impact(t, p, v, w, surf, contacts, impacts, stop_on, max_impacts)
            t, p, v, w = impacts[-1].t, impacts[-1].p, impacts[-1].v_after, impacts[-1].w_after
            if knots is not None:
                knots.restart(t, p, v)
            if stop:
                return _result(BallState(t, p, v, w), impacts, crossings, surf, knots)
        ball, h_max = self.ball, self.max_step
        fast = _FREE_FLIGHT and self._fast_args(contacts, planes)
        while t < t_end - 1e-12:
            if fast:
                t, p, v = self._free_steps(t, t_end, p, v, w, contacts, fast, knots)
                if not t < t_end - 1e-12:
                    break
            h = min(h_max, t_end - t)
            p1, v1 = rk4_step(p, v, w, h, ball)
            hit = contacts.first_contact(p, v, p1, v1, h)
            s_end = hit[0] if hit is not None else 1.0
            # Plane crossings before the contact (or the step's end).
            for pl in planes:
                s_c = plane_root(p, v, p1, v1, h, pl.axis, pl.value, Direction.EITHER, s_end)
                if s_c is None:
                    continue
                pc, vc = rk4_step(p, v, w, s_c * h, ball)
                crossings.append(Crossing(t + s_c * h, pl.name, pc, vc))
                if pl.name in stop_on:
                    if knots is not None:
                        knots.add(t + s_c * h, pc, vc)
                    return _result(BallState(t + s_c * h, pc, vc, w.copy()), impacts,
                                   crossings, pl.name, knots)
            if hit is None:
                contacts.advance()
                t, p, v = t + h, p1, v1
                if knots is not None:
                    knots.add(t, p, v)
                continue
            s_hit, surf = hit
            th = s_hit * h
            ph, vh = rk4_step(p, v, w, th, ball) if th > 0 else (p, v)
            stop = self._impact(t + th, ph, vh, w, surf, contacts, impacts, stop_on, max_impacts)
            last = impacts[-1]
            if knots is not None:
                knots.add(last.t, last.p, last.v_before)
                knots.restart(last.t, last.p, last.v_after)
            t, p, v, w = last.t, last.p, last.v_after, last.w_after
            if stop:
                return _result(BallState(t, p, v, w), impacts, crossings, surf, knots)
        return _result(BallState(t, p, v, w), impacts, crossings, None, knots)

    def _fast_args(self, contacts, planes) -> tuple:
        """free_flight.advance's surface and plane arrays for this flight's tracker and planes
        (built once for each surface tuple and set of planes; at most _ARGS_KEPT sets kept)."""
        key = (contacts.surfaces, tuple(planes))
        args = self._free_flight_args.get(key)
        if args is None:
            if len(self._free_flight_args) >= _ARGS_KEPT:
                self._free_flight_args.clear()
            lo, hi, floor, floor_z, r, axes, values, dirs = contacts.free_flight()
            if planes:
                axes = np.concatenate([axes, np.array([pl.axis for pl in planes], dtype=np.int64)])
                values = np.concatenate([values, np.array([pl.value for pl in planes],
                                                          dtype=float)])
                dirs = np.concatenate([dirs, np.zeros(len(planes), dtype=np.int64)])
            args = self._free_flight_args[key] = (lo, hi, floor, floor_z, r, axes, values, dirs)
        return args

    def _free_steps(self, t, t_end, p, v, w, contacts, fast, knots):
        """(t, p, v) after free_flight.advance's steps (the uneventful ones from t); the
        tracker's gaps and the recorded knots follow them."""
        lo, hi, floor, floor_z, r, axes, values, dirs = fast
        gaps = contacts.gaps()
        ball = self.ball
        if knots is None:
            buffer, last = _NO_KNOTS, 0.0
        else:
            buffer = np.empty((int((t_end - t) / self.max_step) + 2, 7))
            last = knots.pieces[-1][0][-1]
        t, p, v, rows = advance(t, t_end, p, v, w, self.max_step, ball.drag_C, ball.gravity,
                                ball.magnus_K, lo, hi, floor, gaps, floor_z, r, axes, values,
                                dirs, buffer, last)
        contacts.set_gaps(gaps)
        if rows:
            knots.extend(buffer[:rows])
        return t, p, v

    def _impact(self, t, p, v, w, surface, contacts, impacts, stop_on, max_impacts) -> bool:
        """Applies `surface`'s law at (t, p, v, w), records it; whether the flight stops here."""
        n = contacts.normal(surface, p, v)
        v_after, w_after = surface_impact(v, w, n, self.impacts.for_surface(surface),
                                          self.impacts.law, self.ball)
        impacts.append(Impact(t, surface, p.copy(), n, v.copy(), v_after, w.copy(), w_after))
        contacts.after_impact(p, surface)
        return surface in stop_on or (max_impacts is not None and len(impacts) >= max_impacts)

    # Convenience --------------------------------------------------------------------------------
    def first_bounce(self, state: BallState, horizon: float = 3.0) -> Impact | None:
        """The first impact on any surface within `horizon` seconds."""
        res = self.simulate(state, state.t + horizon, max_impacts=1)
        return res.impacts[0] if res.impacts else None


class _Knots:
    """The knots of a recorded flight, piece by piece (a new piece after each impact)."""

    def __init__(self, t, p, v):
        self.pieces: list[tuple[list, list, list]] = []
        self.restart(t, p, v)

    def restart(self, t, p, v) -> None:
        self.pieces.append(([t], [np.array(p, dtype=float)], [np.array(v, dtype=float)]))

    def extend(self, rows: np.ndarray) -> None:
        """Knots (t, p, v) as rows of 7, each later than the last by more than 1e-12 s."""
        ts, ps, vs = self.pieces[-1]
        ts.extend(rows[:, 0].tolist())
        ps.extend(rows[:, 1:4])
        vs.extend(rows[:, 4:7])

    def add(self, t, p, v) -> None:
        ts, ps, vs = self.pieces[-1]
        if t > ts[-1] + 1e-12:
            ts.append(t)
            ps.append(np.array(p, dtype=float))
            vs.append(np.array(v, dtype=float))

    def path(self) -> FlightPath | None:
        pieces = tuple((np.array(ts), np.array(ps), np.array(vs))
                       for ts, ps, vs in self.pieces if len(ts) >= 2)
        return FlightPath(pieces) if pieces else None


def _result(final, impacts, crossings, stopped_by, knots) -> FlightResult:
    return FlightResult(final, impacts, crossings, stopped_by,
                        None if knots is None else knots.path())
