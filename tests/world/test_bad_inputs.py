"""Bad inputs to the world, the launcher and the replay get an error that names the value (each case
was found by trying the public entry points as a new user would)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tabletennis.ball.model import BallState
from tabletennis.ball.serve import solve_serve
from tabletennis.errors import ConfigError, DataFormatError, ServeError
from tabletennis.world.config import WorldConfig
from tabletennis.world.launcher import Launcher, LauncherConfig
from tabletennis.world.replay import MeasuredState
from tabletennis.world.world import World

from ..support import SCENE, thesis_model

P_LAUNCH = np.array([0.0, SCENE.y_opponent_end - 0.2, SCENE.table_top_z + 0.25])


@pytest.fixture(scope="module")
def world():
    w = World(WorldConfig())
    from pydrake.systems.primitives import ConstantVectorSource
    zero = w.builder.AddSystem(ConstantVectorSource(np.zeros(7)))
    w.builder.Connect(zero.get_output_port(), w.arm_actuation_input)
    w.finalize()
    return w


@pytest.mark.parametrize("park, match", [
    ((math.nan, -3.5, 0.0), r"park_position must be 3 finite numbers"),
    ((1.5, -3.5, -2.0), r"park_position .* is below the floor"),
    ((0.0, -1.0, SCENE.table_top_z - 0.005), r"park_position .* is inside the table top"),
    ((0.0, SCENE.y_net, SCENE.table_top_z + 0.05), r"park_position .* is inside the net"),
])
def test_a_park_position_that_is_not_a_place_for_a_ball_is_named(park, match):
    with pytest.raises(ConfigError, match=match):
        WorldConfig(park_position=park)


def test_arm_states_that_are_not_finite_or_beyond_the_joint_limits_are_refused(world):
    q = np.zeros(7)
    q[1] = math.nan
    with pytest.raises(ConfigError, match=r"arm positions must be 7 finite numbers"):
        world.set_arm_state(q)
    with pytest.raises(ConfigError, match=r"arm velocities must be 7 finite numbers"):
        world.set_arm_state(np.zeros(7), np.full(7, math.inf))
    far = np.zeros(7)
    far[3] = world.arm_limits.q_hi[3] + 0.2
    with pytest.raises(ConfigError, match=r"q\[3\] \(J4\) = .* is beyond its limits"):
        world.set_arm_state(far)
    # Nothing was written: the arm is where it was.
    np.testing.assert_array_equal(
        world.plant.GetPositions(world.plant_context, world.handles.wam), np.zeros(7))


@pytest.mark.parametrize("state, match", [
    (BallState(math.nan, P_LAUNCH, np.array([0.0, 5.0, 1.0])), r"non-finite"),
    (BallState.make(0.5, P_LAUNCH, [0.0, 1e4, 0.0]), r"launch speed 10000\.00 m/s exceeds"),
    (BallState.make(0.5, [0.0, -1.0, SCENE.table_top_z - 0.01], [0.0, 5.0, 1.0]),
     r"inside the table top"),
    (BallState.make(0.5, [0.0, -1.0, SCENE.floor_z - 0.5], [0.0, 5.0, 1.0]), r"below the floor"),
])
def test_launches_that_are_not_serves_are_refused(world, state, match):
    with pytest.raises(ConfigError, match=match):
        world.schedule_launch(state)


@pytest.mark.parametrize("args, match", [
    ((P_LAUNCH, (0.0, -0.5), -0.8, [math.nan, 0.0, 0.0]), r"w_WBall must be 3 finite numbers"),
    (([math.nan, P_LAUNCH[1], P_LAUNCH[2]], (0.0, -0.5), -0.8, None),
     r"p_WLaunch must be 3 finite numbers"),
    ((P_LAUNCH, (math.nan, -0.5), -0.8, None), r"target_xz_W must be 2 finite numbers"),
    ((P_LAUNCH[:2], (0.0, -0.5), -0.8, None), r"p_WLaunch must be 3 finite numbers"),
    ((P_LAUNCH, (0.0, -0.5), math.nan, None), r"y_WBounce must be 1 finite numbers"),
])
def test_solve_serve_names_a_bad_request(args, match):
    with pytest.raises(ServeError, match=match):
        solve_serve(*args, model=thesis_model())


@pytest.mark.parametrize("n", [2.5, -1, True])
def test_asking_the_launcher_for_a_non_count_of_serves_is_an_error(n):
    launcher = Launcher(LauncherConfig(), model=thesis_model())
    with pytest.raises(ConfigError, match=r"n must be a non-negative integer"):
        launcher.serves(n)


def test_a_measured_state_with_a_nan_is_a_data_error_not_a_ball_moving_away():
    with pytest.raises(DataFormatError, match=r"measured state 7: v_T must be 3 finite numbers"):
        MeasuredState(7, np.zeros(3), np.array([math.nan, 1.0, 0.0]), np.zeros(3))


def test_components_refuse_to_build_a_ball_model_of_their_own():
    with pytest.raises(ConfigError, match=r"Launcher needs the scenario's BallModel"):
        Launcher(LauncherConfig(), model=None)
