"""Where a ball's flight meets something inside one integration step: the project's one event locator.

Everything that flies the ball locates its events here: the reference model (`model.BallModel`, in the
world's event engine, the launcher's serve solve and the hitting-point solve), the hitting-plane
predictor's coarse rollout (the same model with `Geometry.PLANES` and a long step) and the ball filter's
bounce step (`perception/ekf_model.py`). Pure numpy and floats.

A step of length h from (p0, v0) to (p1, v1) is interpolated by its cubic Hermite polynomial in the
fraction s in [0, 1] of the step (position error O(h^4) for an RK4 step). Two kinds of event:

  * a coordinate plane p[axis] = value crossed (the hitting plane, the net's plane, the table's or the
    floor's contact height): the root of the interpolant's coordinate, by safeguarded Newton on the
    cubic (`plane_root`). A step whose position moves on a straight line (the filter's symplectic
    Euler: p1 = p0 + h v1) is the case v0 = v1 = (p1 - p0) / h, for which the cubic is that line and
    Newton's first chord step is exact;
  * a box's gap (the table's or the net's faces, edges and corners, `BoxSurfaces`) reaching zero: the
    first sign change of the gap along the interpolant, by bisection (`bisect`) after sampling the step
    for a graze whose ends are both clear.

Geometries (`Geometry`), i.e. what "table", "net" and "floor" are:
  * BOXES (the reference): the table top and the net are boxes, the floor a half-space; contact where
    the distance from the ball's centre to the box equals the radius, with the normal from the box's
    closest point to the centre, so face, edge and corner hits are all alike. A negative gap at a
    step's start is a contact already resolved (the ball is separating).
  * PLANES (coarse and fast: the predictor's rollout): the table's top face as the plane
    z = table_top_z + radius crossed downwards over the table's footprint, the net as its plane
    y = y_net crossed below net_top_z + radius within its length plus a radius, the floor as
    z = floor_z + radius. A ball that starts at most `PLANES_START_DEPTH` under the table's contact
    height, over the table and moving down, bounces at once (an estimate can lie a little inside).
    Edges and side faces are not modelled (a ball meeting them is out of play anyway).
  * OPEN_TABLE (serve solving): the table's top plane with no edges and no footprint, so that the
    flight's bounce and crossings are smooth in the launch state; nothing else.
"""

from __future__ import annotations

import enum
import math

import numpy as np

from tabletennis.ball.flight import hermite
from tabletennis.errors import ConfigError
from tabletennis.frames import UP_W, SceneConfig

SURFACES = ("table", "net", "floor")

#: Geometry.PLANES: how far [m] under the table's contact height a ball may start and still bounce.
PLANES_START_DEPTH = 0.02
#: Newton on a plane's cubic stops at this residual [m].
_ROOT_TOLERANCE = 1e-12
# The empty arrays of free_flight's arguments (a tracker without boxes or planes).
_NO_AXES = np.zeros(0, dtype=np.int64)
_NO_VALUES = np.zeros(0)
_NO_BOXES = np.zeros((0, 3))
_NO_FLOOR = np.zeros(0, dtype=bool)


class Geometry(enum.Enum):
    """What the static surfaces are to the locator (module docstring)."""

    BOXES = "boxes"
    PLANES = "planes"
    OPEN_TABLE = "open_table"


class Direction(enum.IntEnum):
    """Which crossings of a plane count: moving down (decreasing coordinate), up, or either."""

    DOWN = -1
    EITHER = 0
    UP = 1


# Root finders ------------------------------------------------------------------------------------

def plane_root(p0, v0, p1, v1, h: float, axis: int, value: float,
               direction: Direction = Direction.EITHER, s_max: float = 1.0) -> float | None:
    """Fraction s in [0, s_max] where the step's Hermite cubic of coordinate `axis` reaches `value`.

    DOWN: from above (a0 > 0 >= a(s_max)); UP: from below (a0 < 0 <= a(s_max)); EITHER: a strict sign
    change, or s = 0 when the step starts on the plane. None when there is no such crossing in the
    step (a cubic that dips through the plane and back inside one step is not seen: steps are short
    against the ball's turning). Accurate to _ROOT_TOLERANCE in the coordinate.
    """
    a0 = float(p0[axis]) - value
    # Hermite: f(s) = a0 + c1 s + c2 s^2 + c3 s^3 with f(1) = a1.
    a1 = float(p1[axis]) - value
    d0, d1 = h * float(v0[axis]), h * float(v1[axis])
    c1 = d0
    c2 = -3.0 * a0 - 2.0 * d0 + 3.0 * a1 - d1
    c3 = 2.0 * a0 + d0 - 2.0 * a1 + d1
    ae = a1 if s_max >= 1.0 else a0 + s_max * (c1 + s_max * (c2 + s_max * c3))
    if direction is Direction.DOWN:
        if not (a0 > 0.0 >= ae):
            return None
    elif direction is Direction.UP:
        if not (a0 < 0.0 <= ae):
            return None
    elif a0 == 0.0:
        return 0.0
    elif not a0 * ae < 0.0:
        return None
    lo, hi = 0.0, s_max
    s = s_max * a0 / (a0 - ae)                # the chord's root
    for _ in range(30):
        f = a0 + s * (c1 + s * (c2 + s * c3))
        if abs(f) < _ROOT_TOLERANCE:
            break
        if (f > 0.0) == (a0 > 0.0):
            lo = s
        else:
            hi = s
        df = c1 + s * (2.0 * c2 + 3.0 * s * c3)
        s_new = s - f / df if df != 0.0 else 0.5 * (lo + hi)
        if not (lo < s_new < hi):
            s_new = 0.5 * (lo + hi)
        if abs(s_new - s) < 1e-13:
            s = s_new
            break
        s = s_new
    return s


def bisect(f, lo: float, hi: float, iters: int = 40) -> float:
    """A sign change of f on [lo, hi]: the end of the final bracket on hi's side.

    For a gap (f(lo) > 0 >= f(hi)) that is the first fraction with f <= 0, to 2^-iters of [lo, hi].
    """
    positive_lo = f(lo) > 0.0
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        if (f(mid) > 0.0) == positive_lo:
            lo = mid
        else:
            hi = mid
    return hi


# Surfaces ----------------------------------------------------------------------------------------

class BoxSurfaces:
    """Geometry.BOXES: the table top and the net as boxes, the floor as a half-space."""

    def __init__(self, scene: SceneConfig, radius: float):
        s = scene
        self.scene, self.radius = scene, float(radius)
        self._boxes = {
            "table": (np.array([-0.5 * s.table_width, s.y_opponent_end,
                                s.table_top_z - s.table_thickness]),
                      np.array([0.5 * s.table_width, s.y_robot_end, s.table_top_z])),
            "net": (np.array([-s.net_half_length, s.y_net - 0.5 * s.net_thickness, s.table_top_z]),
                    np.array([s.net_half_length, s.y_net + 0.5 * s.net_thickness, s.net_top_z])),
        }
        self._bounds = {k: (tuple(map(float, lo)), tuple(map(float, hi)))
                        for k, (lo, hi) in self._boxes.items()}
        self._floor_z = float(s.floor_z)

    def gap(self, surface: str, p) -> tuple[float, np.ndarray]:
        """Signed gap [m] between the ball (centre p) and a surface, and the contact normal."""
        r = self.radius
        if surface == "floor":
            return float(p[2]) - self._floor_z - r, UP_W.copy()
        lo, hi = self._boxes[surface]
        p = np.asarray(p, dtype=float)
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
        r = self.radius
        px, py, pz = float(p[0]), float(p[1]), float(p[2])
        if surface == "floor":
            return pz - self._floor_z - r
        (lx, ly, lz), (hx, hy, hz) = self._bounds[surface]
        dx = px - min(max(px, lx), hx)
        dy = py - min(max(py, ly), hy)
        dz = pz - min(max(pz, lz), hz)
        d2 = dx * dx + dy * dy + dz * dz
        if d2 > 1e-24:
            return math.sqrt(d2) - r
        return self.gap(surface, np.array([px, py, pz]))[0]   # inside the box: the slow path

    def tracker(self, p, surfaces: tuple[str, ...]) -> "_BoxTracker":
        return _BoxTracker(self, p, surfaces)

    def free_flight_boxes(self, surfaces: tuple[str, ...]
                          ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(lo, hi, floor) of `surfaces` for free_flight.advance: the boxes' corners (m, 3) and
        which are the floor (m,), in the order of `surfaces` (BallModel keeps them per flight kind)."""
        lo = np.zeros((len(surfaces), 3))
        hi = np.zeros((len(surfaces), 3))
        for j, s in enumerate(surfaces):
            if s != "floor":
                lo[j], hi[j] = self._bounds[s]
        return lo, hi, np.array([s == "floor" for s in surfaces], dtype=bool)


class _BoxTracker:
    """One flight's contact search against BoxSurfaces: keeps the gaps at the current step's start."""

    def __init__(self, boxes: BoxSurfaces, p, surfaces: tuple[str, ...]):
        self.boxes, self.surfaces = boxes, surfaces
        self.g = [boxes.gap_value(s, p) for s in surfaces]
        self._g1: list[float] | None = None

    def first_contact(self, p0, v0, p1, v1, h: float, w=None) -> tuple[float, str] | None:
        """Earliest (fraction, surface) in [0, 1] at which an approaching ball's gap reaches 0."""
        if not self.surfaces:
            return None
        boxes = self.boxes
        g1 = self._g1 = [boxes.gap_value(s, p1) for s in self.surfaces]
        best = None
        dx, dy, dz = float(p1[0] - p0[0]), float(p1[1] - p0[1]), float(p1[2] - p0[2])
        travel = 1.01 * math.sqrt(dx * dx + dy * dy + dz * dz) + 1e-9   # arc >= chord
        for k, surf in enumerate(self.surfaces):
            a, b = self.g[k], g1[k]
            if a < 0.0:
                continue   # already in contact (resolved): wait for separation
            if b > 0.0 and a + b > travel:
                continue   # cannot have reached the surface inside this step
            if b <= 0.0:
                lo, hi = 0.0, 1.0
            else:
                # Both ends clear but the path could graze it: sample the step for a dip.
                lo = hi = None
                prev = 0.0
                for j in range(1, 9):
                    s = j / 8.0
                    if boxes.gap_value(surf, hermite(p0, v0, p1, v1, h, s)) <= 0.0:
                        lo, hi = prev, s
                        break
                    prev = s
                if lo is None:
                    continue
            s_hit = bisect(lambda s: boxes.gap_value(surf, hermite(p0, v0, p1, v1, h, s)), lo, hi)
            if best is None or s_hit < best[0]:
                best = (s_hit, surf)
        if best is not None:
            # The contact must be an approach: the velocity points into the surface there.
            s_hit, surf = best
            _, n = boxes.gap(surf, hermite(p0, v0, p1, v1, h, s_hit))
            if float((v0 + s_hit * (v1 - v0)) @ n) >= 0.0:
                return None
        return best

    def advance(self) -> None:
        """The step had no contact: its end is the next step's start."""
        if self.surfaces:
            self.g = self._g1

    def free_flight(self) -> tuple:
        """The surfaces as free_flight.advance takes them: (box lo, box hi, floor flags, the
        floor's height, the ball's radius, plane axes, values, directions): the boxes, no planes."""
        b = self.boxes
        lo, hi, floor = b.free_flight_boxes(self.surfaces)
        return lo, hi, floor, b._floor_z, b.radius, _NO_AXES, _NO_VALUES, _NO_AXES

    def gaps(self) -> np.ndarray:
        """The gaps at the present step's start (free_flight.advance updates them in place)."""
        return np.array(self.g, dtype=float)

    def set_gaps(self, gaps: np.ndarray) -> None:
        """The gaps at the present step's start, after free_flight.advance's steps."""
        self.g = gaps.tolist()

    def normal(self, surface: str, p, v) -> np.ndarray:
        return self.boxes.gap(surface, p)[1]

    def after_impact(self, p, surface: str | None = None) -> None:
        """A contact resolved at gap ~ 0 must not be found again while separating."""
        self.g = [max(self.boxes.gap_value(s, p), 0.0) for s in self.surfaces]

    def contact_at_start(self, p, v) -> str | None:
        return None


class PlaneSurfaces:
    """Geometry.PLANES (footprint=True) and Geometry.OPEN_TABLE (footprint=False)."""

    def __init__(self, scene: SceneConfig, radius: float, *, footprint: bool = True):
        r = float(radius)
        self.scene, self.radius, self.footprint = scene, r, footprint
        self.z_table = scene.table_top_z + r
        self.z_floor = scene.floor_z + r
        self.z_net = scene.net_top_z + r
        self.x_net = scene.net_half_length + r
        self.y_net = scene.y_net
        self._half_width = 0.5 * scene.table_width
        self._y_table = (scene.y_opponent_end, scene.y_robot_end)

    def over_table(self, p) -> bool:
        """Whether (x, y) lies over the table's playing surface (always, without a footprint)."""
        if not self.footprint:
            return True
        return (abs(float(p[0])) <= self._half_width
                and self._y_table[0] <= float(p[1]) <= self._y_table[1])

    def inside_moving_down(self, p, v) -> bool:
        """Whether a ball at p is at or at most PLANES_START_DEPTH under the table's contact height,
        over the table and moving down: it is meeting the table now."""
        return (float(v[2]) < 0.0 and self.z_table - PLANES_START_DEPTH < float(p[2]) <= self.z_table
                and self.over_table(p))

    def tracker(self, p, surfaces: tuple[str, ...]) -> "_PlaneTracker":
        if not self.footprint and set(surfaces) - {"table"}:
            raise ConfigError(f"Geometry.OPEN_TABLE has only the table's plane; surfaces "
                              f"{surfaces!r} ask for more")
        return _PlaneTracker(self, surfaces)


class _PlaneTracker:
    """One flight's contact search against PlaneSurfaces (stateless between steps but for the last
    impact, `after_impact`)."""

    def __init__(self, planes: PlaneSurfaces, surfaces: tuple[str, ...]):
        self.planes, self.surfaces = planes, surfaces
        self._resolved: tuple[str, float, float, float] | None = None

    def first_contact(self, p0, v0, p1, v1, h: float, w=None) -> tuple[float, str] | None:
        """Earliest (fraction, surface) in the step at which the ball meets a surface's plane; not
        the surface of the last impact in a step that starts where it happened (`after_impact`)."""
        pl = self.planes
        best = None
        last = self._resolved
        if last is not None and not (float(p0[0]) == last[1] and float(p0[1]) == last[2]
                                     and float(p0[2]) == last[3]):
            last = None
        for surf in self.surfaces:
            if last is not None and surf == last[0]:
                continue
            if surf == "table":
                s = plane_root(p0, v0, p1, v1, h, 2, pl.z_table, Direction.DOWN)
                if s is not None and not pl.over_table(hermite(p0, v0, p1, v1, h, s)):
                    s = None
            elif surf == "net":
                s = plane_root(p0, v0, p1, v1, h, 1, pl.y_net, Direction.EITHER)
                if s is not None:
                    ps = hermite(p0, v0, p1, v1, h, s)
                    if not (pl.z_floor < ps[2] < pl.z_net and abs(ps[0]) <= pl.x_net):
                        s = None
            else:
                s = plane_root(p0, v0, p1, v1, h, 2, pl.z_floor, Direction.DOWN)
            if s is not None and (best is None or s < best[0]):
                best = (s, surf)
        return best

    def advance(self) -> None:
        pass

    def after_impact(self, p, surface: str | None = None) -> None:
        """A contact resolved at the plane must not be found again while separating: located to
        _ROOT_TOLERANCE, the impact point may lie a hair past the plane, and the step from it
        back across (a net impact, an either-way plane) would be met again, and again, each time
        slower (a ball at rest against the net's plane looped for ever)."""
        self._resolved = (None if surface is None
                          else (surface, float(p[0]), float(p[1]), float(p[2])))

    def free_flight(self) -> tuple:
        """The surfaces as free_flight.advance takes them (_BoxTracker.free_flight): no boxes;
        the table and the floor as planes crossed downwards, the net's plane either way (the
        sign tests of first_contact's plane_root calls)."""
        pl = self.planes
        spec = {"table": (2, pl.z_table, Direction.DOWN), "net": (1, pl.y_net, Direction.EITHER),
                "floor": (2, pl.z_floor, Direction.DOWN)}
        rows = [spec[s] for s in self.surfaces]
        return (_NO_BOXES, _NO_BOXES, _NO_FLOOR, 0.0, 0.0,
                np.array([r[0] for r in rows], dtype=np.int64),
                np.array([r[1] for r in rows], dtype=float),
                np.array([int(r[2]) for r in rows], dtype=np.int64))

    def gaps(self) -> np.ndarray:
        return _NO_VALUES

    def set_gaps(self, gaps: np.ndarray) -> None:
        pass

    def normal(self, surface: str, p, v) -> np.ndarray:
        if surface == "net":
            return np.array([0.0, -1.0 if float(v[1]) > 0.0 else 1.0, 0.0])
        return UP_W.copy()

    def contact_at_start(self, p, v) -> str | None:
        """'table' for a ball at or just under the table's contact height moving down over it."""
        if "table" in self.surfaces and self.planes.inside_moving_down(p, v):
            return "table"
        return None


def surfaces_for(geometry: Geometry, scene: SceneConfig, radius: float):
    """The surface set of a geometry."""
    if geometry is Geometry.BOXES:
        return BoxSurfaces(scene, radius)
    return PlaneSurfaces(scene, radius, footprint=geometry is Geometry.PLANES)
