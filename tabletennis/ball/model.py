"""The reference ball model: flight (flight.py) + static surfaces (table, net, floor) + impact laws.

This is the one ball model of the project: the launcher solves serves with it, the event-mode world
resolves the impacts it finds inside a plant step with it, and the estimator and planner predict with
it. Pure numpy.

Geometry: the table top and the net are boxes, the floor a half-space (frames.SceneConfig). The gap of
the ball to a box is the distance from its centre to the box minus its radius, with the contact normal
pointing from the closest point of the box to the centre, so face, edge and corner hits are all
handled alike. Impacts are located inside an integration step by bisection on the cubic Hermite
interpolant of the step (position error O(h^4)), then the state at that instant is integrated exactly
with one RK4 step from the step's start.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from tabletennis.ball.flight import acceleration, hermite, rk4_step
from tabletennis.ball.impact import surface_impact
from tabletennis.ball.params import BallParams, ImpactConfig
from tabletennis.errors import ConfigError
from tabletennis.frames import SceneConfig

SURFACES = ("table", "net", "floor")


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


@dataclass(frozen=True)
class PlaneCrossing:
    """A plane `axis` = `value` whose crossing (in either direction) is recorded."""

    name: str
    axis: int
    value: float


class BallModel:
    """Flight with drag (and Magnus), bounces on the table, net and floor."""

    def __init__(self, ball: BallParams | None = None, impacts: ImpactConfig | None = None,
                 scene: SceneConfig | None = None, max_step: float = 2e-3):
        if not (max_step > 0):
            raise ConfigError(f"BallModel.max_step must be positive, got {max_step!r}")
        self.ball = ball or BallParams()
        self.impacts = impacts or ImpactConfig()
        self.scene = scene or SceneConfig()
        self.max_step = max_step
        s = self.scene
        self._boxes = {
            "table": (np.array([-0.5 * s.table_width, s.y_opponent_end,
                                s.table_top_z - s.table_thickness]),
                      np.array([0.5 * s.table_width, s.y_robot_end, s.table_top_z])),
            "net": (np.array([-s.net_half_length, s.y_net - 0.5 * s.net_thickness, s.table_top_z]),
                    np.array([s.net_half_length, s.y_net + 0.5 * s.net_thickness, s.net_top_z])),
        }
        self._box_bounds = {k: (tuple(map(float, lo)), tuple(map(float, hi)))
                            for k, (lo, hi) in self._boxes.items()}

    # Geometry -------------------------------------------------------------------------------------
    def gap(self, surface: str, p: np.ndarray) -> tuple[float, np.ndarray]:
        """Signed gap [m] between the ball (centre p) and a surface, and the contact normal."""
        r = self.ball.radius
        if surface == "floor":
            return float(p[2] - self.scene.floor_z - r), np.array([0.0, 0.0, 1.0])
        lo, hi = self._boxes[surface]
        q = np.minimum(np.maximum(p, lo), hi)
        d = p - q
        dist = math.sqrt(float(d @ d))
        if dist > 1e-12:
            return dist - r, d / dist
        # Centre inside the box: deepest penetration along the nearest face.
        depths = np.concatenate([p - lo, hi - p])
        k = int(np.argmin(depths))
        n = np.zeros(3)
        n[k % 3] = -1.0 if k < 3 else 1.0
        return -float(depths[k]) - r, n

    def gap_value(self, surface: str, p) -> float:
        """The gap of `gap` alone, on floats (the hot path of stepping and skipping)."""
        r = self.ball.radius
        px, py, pz = float(p[0]), float(p[1]), float(p[2])
        if surface == "floor":
            return pz - self.scene.floor_z - r
        (lx, ly, lz), (hx, hy, hz) = self._box_bounds[surface]
        dx = px - min(max(px, lx), hx)
        dy = py - min(max(py, ly), hy)
        dz = pz - min(max(pz, lz), hz)
        d2 = dx * dx + dy * dy + dz * dz
        if d2 > 1e-24:
            return math.sqrt(d2) - r
        return self.gap(surface, np.array([px, py, pz]))[0]   # inside the box: the slow path

    def _gaps(self, p: np.ndarray, surfaces) -> list[float]:
        return [self.gap_value(s, p) for s in surfaces]

    # Flight -------------------------------------------------------------------------------------
    def acceleration(self, v: np.ndarray, w: np.ndarray) -> np.ndarray:
        return acceleration(v, w, self.ball)

    def simulate(self, state: BallState, t_end: float, *,
                 surfaces: tuple[str, ...] = SURFACES,
                 planes: tuple[PlaneCrossing, ...] = (),
                 stop_on: tuple[str, ...] = (),
                 max_impacts: int | None = None) -> FlightResult:
        """Flies the ball from `state` to time t_end through every impact on `surfaces`.

        planes: crossings to record; stop_on: names of surfaces or planes whose first event ends the
        flight early; max_impacts: end the flight after this many impacts.
        """
        for s in surfaces:
            if s not in SURFACES:
                raise ConfigError(f"unknown surface {s!r}; known: {SURFACES}")
        t, p, v, w = state.t, state.p.astype(float), state.v.astype(float), state.w.astype(float)
        impacts: list[Impact] = []
        crossings: list[Crossing] = []
        g_prev = self._gaps(p, surfaces)
        while t < t_end - 1e-12:
            h = min(self.max_step, t_end - t)
            p1, v1 = rk4_step(p, v, w, h, self.ball)
            g1 = self._gaps(p1, surfaces)
            # First contact inside the step, if any.
            hit = self._locate_contact(p, v, p1, v1, h, surfaces, g_prev, g1)
            s_end = hit[0] if hit is not None else 1.0
            # Plane crossings before the contact (or the step's end).
            for pl in planes:
                c0 = p[pl.axis] - pl.value
                pe = hermite(p, v, p1, v1, h, s_end) if hit is not None else p1
                ce = pe[pl.axis] - pl.value
                if c0 == 0.0 or c0 * ce < 0.0:
                    s_c = _bisect(lambda s: hermite(p, v, p1, v1, h, s)[pl.axis] - pl.value,
                                  0.0, s_end) if c0 != 0.0 else 0.0
                    pc, vc = rk4_step(p, v, w, s_c * h, self.ball)
                    crossings.append(Crossing(t + s_c * h, pl.name, pc, vc))
                    if pl.name in stop_on:
                        return FlightResult(BallState(t + s_c * h, pc, vc, w.copy()),
                                            impacts, crossings, pl.name)
            if hit is None:
                t, p, v, g_prev = t + h, p1, v1, g1
                continue
            s_hit, surf = hit
            th = s_hit * h
            ph, vh = rk4_step(p, v, w, th, self.ball) if th > 0 else (p, v)
            _, n = self.gap(surf, ph)
            v_after, w_after = surface_impact(vh, w, n, self.impacts.for_surface(surf),
                                              self.impacts.law, self.ball)
            impacts.append(Impact(t + th, surf, ph.copy(), n, vh.copy(), v_after, w.copy(),
                                  w_after))
            t, p, v, w = t + th, ph, v_after, w_after
            g_prev = self._gaps(p, surfaces)
            # A contact resolved at gap ~ 0 must not be found again while separating.
            g_prev = [max(g, 0.0) for g in g_prev]
            if surf in stop_on or (max_impacts is not None and len(impacts) >= max_impacts):
                return FlightResult(BallState(t, p, v, w), impacts, crossings, surf)
        return FlightResult(BallState(t, p, v, w), impacts, crossings, None)

    def _locate_contact(self, p0, v0, p1, v1, h, surfaces, g0, g1):
        """Earliest (fraction, surface) in [0, 1] at which an approaching ball's gap reaches 0."""
        best = None
        travel = 1.01 * float(np.linalg.norm(p1 - p0)) + 1e-9  # arc >= chord
        for k, surf in enumerate(surfaces):
            a, b = g0[k], g1[k]
            if a < 0.0:
                continue  # already in contact (resolved); wait for separation
            if b > 0.0 and a + b > travel:
                continue  # cannot have reached the surface inside this step
            if b <= 0.0:
                lo, hi = 0.0, 1.0
            else:
                # Both ends clear but the path could graze it: sample the step for a dip.
                lo = hi = None
                prev = 0.0
                for j in range(1, 9):
                    s = j / 8.0
                    if self.gap_value(surf, hermite(p0, v0, p1, v1, h, s)) <= 0.0:
                        lo, hi = prev, s
                        break
                    prev = s
                if lo is None:
                    continue
            # The contact must be an approach: the velocity points into the surface there.
            s_hit = _bisect(lambda s: self.gap_value(surf, hermite(p0, v0, p1, v1, h, s)), lo, hi)
            if best is None or s_hit < best[0]:
                best = (s_hit, surf)
        if best is not None:
            s_hit, surf = best
            ph = hermite(p0, v0, p1, v1, h, s_hit)
            _, n = self.gap(surf, ph)
            vh = v0 + s_hit * (v1 - v0)
            if float(vh @ n) >= 0.0:
                return None
        return best

    # Convenience --------------------------------------------------------------------------------
    def first_bounce(self, state: BallState, horizon: float = 3.0) -> Impact | None:
        """The first impact on any surface within `horizon` seconds."""
        res = self.simulate(state, state.t + horizon, max_impacts=1)
        return res.impacts[0] if res.impacts else None


def _bisect(f, lo: float, hi: float, iters: int = 40) -> float:
    """Sign change of f on [lo, hi]: returns the end of the final bracket on hi's side.

    For a gap (f(lo) > 0 >= f(hi)) that is the first fraction with f <= 0, to 2^-40 of the step.
    """
    positive_lo = f(lo) > 0.0
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        if (f(mid) > 0.0) == positive_lo:
            lo = mid
        else:
            hi = mid
    return hi
