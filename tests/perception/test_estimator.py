"""BallEstimator on fixed input ports: convergence, consistency, outliers, gaps, and new balls."""

import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from tabletennis.ball.model import BallState
from tabletennis.errors import ConfigError
from tabletennis.perception.config import EstimatorConfig, VisionConfig
from tabletennis.perception.estimator import BallEstimator
from tabletennis.perception.vision import frame_rng, measure

from ..support import thesis_model

T = 1.0 / 60.0
MODEL = thesis_model(max_step=1e-3)
CAMERA = VisionConfig(dropout_probability=0.0, outlier_probability=0.0)
SERVE = BallState.make(0.0, [0.1, -3.1, -0.6], [0.3, 5.5, 1.6])


class Driver:
    """The estimator alone in a Simulator; `frame` fixes one measurement and runs its update."""

    def __init__(self, config=None):
        self.est = BallEstimator(config or EstimatorConfig(), model=MODEL)
        self.sim = Simulator(self.est)
        self.k = 0

    def frame(self, z, t_meas, valid=True):
        ctx = self.sim.get_mutable_context()
        self.est.GetInputPort("p_WBall_measured").FixValue(
            ctx, np.full(3, np.nan) if z is None else np.asarray(z, float))
        self.est.GetInputPort("t_measured").FixValue(ctx, [t_meas])
        self.est.GetInputPort("measurement_valid").FixValue(ctx, [1.0 if valid else 0.0])
        self.sim.AdvanceTo(self.k * T + self.est.config.delay + 1e-4)
        self.k += 1

    def out(self, name):
        return self.est.GetOutputPort(name).Eval(self.sim.get_context()).copy()


_FLIGHTS: dict = {}


def truth(state, t):
    """The reference flight of `state` at time t (flown frame by frame, cached per state)."""
    key = (state.t, *state.p, *state.v)
    flight = _FLIGHTS.setdefault(key, [state])
    while flight[-1].t < t - 1e-12:
        flight.append(MODEL.simulate(flight[-1], flight[-1].t + T / 4).final)
    k = int(round((t - state.t) / (T / 4)))
    return flight[k]


def feed(driver, state, n, seed=0, camera=CAMERA, t0=0.0, record=None):
    """Feeds n frames of `state`'s flight (frame k captured at t0 + k T)."""
    for k in range(n):
        t = t0 + k * T
        b = truth(state, t)
        z, kind = measure(b.p, frame_rng(seed, k + int(round(t0 / T))), camera)
        driver.frame(None if kind.name in ("DROPOUT", "OUT_OF_VIEW") else z, t,
                     kind.name in ("GOOD", "OUTLIER"))
        if record is not None:
            record.append((b, driver.out("x_hat"), driver.out("P").reshape(6, 6),
                           driver.out("has_track")[0]))


def test_no_track_until_three_agreeing_measurements_then_one():
    d = Driver()
    feed(d, SERVE, 2)
    assert d.out("has_track")[0] == 0.0 and d.out("track_id")[0] == 0.0
    feed(d, SERVE, 1, t0=2 * T)
    assert d.out("has_track")[0] == 1.0 and d.out("track_id")[0] == 1.0
    assert d.out("t_estimate")[0] == pytest.approx(2 * T)


def test_after_ten_frames_errors_are_below_the_camera_noise():
    pos, vel = [], []
    for seed in range(12):
        d = Driver()
        rec = []
        feed(d, SERVE, 10, seed=seed, record=rec)
        b, x, _, has = rec[-1]
        assert has == 1.0
        pos.append(np.linalg.norm(x[:3] - b.p))
        vel.append(np.linalg.norm(x[3:] - b.v))
    noise_rms = np.linalg.norm(CAMERA.noise_std)
    assert math.sqrt(np.mean(np.square(pos))) < noise_rms
    assert math.sqrt(np.mean(np.square(vel))) < 0.1


def test_errors_are_inside_the_covariance_through_a_bounce():
    # Normalised estimation error squared over a whole flight, averaged over seeds: a consistent
    # filter gives 6 on average; accept up to twice that (the model's small stagger bias).
    nees = []
    for seed in range(6):
        d = Driver()
        rec = []
        feed(d, SERVE, 45, seed=seed, record=rec)
        for b, x, P, has in rec[5:]:
            e = x - np.concatenate([b.p, b.v])
            nees.append(float(e @ np.linalg.solve(P, e)))
    assert np.mean(nees) < 12.0
    bounce = MODEL.first_bounce(SERVE)
    assert bounce is not None and bounce.t < 44 * T     # the flight did bounce


def test_outliers_are_gated_out_and_do_not_move_the_estimate():
    d = Driver()
    feed(d, SERVE, 15)
    before = d.out("updates")[0]
    t = 15 * T
    b = truth(SERVE, t)
    d.frame(b.p + np.array([0.0, 0.0, 0.3]), t)
    assert d.out("updates")[0] == before                 # rejected
    assert np.linalg.norm(d.out("x_hat")[:3] - b.p) < 0.01
    assert d.out("has_track")[0] == 1.0 and d.out("track_id")[0] == 1.0


def test_dropouts_and_outliers_do_not_break_the_track():
    camera = VisionConfig(dropout_probability=0.2, outlier_probability=0.05)
    d = Driver()
    rec = []
    feed(d, SERVE, 50, seed=3, camera=camera, record=rec)
    assert d.out("track_id")[0] == 1.0
    first = next(k for k, r in enumerate(rec) if r[3] == 1.0)
    assert first < 8 and all(has == 1.0 for *_, has in rec[first:])
    b, x, _, _ = rec[-1]
    assert np.linalg.norm(x[:3] - b.p) < 0.02


def test_a_jump_to_a_new_ball_restarts_the_track():
    d = Driver()
    feed(d, SERVE, 12)
    other = BallState.make(12 * T, [-0.4, -3.0, -0.5], [-0.2, 6.0, 1.0])
    feed(d, other, 6, t0=12 * T)
    assert d.out("track_id")[0] == 2.0 and d.out("has_track")[0] == 1.0
    b = truth(other, 17 * T)
    assert np.linalg.norm(d.out("x_hat")[:3] - b.p) < 0.02


def test_a_gap_drops_the_track_and_the_ball_reappearing_starts_another():
    d = Driver()
    feed(d, SERVE, 10)
    for k in range(10, 18):                       # 8 frames without a measurement > max_coast
        d.frame(None, k * T, valid=False)
    assert d.out("has_track")[0] == 0.0
    feed(d, SERVE, 4, t0=18 * T)
    assert d.out("has_track")[0] == 1.0 and d.out("track_id")[0] == 2.0


def test_config_rejects_bad_values_by_name():
    with pytest.raises(ConfigError, match="gate_probability"):
        EstimatorConfig(gate_probability=1.0)
    with pytest.raises(ConfigError, match="reinit_rejections"):
        EstimatorConfig(reinit_rejections=2)
    with pytest.raises(ConfigError, match="max_step"):
        EstimatorConfig(max_step=0.0)
