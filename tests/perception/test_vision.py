"""VisionSystem on fixed input ports: its noise, latency, dropouts, outliers, view box and timing."""

import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from tabletennis.config import from_dict
from tabletennis.errors import ConfigError
from tabletennis.perception.config import VisionConfig
from tabletennis.perception.vision import (MeasurementKind, VisionSystem, capture_time, frame_rng,
                                           in_view, measure)

P_BALL = np.array([0.2, -1.5, -0.5])


def run_frames(system, n, p_of_t=lambda t: P_BALL):
    """Steps the system alone through n frames; returns per frame (t, z, t_measured, valid, kind)
    read after each frame, and the true position fixed on the input during it."""
    ctx = system.CreateDefaultContext()
    sim = Simulator(system, ctx)
    port = system.GetInputPort("ball_state")
    cfg = system.config
    rows = []
    for k in range(n):
        t = cfg.offset + k * cfg.period
        p = p_of_t(t)
        port.FixValue(sim.get_mutable_context(), np.concatenate([p, np.zeros(6)]))
        sim.AdvanceTo(t + 1e-4)     # just past frame k
        c = sim.get_context()
        rows.append((t, p, system.GetOutputPort("p_WBall_measured").Eval(c).copy(),
                     system.GetOutputPort("t_measured").Eval(c)[0],
                     system.GetOutputPort("measurement_valid").Eval(c)[0],
                     int(system.GetOutputPort("measurement_kind").Eval(c)[0])))
    return rows


def test_noise_is_gaussian_with_the_configured_spread_larger_in_depth():
    cfg = VisionConfig(latency_frames=0, dropout_probability=0.0, outlier_probability=0.0)
    rng = np.random.default_rng(1)
    errors = np.array([measure(P_BALL, frame_rng(3, k), cfg)[0] - P_BALL for k in range(4000)])
    std = errors.std(axis=0)
    np.testing.assert_allclose(std, cfg.noise_std, rtol=0.06)
    assert np.all(np.abs(errors.mean(axis=0)) < 4 * np.array(cfg.noise_std) / math.sqrt(4000))
    assert std[1] > 1.5 * std[0]     # the cameras' depth axis is world y


def test_dropouts_and_outliers_occur_at_their_rates():
    cfg = VisionConfig(dropout_probability=0.2, outlier_probability=0.1)
    kinds = [measure(P_BALL, frame_rng(0, k), cfg) for k in range(5000)]
    n = len(kinds)
    drop = sum(k is MeasurementKind.DROPOUT for _, k in kinds) / n
    outliers = [z for z, k in kinds if k is MeasurementKind.OUTLIER]
    # Binomial standard errors: 0.006 and 0.004.
    assert drop == pytest.approx(0.2, abs=0.025)
    assert len(outliers) / n == pytest.approx(0.8 * 0.1, abs=0.015)
    d = np.linalg.norm(np.array(outliers) - P_BALL, axis=1)
    assert d.min() >= cfg.outlier_distance[0] - 1e-12 and d.max() <= cfg.outlier_distance[1]


def test_no_measurement_outside_the_view_box():
    cfg = VisionConfig(dropout_probability=0.0)
    for p in ([1.5, -3.5, 0.0], [0.0, -1.0, -1.6], [0.0, 1.0, -0.5]):   # park, floor, behind
        assert not in_view(np.array(p), cfg)
        z, kind = measure(np.array(p), frame_rng(0, 0), cfg)
        assert kind is MeasurementKind.OUT_OF_VIEW and np.all(np.isnan(z))
    assert in_view(P_BALL, cfg)


def test_one_frame_of_latency_and_hold_between_frames():
    vision = VisionSystem(VisionConfig(dropout_probability=0.0, outlier_probability=0.0))
    rows = run_frames(vision, 6, p_of_t=lambda t: P_BALL + np.array([0.0, 5.0 * t, 0.0]))
    assert rows[0][4] == 0.0 and rows[0][5] == MeasurementKind.NONE    # nothing delivered yet
    for k in range(1, 6):
        t_prev, p_prev = rows[k - 1][0], rows[k - 1][1]
        _, _, z, t_meas, valid, kind = rows[k]
        assert valid == 1.0 and kind == MeasurementKind.GOOD
        assert t_meas == pytest.approx(t_prev, abs=1e-12)
        assert np.all(np.abs(z - p_prev) < 5 * np.array(vision.config.noise_std))


def test_no_latency_delivers_the_frame_itself():
    vision = VisionSystem(VisionConfig(latency_frames=0, dropout_probability=0.0,
                                       outlier_probability=0.0))
    rows = run_frames(vision, 3)
    for t, p, z, t_meas, valid, _ in rows:
        assert valid == 1.0 and t_meas == pytest.approx(t)


def test_the_same_seed_gives_the_same_frames_and_another_seed_others():
    a = run_frames(VisionSystem(VisionConfig(seed=7)), 20)
    b = run_frames(VisionSystem(VisionConfig(seed=7)), 20)
    c = run_frames(VisionSystem(VisionConfig(seed=8)), 20)
    za = np.array([r[2] for r in a])
    np.testing.assert_array_equal(za, np.array([r[2] for r in b]))
    assert not np.allclose(np.nan_to_num(za), np.nan_to_num(np.array([r[2] for r in c])))


def test_capture_is_stamped_with_the_plant_step_the_readout_holds():
    # Between steps t_j < t < t_j+1 a discrete plant's output holds the state of t_j+1.
    assert capture_time(0.01692, 0.002) == pytest.approx(0.018)
    assert capture_time(0.01692, 0.0) == 0.01692
    vision = VisionSystem(VisionConfig(latency_frames=0, dropout_probability=0.0),
                          source_step=0.002)
    rows = run_frames(vision, 4)
    for t, _, _, t_meas, _, _ in rows:
        assert t_meas == pytest.approx(math.ceil(t / 0.002) * 0.002)
        assert 0.0 < t_meas - t < 0.002


def test_frames_on_the_plant_grid_are_refused():
    with pytest.raises(ConfigError, match="grid"):
        VisionSystem(VisionConfig(offset=0.0), source_step=0.002)


def test_config_rejects_bad_values_by_name_and_loads_from_a_dict():
    with pytest.raises(ConfigError, match="dropout_probability"):
        VisionConfig(dropout_probability=1.5)
    with pytest.raises(ConfigError, match="view_min"):
        VisionConfig(view_min=(2.0, -3.6, -0.95))
    with pytest.raises(ConfigError, match="latency_frames"):
        VisionConfig(latency_frames=-1)
    cfg = from_dict(VisionConfig, {"noise_std": [0.001, 0.002, 0.001], "seed": 4})
    assert cfg.noise_std == (0.001, 0.002, 0.001) and cfg.seed == 4
