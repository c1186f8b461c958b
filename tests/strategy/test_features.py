import math

import numpy as np
import pytest

from tabletennis.config import from_dict
from tabletennis.errors import ConfigError
from tabletennis.strategy.features import (FEATURE_NAMES, INDEX, FeatureConfig, bounce_angles,
                                           cell_centres, stroke_features)

Y_NET, HALF_W, HALF_L = -1.67, 0.7625, 1.37


def test_cell_probability_at_a_cell_centre_by_hand():
    # The centre of the middle cell (u = 0, l = 1.37 / 2): its 8 neighbours lie 1.525/3 sideways,
    # 1.37/3 in depth, or both; Pr = 1 / (1 + sum_j exp(-eps d_j^2)) with eps = 8.
    du, dl = 1.525 / 3, 1.37 / 3
    expected = 1.0 / (1 + 2 * math.exp(-8 * du**2) + 2 * math.exp(-8 * dl**2)
                      + 4 * math.exp(-8 * (du**2 + dl**2)))
    F = stroke_features([[0.0, Y_NET - 0.5 * HALF_L]], 5.0, 0.0, 0.3, [[0.0, -3.5]], [[0, 0]])
    assert F[0, INDEX["cell_mid_middle"]] == pytest.approx(expected, rel=1e-12)
    assert F[0, :9].sum() == pytest.approx(1.0)
    # the backhand (-x) and forehand (+x) neighbours are equally likely
    assert F[0, INDEX["cell_mid_backhand"]] == pytest.approx(F[0, INDEX["cell_mid_forehand"]])


def test_cell_order_depth_then_side():
    c = cell_centres()
    assert c[INDEX["cell_short_backhand"]][0] < 0 < c[INDEX["cell_short_forehand"]][0]
    assert c[INDEX["cell_short_middle"]][1] < c[INDEX["cell_long_middle"]][1]


def test_scripted_stroke_matches_hand_computed_values():
    # Bounce 0.3 m before the far end line and 0.2 m inside the +x side line; opponent's hand at
    # x = -0.4375, y = -3.54 moving +0.5 m/s along x; ball at 7.5 m/s, alpha_y 0.2, alpha_z 0.3.
    p_b = [[0.5625, -2.74]]
    F = stroke_features(p_b, 7.5, 0.2, 0.3, [[-0.4375, -3.54]], [[0.5, 0.0]], [1.0])[0]
    assert F[INDEX["edge_depth"]] == pytest.approx(math.exp(-1.5 * 0.3))
    assert F[INDEX["edge_side"]] == pytest.approx(math.exp(-1.5 * 0.2))
    # depth distance |(-1.67 + 3.54) - (-1.67 + 2.74)| = 0.8 m over 2.5 m; sideways 1 m over 1.5 m
    assert F[INDEX["dist_opp_depth"]] == pytest.approx(0.8 / 2.5)
    assert F[INDEX["dist_opp_side"]] == pytest.approx(1.0 / 1.5)
    # elbow at (u, l) = (-0.4375 - 0.2, 1.87 + 0.15); the ball's line reaches depth 2.02 at
    # u = 0.5625 + tan(0.2) (2.02 - 1.07)
    miss = (-0.6375) - (0.5625 + math.tan(0.2) * (2.02 - 1.07))
    assert F[INDEX["elbow"]] == pytest.approx(math.exp(-abs(miss)))
    assert F[INDEX["speed"]] == pytest.approx(0.5)
    assert F[INDEX["opp_motion"]] == pytest.approx(10 * (-1.0) * 0.5 / 10)
    assert F[INDEX["alpha_y"]] == pytest.approx(0.2 / 0.7)
    assert F[INDEX["alpha_z"]] == pytest.approx(0.3)
    assert F[INDEX["smash"]] == 0.0
    assert F[INDEX["win_loss"]] == 1.0


def test_smash_threshold_and_scaling_ranges():
    F = stroke_features([[0.0, -2.5]] * 3, [9.99, 10.01, 40.0], [-2.0, 0.0, 2.0], [0.1, 0.2, 3.0],
                        [[3.0, -3.5]] * 3, [[-30.0, 0.0]] * 3, [-1, 0, 1])
    np.testing.assert_array_equal(F[:, INDEX["smash"]], [0, 1, 1])
    assert F[2, INDEX["speed"]] == 1.0
    np.testing.assert_array_equal(F[:, INDEX["alpha_y"]], [-1, 0, 1])
    assert F[2, INDEX["alpha_z"]] == 1.0
    assert np.all(np.abs(F[:, INDEX["opp_motion"]]) <= 1)
    np.testing.assert_array_equal(F[:, INDEX["win_loss"]], [-1, 0, 1])
    signed = {INDEX["alpha_y"], INDEX["opp_motion"], INDEX["win_loss"]}
    others = [i for i in range(len(FEATURE_NAMES)) if i not in signed]
    assert F[:, others].min() >= 0 and F[:, others].max() <= 1


def test_bounce_angles():
    ay, az = bounce_angles([[1.0, -8.0, -3.0], [-1.0, -8.0, -3.0]])
    assert ay[0] == pytest.approx(math.atan2(1, 8)) and ay[1] == pytest.approx(-ay[0])
    assert az[0] == pytest.approx(math.atan2(3, math.sqrt(65)))


def test_feature_config_is_checked():
    with pytest.raises(ConfigError, match="cell_shape"):
        FeatureConfig(cell_shape=0.0)
    with pytest.raises(ConfigError, match="unknown"):
        from_dict(FeatureConfig, {"cell_shap": 1.0})
