"""Serve solving: the solved launch lands where asked (checked by an independent flight of the
reference model), spin has the right physical sense, and unservable requests say what is wrong."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tabletennis.ball.model import BallState
from tabletennis.ball.params import BallParams, ImpactConfig, ImpactLaw
from tabletennis.ball.serve import ServeChecks, solve_serve
from tabletennis.ball.spin import SpinKind, spin_vector
from tabletennis.errors import ServeError

from ..support import SCENE, fly_to_end_plane as fly, thesis_model

P_LAUNCH = np.array([0.0, SCENE.y_opponent_end - 0.2, SCENE.table_top_z + 0.25])


def test_solve_serve_reports_its_flight_and_validates_it():
    z = SCENE.table_top_z + 0.4
    sol = solve_serve(P_LAUNCH, (0.3, z), SCENE.y_robot_end - 0.5, model=thesis_model(), t0=1.0)
    assert sol.launch.t == 1.0
    assert sol.crossing_error < 1e-6
    assert sol.p_WNet[2] > SCENE.net_top_z + 0.02 + 0.02
    assert sol.t_bounce < sol.t_cross
    cross, hits, _ = fly(sol.launch)
    np.testing.assert_allclose(cross.p, [0.3, SCENE.y_robot_end, z], atol=1e-6)
    assert abs(hits[0].p[1] - (SCENE.y_robot_end - 0.5)) < 1e-6


# Spin ----------------------------------------------------------------------------------------------

def test_spin_axes_and_their_physical_sense():
    """Topspin dips and kicks forward after the bounce, backspin floats, sidespin > 0 curves towards
    -x (the robot's right). Magnus on, rigid-sphere bounce (the law that couples spin; a sliding
    contact gets the same Coulomb impulse with or without backspin, so only topspin, whose contact
    point runs backwards, changes the kick)."""
    heading = np.array([0.0, 1.0])
    np.testing.assert_allclose(spin_vector(SpinKind.TOP, 100.0, heading), [-100.0, 0, 0])
    np.testing.assert_allclose(spin_vector(SpinKind.BACK, 100.0, heading), [100.0, 0, 0])
    np.testing.assert_allclose(spin_vector(SpinKind.SIDE, 100.0, heading), [0, 0, 100.0])
    np.testing.assert_allclose(spin_vector(SpinKind.NONE, 100.0, heading), np.zeros(3))
    # The axis turns with the heading: topspin is always about z x h.
    diag = np.array([1.0, 1.0]) / math.sqrt(2.0)
    np.testing.assert_allclose(spin_vector(SpinKind.TOP, 1.0, diag), [-diag[1], diag[0], 0.0])

    model = thesis_model(BallParams(magnus=True), ImpactConfig(law=ImpactLaw.RIGID_SPHERE))
    v0 = np.array([0.0, 5.0, 2.5])

    def bounce(kind):
        w = spin_vector(kind, 150.0, heading)
        hit = model.simulate(BallState.make(0.0, P_LAUNCH, v0, w), 2.0, max_impacts=1).impacts[0]
        assert hit.surface == "table"
        return hit

    none, top, back, side = (bounce(k) for k in SpinKind)
    assert top.p[1] < none.p[1] - 0.2 < back.p[1] - 0.4             # dips / floats
    kick_top = top.v_after[1] / top.v_before[1]
    kick_none = none.v_after[1] / none.v_before[1]
    assert kick_top > kick_none + 0.1                                # kicks forward
    assert side.p[0] < -0.2 and abs(none.p[0]) < 1e-12               # curves to -x


# Unservable requests -------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def model():
    return thesis_model()


def test_request_too_high_for_a_far_bounce_is_out_of_reach(model):
    with pytest.raises(ServeError, match=r"x=0\.0000, z=-0\.1000.*y=-1\.3000 m: out of reach"):
        solve_serve(P_LAUNCH, (0.0, SCENE.table_top_z + 0.8), SCENE.y_robot_end - 1.0, model=model)


def test_request_that_hits_the_net_names_it(model):
    with pytest.raises(ServeError, match=r"x=-1\.0000.*hits the net"):
        solve_serve(P_LAUNCH, (-1.0, SCENE.table_top_z + 0.1), SCENE.y_robot_end - 1.1,
                    model=model)


def test_request_that_bounces_off_the_table_names_it(model):
    # A straight path to x = 1.3 at the end line crosses the side line before a bounce 0.3 m in.
    with pytest.raises(ServeError, match=r"x=1\.3000.*(misses the table|inside the robot's half)"):
        solve_serve(P_LAUNCH, (1.3, SCENE.table_top_z + 0.3), SCENE.y_robot_end - 0.3,
                    model=model)


def test_request_faster_than_the_launcher_names_the_speed(model):
    with pytest.raises(ServeError, match=r"out of reach; no launch speed up to 6\.0 m/s"):
        solve_serve(P_LAUNCH, (0.0, SCENE.table_top_z + 0.15), SCENE.y_robot_end - 0.5,
                    model=model, checks=ServeChecks(max_speed=6.0))


@pytest.mark.parametrize("y_bounce, z, match", [
    (SCENE.y_net - 0.2, SCENE.table_top_z + 0.3, r"bounce y=-1\.8700 m is not on the robot's half"),
    (SCENE.y_robot_end + 0.1, SCENE.table_top_z + 0.3, r"not on the robot's half"),
    (SCENE.y_robot_end - 0.5, SCENE.table_top_z + 0.01, r"crossing z=-0\.8900 m is not above"),
])
def test_requests_outside_the_robots_half_are_rejected_before_solving(model, y_bounce, z, match):
    with pytest.raises(ServeError, match=match):
        solve_serve(P_LAUNCH, (0.0, z), y_bounce, model=model)


def test_launch_points_on_the_wrong_side_are_rejected(model):
    with pytest.raises(ServeError, match=r"launch position y=-1\.0000 m is not on the opponent"):
        solve_serve(np.array([0.0, -1.0, -0.6]), (0.0, -0.5), -0.8, model=model)
    with pytest.raises(ServeError, match=r"launch position z=-0\.9000 m is not above the table"):
        solve_serve(np.array([0.0, -3.3, -0.9]), (0.0, -0.5), -0.8, model=model)


