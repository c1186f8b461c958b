"""The hitting-plane prediction: the coarse rollout against a fine reference, statuses, the system."""

import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from tabletennis.ball.model import BallState, PlaneCrossing
from tabletennis.frames import HittingPlaneConfig, SceneConfig
from tabletennis.perception.config import PredictorConfig
from tabletennis.perception.predictor import (HittingPlanePredictor, PredictionStatus, predict_hit,
                                              prediction_model)

from ..support import thesis_model

PLANE = HittingPlaneConfig()
SCENE = SceneConfig()
FINE = thesis_model(max_step=1e-3)
COARSE = prediction_model(thesis_model())
CONFIG = PredictorConfig()
SERVES = [BallState.make(0.0, [0.1, -3.1, -0.6], [0.3, 5.5, 1.6]),
          BallState.make(0.0, [0.0, -3.2, -0.65], [-0.5, 7.0, 1.2]),
          BallState.make(0.0, [-0.2, -2.0, -0.3], [0.2, 4.0, -1.0])]


@pytest.mark.parametrize("state", SERVES)
def test_coarse_rollout_matches_the_fine_reference_through_the_bounce(state):
    pred = predict_hit(COARSE, state, PLANE, CONFIG)
    ref = FINE.simulate(state, 3.0, planes=(PlaneCrossing("hp", 1, PLANE.y),), stop_on=("hp",))
    assert pred.status is PredictionStatus.OK and ref.stopped_by == "hp"
    c = ref.crossings[0]
    assert abs(pred.t_hit - c.t) < 1e-4
    assert np.linalg.norm(pred.p_WHit - c.p) < 1e-3
    assert np.linalg.norm(pred.v_WHit - c.v) < 1e-3
    bounce = ref.impacts[0]
    assert bounce.surface == "table" and SCENE.on_robot_half(bounce.p)
    assert np.linalg.norm(pred.p_WBounce - bounce.p) < 1e-3
    assert pred.p_WHit[1] == pytest.approx(PLANE.y, abs=1e-5)   # RK4 flown to the cubic's root


def test_statuses_of_balls_that_will_not_be_hit():
    past = BallState.make(0.0, [0.0, -0.1, -0.5], [0.0, 3.0, 0.0])
    assert predict_hit(COARSE, past, PLANE, CONFIG).status is PredictionStatus.ALREADY_PAST
    away = BallState.make(0.0, [0.0, -1.0, -0.5], [0.0, -3.0, 1.0])
    assert predict_hit(COARSE, away, PLANE, CONFIG).status is PredictionStatus.NOT_APPROACHING
    into_net = BallState.make(0.0, [0.0, -2.8, -0.8], [0.0, 6.0, 0.0])
    pred = predict_hit(COARSE, into_net, PLANE, CONFIG)
    assert pred.status is PredictionStatus.NEVER_REACHES and not pred.valid
    assert math.isnan(pred.t_hit) and np.all(np.isnan(pred.p_WHit))


def test_the_plane_is_a_parameter():
    near = predict_hit(COARSE, SERVES[0], HittingPlaneConfig(y=-0.25), CONFIG)
    far = predict_hit(COARSE, SERVES[0], HittingPlaneConfig(y=-0.05), CONFIG)
    assert near.valid and far.valid and near.t_hit < far.t_hit
    assert near.p_WHit[1] == pytest.approx(-0.25) and far.p_WHit[1] == pytest.approx(-0.05)


class Driver:
    def __init__(self):
        self.sys = HittingPlanePredictor(CONFIG, model=thesis_model(), plane=PLANE)
        self.sim = Simulator(self.sys)
        self.k = 0

    def run(self, x, t_est, has=True, track=1):
        ctx = self.sim.get_mutable_context()
        self.sys.GetInputPort("x_hat").FixValue(ctx, np.asarray(x, float))
        self.sys.GetInputPort("t_estimate").FixValue(ctx, [t_est])
        self.sys.GetInputPort("has_track").FixValue(ctx, [1.0 if has else 0.0])
        self.sys.GetInputPort("track_id").FixValue(ctx, [float(track)])
        self.sim.AdvanceTo(self.k / 60.0 + self.sys.config.delay + 1e-4)
        self.k += 1
        c = self.sim.get_context()
        return {n: self.sys.GetOutputPort(n).Eval(c).copy()
                for n in ("valid", "t_hit", "p_WHit", "v_WHit", "p_WBounce", "status")}


def test_system_outputs_the_prediction_in_absolute_time_and_keeps_the_bounce():
    d = Driver()
    state = SERVES[0].__class__.make(0.3, SERVES[0].p, SERVES[0].v)   # the estimate is of t = 0.3
    out = d.run(np.concatenate([state.p, state.v]), 0.3)
    pred = predict_hit(COARSE, state, PLANE, CONFIG)
    assert out["valid"][0] == 1.0 and out["status"][0] == PredictionStatus.OK
    assert out["t_hit"][0] == pytest.approx(pred.t_hit) and pred.t_hit > 0.3
    np.testing.assert_allclose(out["p_WHit"], pred.p_WHit)
    np.testing.assert_allclose(out["v_WHit"], pred.v_WHit)
    bounce = out["p_WBounce"].copy()
    # After the bounce the rollout has none; the same track keeps the one predicted before.
    after = FINE.simulate(state, pred.t_bounce + 0.05).final
    out2 = d.run(np.concatenate([after.p, after.v]), after.t)
    assert out2["valid"][0] == 1.0
    np.testing.assert_allclose(out2["p_WBounce"], bounce)
    # A new track does not inherit it.
    out3 = d.run(np.concatenate([after.p, after.v]), after.t, track=2)
    assert np.all(np.isnan(out3["p_WBounce"]))


def test_system_without_a_track_says_so():
    out = Driver().run(np.zeros(6), 0.0, has=False)
    assert out["valid"][0] == 0.0 and out["status"][0] == PredictionStatus.NO_TRACK
    assert math.isnan(out["t_hit"][0])


def test_config_rejects_bad_values_by_name():
    from tabletennis.errors import ConfigError
    with pytest.raises(ConfigError, match="horizon"):
        PredictorConfig(horizon=0.0)
