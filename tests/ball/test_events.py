"""The one event locator: plane roots against closed forms, the geometries against each other."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tabletennis.ball.events import PLANES_START_DEPTH, Direction, Geometry, plane_root
from tabletennis.ball.flight import rk4_step
from tabletennis.ball.model import BallState
from tabletennis.ball.params import BallParams
from tabletennis.errors import ConfigError

from ..support import SCENE, thesis_model

NO_DRAG = BallParams(drag_coefficient=0.0)


def test_plane_root_of_a_parabola_step_is_exact():
    # Drag-free flight is a parabola, which the step's Hermite cubic reproduces exactly.
    p0, v0, h = np.array([0.0, 0.0, 1.0]), np.array([1.0, 2.0, 3.0]), 0.5
    p1, v1 = rk4_step(p0, v0, np.zeros(3), h, NO_DRAG)
    z = 1.2
    s = plane_root(p0, v0, p1, v1, h, 2, z, Direction.UP)
    g = NO_DRAG.gravity
    t = (v0[2] - math.sqrt(v0[2] ** 2 - 2 * g * (z - p0[2]))) / g   # first (rising) root
    assert s * h == pytest.approx(t, abs=1e-12)


def test_directions_and_the_upper_bound_of_the_fraction():
    p0, p1 = np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, 0.0])
    v = np.array([0.0, 0.0, -1.0])
    assert plane_root(p0, v, p1, v, 1.0, 2, 0.25, Direction.DOWN) == pytest.approx(0.75)
    assert plane_root(p0, v, p1, v, 1.0, 2, 0.25, Direction.UP) is None
    assert plane_root(p0, v, p1, v, 1.0, 2, 0.25, Direction.EITHER) == pytest.approx(0.75)
    assert plane_root(p0, v, p1, v, 1.0, 2, 0.25, Direction.EITHER, s_max=0.5) is None
    assert plane_root(p0, v, p1, v, 1.0, 2, 1.0, Direction.EITHER) == 0.0   # starts on it
    assert plane_root(p0, v, p1, v, 1.0, 2, 1.0, Direction.DOWN) is None    # not from above


def test_a_straight_segment_root_is_the_symplectic_eulers_contact_time():
    # The filter's step: p1 = p0 + h v1, both tangents v1 -> tau = (z_c - p_z) / v1_z exactly.
    p0, v1, h = np.array([0.1, -1.0, -0.85]), np.array([0.3, 4.0, -2.0]), 1 / 60
    p1 = p0 + h * v1
    zc = SCENE.table_top_z + 0.02
    s = plane_root(p0, v1, p1, v1, h, 2, zc, Direction.DOWN)
    assert s * h == pytest.approx((zc - p0[2]) / v1[2], rel=1e-14)


@pytest.mark.parametrize("p, v", [([0.1, -1.2, -0.6], [0.2, 3.0, -1.0]),
                                  ([-0.5, -2.5, -0.5], [0.4, 5.0, 0.5])])
def test_planes_and_boxes_agree_on_a_bounce_in_the_tables_interior(p, v):
    s = BallState.make(0.0, p, v)
    boxes = thesis_model().simulate(s, 1.5, max_impacts=1).impacts[0]
    planes = thesis_model(geometry=Geometry.PLANES).simulate(s, 1.5, max_impacts=1).impacts[0]
    assert boxes.surface == planes.surface == "table"
    assert planes.t == pytest.approx(boxes.t, abs=1e-10)
    np.testing.assert_allclose(planes.v_after, boxes.v_after, atol=1e-9)


def test_the_open_table_has_no_edges_and_the_planes_a_footprint():
    # A ball coming down beyond the robot's end line: off the table for BOXES and PLANES, a bounce
    # on the table's open plane for OPEN_TABLE (serve solving needs that smoothness).
    s = BallState.make(0.0, [0.0, SCENE.y_robot_end + 0.2, -0.7], [0.0, 0.5, -1.0])
    for geometry in (Geometry.BOXES, Geometry.PLANES):
        hit = thesis_model(geometry=geometry).simulate(s, 2.0, max_impacts=1).impacts[0]
        assert hit.surface == "floor"
    open_table = thesis_model(geometry=Geometry.OPEN_TABLE)
    hit = open_table.simulate(s, 2.0, surfaces=("table",), max_impacts=1).impacts[0]
    assert hit.surface == "table" and hit.p[2] == pytest.approx(SCENE.table_top_z + 0.02)
    with pytest.raises(ConfigError, match="OPEN_TABLE has only the table's plane"):
        open_table.simulate(s, 2.0)


def test_a_planar_estimate_just_inside_the_table_bounces_at_once():
    inside = SCENE.table_top_z + 0.02 - 0.5 * PLANES_START_DEPTH
    s = BallState.make(0.0, [0.0, -1.0, inside], [0.0, 3.0, -2.0])
    res = thesis_model(geometry=Geometry.PLANES).simulate(s, 0.05, max_impacts=1)
    assert res.impacts and res.impacts[0].t == 0.0 and res.impacts[0].v_after[2] > 0
    # The exact boxes treat the same state as a contact already resolved: it passes on.
    res = thesis_model().simulate(s, 0.05, surfaces=("table",), max_impacts=1)
    assert not res.impacts


def test_a_slow_ball_against_the_nets_plane_is_met_once_not_for_ever():
    """Geometry.PLANES: a ball creeping into the net's plane (either way) bounces once and leaves.
    The impact point lies within the root tolerance of the plane, maybe a hair past it; the step
    from there used to cross back and meet the net again, each time slower (seen as a loop of
    ever-slower net impacts at one instant that never ended)."""
    model = thesis_model(geometry=Geometry.PLANES)
    for vy in (-1e-3, -0.05, 1e-3, 0.05):
        side = 1.0 if vy < 0 else -1.0
        s = BallState.make(0.0, [0.2, SCENE.y_net + side * 2e-4, SCENE.table_top_z + 0.1],
                           [0.0, vy, 0.0])
        res = model.simulate(s, 0.3, surfaces=("net",), max_impacts=20)
        assert [i.surface for i in res.impacts] == ["net"], (vy, len(res.impacts))
        assert res.final.t == pytest.approx(0.3)
        assert np.sign(res.final.v[1]) == -np.sign(vy)      # it left the way it came
