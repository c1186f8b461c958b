"""The ball launcher: serves land where asked (checked by an independent flight of the reference
model), spin has the right physical sense, the sequence is seeded, and bad requests and configs say
what is wrong.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tabletennis.ball.params import BallParams, ImpactConfig, ImpactLaw
from tabletennis.ball.spin import SpinKind
from tabletennis.config import from_dict
from tabletennis.errors import ConfigError, ServeError
from tabletennis.world.launcher import Launcher, LauncherConfig, ServeMode

from ..support import SCENE, assert_lands_as_served, fly_to_end_plane as fly, thesis_model

P_LAUNCH = np.array([0.0, SCENE.y_opponent_end - 0.2, SCENE.table_top_z + 0.25])


def make_launcher(config: LauncherConfig, impacts: ImpactConfig | None = None) -> Launcher:
    return Launcher(config, model=thesis_model(impacts=impacts))


# Landing -------------------------------------------------------------------------------------------

def test_random_serves_land_where_asked_within_2cm_and_far_better():
    launcher = make_launcher(LauncherConfig(seed=3))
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
        launcher = make_launcher(from_dict(LauncherConfig, area), impacts)
        for s in launcher.serves(3):
            assert_lands_as_served(s, impacts=impacts)


@pytest.mark.parametrize("kind, rate", [(SpinKind.TOP, 80.0), (SpinKind.BACK, 50.0),
                                        (SpinKind.SIDE, -60.0)])
def test_spinning_serves_are_solved_with_magnus_and_land_where_asked(kind, rate):
    impacts = ImpactConfig(law=ImpactLaw.RIGID_SPHERE)
    cfg = LauncherConfig(spin=kind, spin_rate=rate, target_center=(0.2, 0.35),
                         target_size=(1.1, 0.3), seed=5)
    launcher = make_launcher(cfg, impacts)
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
    serves = make_launcher(cfg).serves(4)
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
    serves = make_launcher(cfg).serves(5)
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
    a = make_launcher(cfg).serves(3)
    b = make_launcher(cfg)
    b_first = b.serves(2)               # asked in two steps: the same prefix
    b_all = b.serves(3)
    assert b_all[:2] == b_first
    for s, t in zip(a, b_all):
        assert s.t_launch == t.t_launch
        np.testing.assert_array_equal(s.launch.v, t.launch.v)
        np.testing.assert_array_equal(s.p_WTarget, t.p_WTarget)
    c = make_launcher(from_dict(LauncherConfig, {"target_center": [0.0, 0.3],
                                            "target_size": [1.1, 0.3], "seed": 12})).serves(3)
    assert not np.allclose([s.p_WTarget for s in a], [s.p_WTarget for s in c])
    assert [s.t_launch for s in a] != [s.t_launch for s in c]
    # Iterating gives the same sequence.
    it = iter(make_launcher(cfg))
    assert [next(it).t_launch for _ in range(3)] == [s.t_launch for s in a]


def test_unservable_random_requests_are_redrawn_and_reported():
    # Wide targets with bounces far back: the high and the outer ones are out of reach.
    cfg = LauncherConfig(target_center=(0.0, 0.3), target_size=(2.0, 0.4),
                         bounce_distance=(0.7, 0.9), seed=2)
    launcher = make_launcher(cfg)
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
    launcher = make_launcher(cfg)
    with pytest.raises(ServeError, match=r"3 random requests in a row could not be served"):
        launcher.serves(1)
    assert len(launcher.rejected) == 3
    assert all("out of reach" in r.reason for r in launcher.rejected)


def test_wide_target_with_no_bounce_on_the_table_is_an_error():
    cfg = LauncherConfig(mode=ServeMode.FIXED, target_center=(1.5, 0.3), target_size=(0.0, 0.0),
                         bounce_distance=(0.3, 0.5))
    launcher = make_launcher(cfg)
    assert launcher.bounce_range(1.5) is None
    assert launcher.bounce_range(0.0) == (0.3, 0.5)
    lo, hi = make_launcher(LauncherConfig()).bounce_range(1.0)   # x = 1 needs a bounce >= ~0.76 m back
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
    ({"target": [0.0, 0.3]}, r"unknown field LauncherConfig\.target"),
])
def test_invalid_configs_name_the_field(data, match):
    with pytest.raises(ConfigError, match=match):
        from_dict(LauncherConfig, data)


def test_bounce_range_outside_the_robots_half_is_a_config_error():
    with pytest.raises(ConfigError, match=r"bounce_distance \(0\.5, 1\.5\) m must lie inside"):
        make_launcher(LauncherConfig(bounce_distance=(0.5, 1.5)))
    with pytest.raises(ConfigError, match=r"bounce_distance \(0\.01, 0\.5\) m must lie inside"):
        make_launcher(LauncherConfig(bounce_distance=(0.01, 0.5)))
