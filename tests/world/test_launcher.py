"""The ball launcher: serves land where asked (checked by an independent flight of the reference
model), spin has the right physical sense, the sequence is seeded, and bad requests and configs say
what is wrong.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tabletennis.ball.model import BallModel, BallState, PlaneCrossing
from tabletennis.ball.params import BallParams, ImpactConfig, ImpactLaw
from tabletennis.config import from_dict
from tabletennis.errors import ConfigError, ServeError
from tabletennis.frames import SceneConfig
from tabletennis.world.launcher import (Launcher, LauncherConfig, ServeChecks, ServeMode, SpinKind,
                                        solve_serve, spin_vector)

SCENE = SceneConfig()
P_LAUNCH = np.array([0.0, SCENE.y_opponent_end - 0.2, SCENE.table_top_z + 0.25])


def fly(launch: BallState, ball: BallParams | None = None, impacts: ImpactConfig | None = None):
    """An independent flight with the reference model (table, net, floor) to the robot's end plane.

    Returns (crossing, impacts before it, net-plane crossing).
    """
    model = BallModel(ball, impacts, SCENE)
    res = model.simulate(launch, launch.t + 3.0,
                         planes=(PlaneCrossing("net", 1, SCENE.y_net),
                                 PlaneCrossing("end", 1, SCENE.y_robot_end)),
                         stop_on=("end", "floor"))
    end = [c for c in res.crossings if c.name == "end"]
    net = [c for c in res.crossings if c.name == "net"]
    assert end, f"the serve from {launch} never reached the end plane"
    return end[0], res.impacts, net[0]


def assert_lands_as_served(serve, ball=None, impacts=None, tol=0.02):
    """The serve crosses the end plane within tol of its target, after one bounce on the robot's half,
    clearing the net."""
    cross, hits, net = fly(serve.launch, ball, impacts)
    assert [h.surface for h in hits] == ["table"], hits
    assert SCENE.on_robot_half(hits[0].p)
    assert net.p[2] > SCENE.net_top_z + 0.02
    assert np.linalg.norm(cross.p - serve.p_WTarget) < tol
    assert abs(hits[0].p[1] - (SCENE.y_robot_end - serve.bounce_distance)) < tol
    return cross, hits[0]


# Landing -------------------------------------------------------------------------------------------

def test_random_serves_land_where_asked_within_2cm_and_far_better():
    launcher = Launcher(LauncherConfig(seed=3))
    serves = launcher.serves(8)
    errors = []
    for s in serves:
        cross, bounce = assert_lands_as_served(s)
        errors.append(np.linalg.norm(cross.p - s.p_WTarget))
        # The record's prediction is the same flight.
        np.testing.assert_allclose(cross.p, s.p_WCross, atol=1e-9)
        np.testing.assert_allclose(bounce.p, s.p_WBounce, atol=1e-9)
        assert math.isclose(cross.t, s.t_cross, abs_tol=1e-9)
    assert max(errors) < 1e-6   # the solver converges to 1e-8 m; 2 cm is the requirement
    # The targets spread over the area and the bounce range.
    c = launcher.config
    for s in serves:
        height = s.p_WTarget[2] - SCENE.table_top_z
        assert abs(s.p_WTarget[0] - c.target_center[0]) <= 0.5 * c.target_size[0]
        assert abs(height - c.target_center[1]) <= 0.5 * c.target_size[1]
        assert c.bounce_distance[0] <= s.bounce_distance <= c.bounce_distance[1]
    assert np.ptp([s.p_WTarget[0] for s in serves]) > 0.5


def test_chapter3_area_and_the_thesis_impact_law_and_rigid_sphere_law():
    area = {"target_center": [0.3, 0.35], "target_size": [1.1, 0.3], "seed": 1}
    for law in (ImpactLaw.THESIS, ImpactLaw.RIGID_SPHERE):
        impacts = ImpactConfig(law=law)
        launcher = Launcher(from_dict(LauncherConfig, area), impacts=impacts)
        for s in launcher.serves(3):
            assert_lands_as_served(s, impacts=impacts)


def test_solve_serve_reports_its_flight_and_validates_it():
    z = SCENE.table_top_z + 0.4
    sol = solve_serve(P_LAUNCH, (0.3, z), SCENE.y_robot_end - 0.5, model=BallModel(), t0=1.0)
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

    model = BallModel(BallParams(magnus=True), ImpactConfig(law=ImpactLaw.RIGID_SPHERE), SCENE)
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


@pytest.mark.parametrize("kind, rate", [(SpinKind.TOP, 80.0), (SpinKind.BACK, 50.0),
                                        (SpinKind.SIDE, -60.0)])
def test_spinning_serves_are_solved_with_magnus_and_land_where_asked(kind, rate):
    impacts = ImpactConfig(law=ImpactLaw.RIGID_SPHERE)
    cfg = LauncherConfig(spin=kind, spin_rate=rate, target_center=(0.2, 0.35),
                         target_size=(1.1, 0.3), seed=5)
    launcher = Launcher(cfg, impacts=impacts)
    s = launcher.serves(1)[0]
    assert s.magnus and launcher.model.ball.magnus
    assert np.linalg.norm(s.launch.w) == pytest.approx(abs(rate))
    _, bounce = assert_lands_as_served(s, ball=BallParams(magnus=True), impacts=impacts)
    # The spin's lift matters: flown without Magnus, the same launch state bounces elsewhere.
    _, hits_plain, _ = fly(s.launch, ball=BallParams(magnus=False), impacts=impacts)
    assert np.linalg.norm(hits_plain[0].p - bounce.p) > 0.05


# Modes, timing and seeding -------------------------------------------------------------------------

def test_fixed_launcher_serves_the_centre_at_random_times():
    cfg = LauncherConfig(mode=ServeMode.FIXED, target_center=(0.1, 0.3), target_size=(1.1, 0.3),
                         bounce_distance=(0.4, 0.6), start_time=0.25,
                         serve_interval=(1.0, 2.0), seed=9)
    serves = Launcher(cfg).serves(4)
    assert serves[0].t_launch == 0.25
    gaps = np.diff([s.t_launch for s in serves])
    assert np.all((gaps >= 1.0) & (gaps <= 2.0)) and np.ptp(gaps) > 0
    for s in serves:
        np.testing.assert_allclose(s.p_WTarget, [0.1, SCENE.y_robot_end, SCENE.table_top_z + 0.3])
        assert s.bounce_distance == pytest.approx(0.5)
        np.testing.assert_array_equal(s.launch.v, serves[0].launch.v)   # solved once
        assert s.launch.t == s.t_launch
        assert s.t_bounce - s.t_launch == pytest.approx(serves[0].t_bounce - serves[0].t_launch)
    assert_lands_as_served(serves[-1])


@pytest.mark.parametrize("unit, period", [("serves", 4.0), ("seconds", 6.0)])
def test_oscillating_launcher_sweeps_the_width(unit, period):
    cfg = from_dict(LauncherConfig, {
        "mode": "oscillating", "oscillation_unit": unit, "oscillation_period": period,
        "target_center": [0.0, 0.3], "target_size": [1.1, 0.3], "serve_interval": [1.0, 1.0],
        "start_time": 0.0, "bounce_distance": [0.3, 0.7]})
    serves = Launcher(cfg).serves(5)
    for s in serves:
        u = s.index if unit == "serves" else s.t_launch
        x = 0.55 * math.sin(2.0 * math.pi * u / period)
        assert s.p_WTarget[0] == pytest.approx(x, abs=1e-12)
        assert s.p_WTarget[2] == pytest.approx(SCENE.table_top_z + 0.3)
    if unit == "serves":   # a full period later the same serve comes again
        np.testing.assert_allclose(serves[4].launch.v, serves[0].launch.v)
    assert_lands_as_served(serves[1])


def test_same_seed_same_serves_other_seed_other_serves():
    cfg = LauncherConfig(target_center=(0.0, 0.3), target_size=(1.1, 0.3), seed=11)
    a = Launcher(cfg).serves(3)
    b = Launcher(cfg)
    b_first = b.serves(2)               # asked in two steps: the same prefix
    b_all = b.serves(3)
    assert b_all[:2] == b_first
    for s, t in zip(a, b_all):
        assert s.t_launch == t.t_launch
        np.testing.assert_array_equal(s.launch.v, t.launch.v)
        np.testing.assert_array_equal(s.p_WTarget, t.p_WTarget)
    c = Launcher(from_dict(LauncherConfig, {"target_center": [0.0, 0.3],
                                            "target_size": [1.1, 0.3], "seed": 12})).serves(3)
    assert not np.allclose([s.p_WTarget for s in a], [s.p_WTarget for s in c])
    assert [s.t_launch for s in a] != [s.t_launch for s in c]
    # Iterating gives the same sequence.
    it = iter(Launcher(cfg))
    assert [next(it).t_launch for _ in range(3)] == [s.t_launch for s in a]


def test_unservable_random_requests_are_redrawn_and_reported():
    # Wide targets with bounces far back: the high and the outer ones are out of reach.
    cfg = LauncherConfig(target_center=(0.0, 0.3), target_size=(2.0, 0.4),
                         bounce_distance=(0.7, 0.9), seed=2)
    launcher = Launcher(cfg)
    serves = launcher.serves(3)
    rejected = launcher.rejected
    assert sum(s.redraws for s in serves) == len(rejected) > 0
    for k, reason in rejected:
        assert k in {s.index for s in serves}
        assert "serve to the end-plane crossing" in reason
    for s in serves:
        assert_lands_as_served(s)


def test_an_unservable_area_raises_after_max_redraws():
    cfg = LauncherConfig(target_center=(0.0, 0.85), target_size=(0.2, 0.1),
                         bounce_distance=(1.0, 1.2), max_redraws=2)
    launcher = Launcher(cfg)
    with pytest.raises(ServeError, match=r"3 random requests in a row could not be served"):
        launcher.serves(1)
    assert len(launcher.rejected) == 3
    assert all("out of reach" in r.reason for r in launcher.rejected)


# Unservable requests -------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def model():
    return BallModel(scene=SCENE)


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


def test_wide_target_with_no_bounce_on_the_table_is_an_error():
    cfg = LauncherConfig(mode=ServeMode.FIXED, target_center=(1.5, 0.3), target_size=(0.0, 0.0),
                         bounce_distance=(0.3, 0.5))
    launcher = Launcher(cfg)
    assert launcher.bounce_range(1.5) is None
    assert launcher.bounce_range(0.0) == (0.3, 0.5)
    lo, hi = Launcher(LauncherConfig()).bounce_range(1.0)   # x = 1 needs a bounce >= ~0.76 m back
    assert 0.75 < lo < 0.78 and hi == 0.9
    with pytest.raises(ServeError, match=r"x=1\.5000.*no bounce distance in \(0\.3, 0\.5\) m"):
        launcher.serves(1)


# Configuration -------------------------------------------------------------------------------------

def test_config_loads_from_a_dict_with_nested_checks():
    cfg = from_dict(LauncherConfig, {
        "mode": "fixed", "spin": "top", "spin_rate": 40, "launcher_height": 0.2,
        "target_center": [0.0, 0.3], "target_size": [1.1, 0.3], "bounce_distance": [0.3, 0.6],
        "serve_interval": [1.5, 2.5], "checks": {"net_clearance": 0.03}})
    assert cfg.mode is ServeMode.FIXED and cfg.spin is SpinKind.TOP
    assert cfg.checks.net_clearance == 0.03 and cfg.checks.tolerance == 1e-3
    assert cfg.target_size == (1.1, 0.3)


@pytest.mark.parametrize("data, match", [
    ({"mode": "sideways"}, r"LauncherConfig\.mode: 'sideways' is not one of"),
    ({"bounce_distance": [0.8, 0.4]}, r"bounce_distance must be \(min, max\)"),
    ({"bounce_distance": [0.0, 0.4]}, r"bounce_distance\[0\] must be a positive"),
    ({"serve_interval": [3.0, 1.0]}, r"serve_interval must be \(min, max\)"),
    ({"serve_interval": [0.0, 1.0]}, r"serve_interval\[0\] must be a positive"),
    ({"target_center": [0.0, 0.3], "target_size": [2.0, 0.75]},
     r"target area's bottom.*= -0\.0750 m, must lie above the playing surface"),
    ({"target_size": [-1.0, 0.3]}, r"target_size\[0\] \(width\) must be a non-negative"),
    ({"target_size": [1.0]}, r"target_size: expected 2 values"),
    ({"spin_rate": 30.0}, r"spin_rate is 30\.0 rad/s but spin is 'none'"),
    ({"spin": "top", "spin_rate": -5.0}, r"spin_rate must be >= 0 for topspin"),
    ({"spin": "curl"}, r"LauncherConfig\.spin: 'curl' is not one of"),
    ({"launcher_height": 0.0}, r"launcher_height must be a positive"),
    ({"oscillation_period": -2.0}, r"oscillation_period must be a positive"),
    ({"oscillation_unit": "minutes"}, r"oscillation_unit: 'minutes' is not one of"),
    ({"seed": -1}, r"seed must be a non-negative integer"),
    ({"seed": 1.5}, r"seed: expected an integer"),
    ({"max_redraws": -1}, r"max_redraws must be a non-negative integer"),
    ({"checks": {"tolerance": 0.0}}, r"ServeChecks\.tolerance must be a positive"),
    ({"mode": "replay"}, r"mode 'replay' needs a replay section"),
    ({"replay": {"path": ""}}, r"ReplayConfig\.path must name a JSON file"),
    ({"target": [0.0, 0.3]}, r"unknown field\(s\) \['target'\]"),
])
def test_invalid_configs_name_the_field(data, match):
    with pytest.raises(ConfigError, match=match):
        from_dict(LauncherConfig, data)


def test_bounce_range_outside_the_robots_half_is_a_config_error():
    with pytest.raises(ConfigError, match=r"bounce_distance \(0\.5, 1\.5\) m must lie inside"):
        Launcher(LauncherConfig(bounce_distance=(0.5, 1.5)))
    with pytest.raises(ConfigError, match=r"bounce_distance \(0\.01, 0\.5\) m must lie inside"):
        Launcher(LauncherConfig(bounce_distance=(0.01, 0.5)))
