"""The uneventful steps of a flight, compiled: `BallModel.simulate`'s fast path.

Most RK4 steps of a flight meet nothing: no surface can be reached inside the step and no plane
asked for is crossed. `advance` takes those steps in a numba-compiled loop and stops at the first
step that might hold an event, before taking it, so that `simulate` handles that step (and every
event) in Python exactly as before. The loop steps with `flight.rk4_floats` (rk4_step's own
arithmetic) and does the same floating-point operations in the same order as
`events.BoxSurfaces.gap_value`, the trackers' first checks and
`events.plane_root`'s sign tests, so a flight ends with the same numbers to the last bit
(tests/ball/test_free_flight.py compares both paths); numba does not reorder or fuse them without
fastmath.

Why numba: the flight is the most-called Python loop of a serve (the return's shooting, the
predictor's roll-outs, the serve solve: about 17 % of a biomimetic serve's time, 5-12 us a step of
numpy-free Python), and a step is a sequence of scalar operations no array expression can batch.

What a step "might hold", by surface kind (the trackers' own first tests, events.py):
  * a box or the floor (Geometry.BOXES): the gap g at the step's start is >= 0 and either the gap
    g1 at its end is <= 0 or g + g1 <= 1.01 x the chord + 1e-9 (the ball could graze it), or g1's
    centre lies inside the box (gap_value's slow path);
  * a plane surface (Geometry.PLANES, OPEN_TABLE) and a plane whose crossing is asked for: the
    sign test of `plane_root` for its direction (DOWN a0 > 0 >= a1, UP a0 < 0 <= a1, EITHER a0 == 0
    or a0 a1 < 0).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from tabletennis.ball.flight import rk4_floats


@njit(cache=True)
def _box_gap(px, py, pz, lo, hi, floor, floor_z, r):
    """(gap, inside): gap_value's fast path; inside when the centre is in the box (slow path)."""
    if floor:
        return pz - floor_z - r, False
    dx = px - min(max(px, lo[0]), hi[0])
    dy = py - min(max(py, lo[1]), hi[1])
    dz = pz - min(max(pz, lo[2]), hi[2])
    d2 = dx * dx + dy * dy + dz * dz
    if d2 > 1e-24:
        return math.sqrt(d2) - r, False
    return 0.0, True


@njit(cache=True)
def advance(t, t_end, p, v, w, h_max, C, g, k, box_lo, box_hi, box_floor, gaps, floor_z, r,
            plane_axis, plane_value, plane_dir, knots, last_knot_t):
    """Steps from (t, p, v) while no step might hold an event (module docstring), at most up to
    t_end. Returns (t, p, v, rows): the state at the start of the first step that might (or at
    t_end), `gaps` updated in place to the gaps there, and the number of rows (t, p, v) written to
    `knots` (the steps' ends later than the last row by more than 1e-12 s; none if `knots` has no
    rows)."""
    px, py, pz = p[0], p[1], p[2]
    vx, vy, vz = v[0], v[1], v[2]
    if k != 0.0:
        wx, wy, wz = w[0], w[1], w[2]
    else:
        wx, wy, wz = 0.0, 0.0, 0.0
    m = gaps.shape[0]
    g1 = np.empty(m)
    rows = 0
    record = knots.shape[0] > 0
    while t < t_end - 1e-12:
        h = min(h_max, t_end - t)
        qx, qy, qz, ux, uy, uz = rk4_floats(px, py, pz, vx, vy, vz, wx, wy, wz, h, C, g, k)
        if m > 0:
            dx, dy, dz = qx - px, qy - py, qz - pz
            travel = 1.01 * math.sqrt(dx * dx + dy * dy + dz * dz) + 1e-9
            for j in range(m):
                b, inside = _box_gap(qx, qy, qz, box_lo[j], box_hi[j], box_floor[j], floor_z, r)
                a = gaps[j]
                if inside or (a >= 0.0 and (b <= 0.0 or a + b <= travel)):
                    return t, np.array([px, py, pz]), np.array([vx, vy, vz]), rows
                g1[j] = b
        for j in range(plane_axis.shape[0]):
            ax = plane_axis[j]
            a0 = (px if ax == 0 else py if ax == 1 else pz) - plane_value[j]
            a1 = (qx if ax == 0 else qy if ax == 1 else qz) - plane_value[j]
            d = plane_dir[j]
            if d < 0:
                hit = a0 > 0.0 and 0.0 >= a1
            elif d > 0:
                hit = a0 < 0.0 and 0.0 <= a1
            else:
                hit = a0 == 0.0 or a0 * a1 < 0.0
            if hit:
                return t, np.array([px, py, pz]), np.array([vx, vy, vz]), rows
        for j in range(m):
            gaps[j] = g1[j]
        t = t + h
        px, py, pz, vx, vy, vz = qx, qy, qz, ux, uy, uz
        if record and t > last_knot_t + 1e-12:
            knots[rows, 0] = t
            knots[rows, 1], knots[rows, 2], knots[rows, 3] = px, py, pz
            knots[rows, 4], knots[rows, 5], knots[rows, 6] = vx, vy, vz
            last_knot_t = t
            rows += 1
    return t, np.array([px, py, pz]), np.array([vx, vy, vz]), rows
