"""BallEstimator on fixed input ports: convergence, consistency, outliers, gaps, and new balls."""

import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from tabletennis.ball.model import BallState
from tabletennis.errors import ConfigError
from tabletennis.perception.config import EstimatorConfig, VisionConfig
from tabletennis.perception.ekf_model import FilterDynamics
from tabletennis.perception.estimator import BallEstimator, BallFilter, empty_state, estimate_of
from tabletennis.perception.vision import MeasurementKind, frame_rng, measure
from tabletennis.world.launcher import Launcher, LauncherConfig

from ..support import SCENE, thesis_model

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


def _ball_filter() -> BallFilter:
    config = EstimatorConfig()
    return BallFilter(config, FilterDynamics(MODEL.ball, MODEL.impacts.table, SCENE,
                                             config.max_step))


def _step_and_report(filt: BallFilter, s: np.ndarray, t: float, z) -> tuple[bool, np.ndarray]:
    """Steps the filter state s (in place) with measurement z at t; (whether z was taken in: the
    track kept and the estimate moved off the prediction alone, that prediction's x)."""
    prior = s.copy()
    filt.step(prior, t, None)
    track = estimate_of(s)[4]
    filt.step(s, t, z)
    x, x_prior = estimate_of(s)[0], estimate_of(prior)[0]
    return estimate_of(s)[4] == track and not np.array_equal(x, x_prior), x_prior


def _launcher_flight(serve, n_after_bounce=15):
    """The frames (t, true state) of a launcher serve relaunched at t = 0, to n frames past its
    bounce."""
    start = BallState.make(0.0, serve.launch.p, serve.launch.v)
    n = int(MODEL.first_bounce(start).t / T) + n_after_bounce
    state, frames = start, []
    for k in range(n):
        state = MODEL.simulate(state, k * T).final
        frames.append((k * T, state))
    return frames


def test_good_measurements_are_gated_out_about_as_rarely_as_the_gate_says():
    # Launcher serves (net cleared, some lobs out of view at their top) seen by a camera that gives
    # only good measurements, each tracked to 15 frames past its bounce. The 0.999 gate should
    # reject 0.1 % of them if the filter's covariance is right. Measured: 2 of 3230 (0.06 %); with
    # the gate halved (d^2 < 8.1) 93 (2.9 %), which this bound catches.
    filt = _ball_filter()
    measured = rejected = 0
    for i, serve in enumerate(Launcher(LauncherConfig(seed=6), model=MODEL).serves(60)):
        s = empty_state()
        for k, (t, b) in enumerate(_launcher_flight(serve)):
            z, kind = measure(b.p, frame_rng(1000 + i, k), CAMERA)
            z = z if kind is MeasurementKind.GOOD else None
            if z is None or not estimate_of(s)[2]:
                filt.step(s, t, z)
                continue
            taken, _ = _step_and_report(filt, s, t, z)
            measured += 1
            rejected += not taken
    assert measured > 3000
    assert rejected / measured < 0.005


@pytest.mark.parametrize("serve_index", range(4))
def test_a_measurement_5_sigma_off_is_rejected_and_one_3_5_sigma_off_is_taken(serve_index):
    # The gate (0.999, d^2 < 16.3, d < 4.03 sigma of the innovation) sits between the two: the
    # outliers of the other tests are 8 sigma or more away, which a gate 3x wider still rejects.
    filt = _ball_filter()
    R = np.diag(np.square(EstimatorConfig().measurement_std))
    serve = Launcher(LauncherConfig(seed=6), model=MODEL).serves(serve_index + 1)[-1]
    frames = _launcher_flight(serve, n_after_bounce=10)
    bounce_frame = int(MODEL.first_bounce(BallState.make(0.0, serve.launch.p, serve.launch.v)).t / T)
    checked = {8, 14, bounce_frame + 6, bounce_frame + 9}   # tracked, away from the bounce
    rng = np.random.default_rng(serve_index)
    s = empty_state()
    for k, (t, b) in enumerate(frames):
        z, _ = measure(b.p, frame_rng(2000 + serve_index, k), CAMERA)
        if k in checked:
            assert estimate_of(s)[2], f"no track at frame {k}"
            prior = s.copy()
            filt.step(prior, t, None)
            S = estimate_of(prior)[1][:3, :3] + R
            L = np.linalg.cholesky(S)
            for sigmas, expected in ((5.0, False), (3.5, True)):
                u = rng.normal(size=3)
                off = estimate_of(prior)[0][:3] + sigmas * L @ (u / np.linalg.norm(u))
                trial = s.copy()
                taken, x_prior = _step_and_report(filt, trial, t, off)
                assert taken is expected, f"{sigmas} sigma at frame {k}: taken {taken}"
                if not taken:
                    np.testing.assert_array_equal(estimate_of(trial)[0], x_prior)
        filt.step(s, t, z)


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
