"""The perception configs: loadable from plain data and YAML, bad timing rejected by name."""

import pytest

from tabletennis.config import from_dict, load_yaml, to_dict
from tabletennis.errors import ConfigError
from tabletennis.perception.config import (EstimatorConfig, PerceptionConfig, PredictorConfig,
                                           VisionConfig)


def test_round_trip_through_plain_data_and_yaml(tmp_path):
    cfg = PerceptionConfig(vision=VisionConfig(seed=5, dropout_probability=0.1),
                           estimator=EstimatorConfig(acceleration_psd=0.05),
                           predictor=PredictorConfig(max_step=0.02))
    assert from_dict(PerceptionConfig, to_dict(cfg)) == cfg
    path = tmp_path / "perception.yaml"
    path.write_text("vision:\n  seed: 9\n  noise_std: [0.002, 0.004, 0.002]\n"
                    "estimator:\n  max_coast: 0.2\n")
    loaded = load_yaml(PerceptionConfig, path)
    assert loaded.vision.seed == 9 and loaded.vision.noise_std == (0.002, 0.004, 0.002)
    assert loaded.estimator.max_coast == 0.2 and loaded.predictor == PredictorConfig()


def test_timing_must_nest_inside_one_camera_period():
    with pytest.raises(ConfigError, match="estimator.period"):
        PerceptionConfig(estimator=EstimatorConfig(period=0.01))
    with pytest.raises(ConfigError, match="delay"):
        PerceptionConfig(estimator=EstimatorConfig(delay=0.01), predictor=PredictorConfig(delay=0.01))
    with pytest.raises(ConfigError, match="unknown field"):
        from_dict(PerceptionConfig, {"camera": {}})
