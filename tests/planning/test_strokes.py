import numpy as np
import pytest

from tabletennis.errors import ConfigError
from tabletennis.frames import SceneConfig
from tabletennis.planning.ik import HittingIK, IKConfig
from tabletennis.planning.strokes import STROKES, StrokeKind, stroke_for


@pytest.fixture(scope="module")
def ik():
    return HittingIK(IKConfig(limit_margin=0.0), scene=SceneConfig())


def test_postures_are_far_from_joint_limits_and_clear_of_the_table(ik):
    for stroke in STROKES.values():
        for name in ("rest", "backswing", "comfort", "finish"):
            q = getattr(stroke, name)
            margin = np.min(np.minimum(q - ik.q_lo, ik.q_hi - q))
            assert margin >= 0.35, (stroke.kind, name, margin)
            assert ik.table_violation(q) == "", (stroke.kind, name)
        assert np.min(np.minimum(stroke.comfort - ik.q_lo, ik.q_hi - stroke.comfort)) >= 0.5


def test_postures_put_the_blade_where_they_were_designed(ik):
    for stroke in STROKES.values():
        for q, p in ((stroke.comfort, stroke.p_WComfort), (stroke.backswing, stroke.p_WBackswing),
                     (stroke.finish, stroke.p_WFinish)):
            p_WR, z_WR = ik.racket_pose(q)
            assert np.linalg.norm(p_WR - p) < 0.02      # postures stored to 0.01 rad
            assert z_WR[1] < -0.8                         # blade faces the opponent
        # the backswing is behind the hitting plane, the finish in front of it
        assert stroke.p_WBackswing[1] > stroke.p_WComfort[1] > stroke.p_WFinish[1]


def test_regions_pick_two_forehands_and_a_backhand():
    kinds = [stroke_for(np.array([x, -0.15, -0.5])).kind for x in np.linspace(-0.9, 0.9, 19)]
    assert kinds[0] is StrokeKind.FOREHAND_WIDE and kinds[-1] is StrokeKind.BACKHAND
    assert set(kinds) == set(StrokeKind)
    assert kinds == sorted(kinds)                 # regions are contiguous along x
    with pytest.raises(ConfigError):
        stroke_for(np.array([np.inf, 0.0, 0.0]))


def test_the_central_waiting_posture_is_nearer_every_backswing_and_clear_of_the_table():
    from tabletennis.frames import SceneConfig
    from tabletennis.planning.clearance import ClearanceConfig, TableClearance
    from tabletennis.planning.strokes import CENTRAL, READY
    clearance = TableClearance(ClearanceConfig(), scene=SceneConfig())
    v_max = clearance.limits.v_max
    backswings = np.array([s.backswing for s in STROKES.values()])
    np.testing.assert_allclose(CENTRAL, 0.5 * (backswings.min(0) + backswings.max(0)), atol=0.006)
    worst = lambda q: float(np.max(np.abs(backswings - q) / v_max))
    assert worst(CENTRAL) < 0.37 and worst(READY) > 0.6
    assert clearance.distance(CENTRAL) > 0.05
    assert clearance.violation(CENTRAL) == ""
