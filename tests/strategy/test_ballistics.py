import numpy as np
import pytest

from tabletennis.errors import ConfigError
from tabletennis.strategy.ballistics import BallisticsConfig, FlightTable, fly_stroke
from tabletennis.strategy.features import bounce_angles


@pytest.fixture(scope="module")
def table():
    return FlightTable.build()


def test_lookup_launches_land_where_the_ball_model_lands_them(table):
    g = table.geometry
    p_hit = np.array([0.15, -0.1, -0.62])
    targets = np.array([[x, y] for x in (-0.6, 0.0, 0.6) for y in (-1.95, -2.4, -2.9)])
    c = table.solve(p_hit, targets)
    assert c.feasible.sum() > 30
    checked = 0
    for ci, k in np.argwhere(c.feasible)[::3]:
        if c.z_net[ci, k] < g.net_top_z + g.ball_radius + 0.03:
            continue                      # too close to the net for the interpolated height
        fl = fly_stroke(0.0, p_hit, c.v_launch[ci, k], g.y_far_end - 0.2)
        b = fl.bounces[0]
        assert b.surface == "table"
        assert np.linalg.norm(b.p[:2] - targets[ci]) < 0.005
        assert np.linalg.norm(b.v) == pytest.approx(c.speed_land[ci, k], rel=0.01)
        assert bounce_angles(b.v[None, :])[1][0] == pytest.approx(c.alpha_z_land[ci, k], abs=0.01)
        assert b.t == pytest.approx(c.t_flight[ci, k], abs=0.005)
        checked += 1
    assert checked > 10


def test_targets_on_the_strikers_side_are_never_feasible(table):
    c = table.solve(np.array([0.0, -0.1, -0.6]), np.array([[0.0, -1.0], [0.0, -2.5]]))
    assert not c.feasible[0].any() and c.feasible[1].any()


def test_flight_ends_where_the_receiver_meets_the_ball(table):
    g = table.geometry
    c = table.solve(np.array([0.0, -0.1, -0.6]), np.array([[0.3, -2.6]]))
    k = int(np.flatnonzero(c.feasible[0])[0])
    fl = fly_stroke(0.0, np.array([0.0, -0.1, -0.6]), c.v_launch[0, k], g.y_far_end - 0.2)
    assert fl.reach_p[1] == pytest.approx(g.y_far_end - 0.2) and fl.reach_t > fl.bounces[0].t
    with pytest.raises(ConfigError, match="outside"):
        table.solve(np.array([0.0, -0.1, 2.0]), np.array([[0.0, -2.5]]))
    with pytest.raises(ConfigError, match="speeds"):
        BallisticsConfig(speeds=(5.0, 2.0, 10))
