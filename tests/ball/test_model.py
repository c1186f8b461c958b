"""Reference model: located impacts agree with closed-form solutions; net, floor and edge hits."""

import math

import numpy as np
import pytest

from tabletennis.ball.model import BallModel, BallState, PlaneCrossing
from tabletennis.ball.params import BallParams, ImpactConfig
from tabletennis.frames import SceneConfig

SCENE = SceneConfig()


def thesis_model(ball: BallParams = BallParams()) -> BallModel:
    return BallModel(ball, ImpactConfig(), SCENE)


def test_drop_impact_time_and_restitution_match_closed_form():
    model = thesis_model(BallParams(drag_coefficient=0.0))
    h = 0.3
    s = BallState.make(0.0, [0.0, -1.0, SCENE.table_top_z + 0.02 + h], [0.0, 0.0, 0.0])
    res = model.simulate(s, 2.0, max_impacts=2)
    t1 = math.sqrt(2 * h / 9.81)
    assert res.impacts[0].t == pytest.approx(t1, abs=1e-9)
    assert res.impacts[0].surface == "table"
    assert -res.impacts[0].v_after[2] / res.impacts[0].v_before[2] == pytest.approx(0.92, abs=1e-12)
    # Next impact after a symmetric arc of 2 * 0.92 v / g.
    assert res.impacts[1].t - t1 == pytest.approx(2 * 0.92 * 9.81 * t1 / 9.81, abs=1e-9)


def test_plane_crossing_time_matches_closed_form_without_drag():
    model = thesis_model(BallParams(drag_coefficient=0.0))
    s = BallState.make(0.0, [0.0, -3.0, 0.0], [0.0, 5.0, 0.0])
    res = model.simulate(s, 1.0, surfaces=(), planes=(PlaneCrossing("hp", 1, -0.5),))
    assert res.crossings[0].t == pytest.approx(0.5, abs=1e-12)
    assert res.crossings[0].p[2] == pytest.approx(-0.5 * 9.81 * 0.25, abs=1e-9)


def test_ball_into_the_net_loses_nearly_all_its_speed():
    model = thesis_model()
    s = BallState.make(0.0, [0.0, SCENE.y_net - 0.5, SCENE.table_top_z + 0.08], [0.0, 5.0, 0.3])
    res = model.simulate(s, 0.2, max_impacts=1)
    hit = res.impacts[0]
    assert hit.surface == "net"
    assert hit.p[1] == pytest.approx(SCENE.y_net - 0.5 * SCENE.net_thickness - 0.02, abs=1e-6)
    assert hit.v_after[1] == pytest.approx(-0.05 * hit.v_before[1], rel=1e-9)


def test_ball_over_the_net_clears_it_and_a_low_ball_hits_its_top_edge():
    model = thesis_model()
    high = BallState.make(0.0, [0.0, SCENE.y_net - 0.5, SCENE.net_top_z + 0.06], [0.0, 6.0, 0.3])
    assert all(i.surface != "net" for i in model.simulate(high, 0.15).impacts)
    # Centre 1 cm above the net's top: the ball touches the top edge, the normal tilts upwards.
    edge = BallState.make(0.0, [0.0, SCENE.y_net - 0.5, SCENE.net_top_z + 0.01], [0.0, 8.0, 0.3])
    hit = model.simulate(edge, 0.15, max_impacts=1).impacts[0]
    assert hit.surface == "net" and 0.2 < hit.n[2] < 1.0 and hit.n[1] < 0


def test_floor_and_table_edge():
    model = thesis_model()
    # Falls beside the table onto the floor.
    s = BallState.make(0.0, [1.5, -1.0, SCENE.table_top_z + 0.2], [0.0, 0.0, 0.0])
    hit = model.simulate(s, 2.0, max_impacts=1).impacts[0]
    assert hit.surface == "floor"
    assert hit.p[2] == pytest.approx(SCENE.floor_z + 0.02, abs=1e-9)
    # Hits the robot-side end of the table below its surface: the normal points towards +y.
    s = BallState.make(0.0, [0.0, SCENE.y_robot_end + 0.3, SCENE.table_top_z - 0.005],
                       [0.0, -6.0, 0.0])
    hit = model.simulate(s, 0.2, max_impacts=1).impacts[0]
    assert hit.surface == "table" and hit.n[1] > 0.99


def test_impact_config_names_surfaces():
    with pytest.raises(ValueError, match="paddle"):
        ImpactConfig().for_surface("paddle")
    with pytest.raises(ValueError, match="wall"):
        thesis_model().simulate(BallState.make(0, [0, 0, 0], [0, 0, 0]), 0.1, surfaces=("wall",))
