"""The two impact modes and the reference model agree on the same serves."""

from __future__ import annotations

import numpy as np
import pytest

from tabletennis.ball.model import BallState, PlaneCrossing
from tabletennis.world.config import ImpactMode, WorldConfig

from ..support import thesis_model

from .conftest import free_arm_world

SCENE = WorldConfig().scene

# Serves from behind the opponent's end line onto the robot's half (launcher-like states), seeded.
_rng = np.random.default_rng(7)
SERVES = [BallState.make(0.05, [_rng.uniform(-0.3, 0.3), SCENE.y_opponent_end - 0.2,
                                SCENE.table_top_z + _rng.uniform(0.25, 0.35)],
                         [_rng.uniform(-0.3, 0.3), _rng.uniform(6.5, 7.5), _rng.uniform(1.0, 1.4)])
          for _ in range(3)]


def _run(mode, serve):
    world = free_arm_world(WorldConfig(mode=mode), q0=np.array([2.0, 0.5, 0, 1.5, 0, 0, 0]))
    world.schedule_launch(serve)
    world.advance_to(serve.t + 0.9)
    return [i for i in world.impacts if i.surface == "table"]


@pytest.mark.parametrize("k", range(len(SERVES)))
def test_bounce_points_and_times_agree_across_modes(k):
    serve = SERVES[k]
    ref = thesis_model().simulate(serve, serve.t + 0.9, max_impacts=1).impacts[0]
    assert ref.surface == "table" and SCENE.on_robot_half(ref.p)
    for mode in (ImpactMode.EVENT, ImpactMode.COMPLIANT):
        bounce = _run(mode, serve)[0]
        assert np.linalg.norm(bounce.p - ref.p) < 0.01, mode
        assert abs(bounce.t - ref.t) < 1e-3, mode
        if mode is ImpactMode.EVENT:
            # Event mode resolves the bounce with the reference law itself: far tighter (the
            # plant's flight to it differs by its held drag, ~1e-4 m after 0.4 s).
            assert np.linalg.norm(bounce.p - ref.p) < 5e-4
            assert abs(bounce.t - ref.t) < 1e-4
            np.testing.assert_allclose(bounce.v_after, ref.v_after, atol=2e-3)


def test_after_the_bounce_the_modes_agree_where_compliant_contact_holds_the_coefficients():
    serve = SERVES[0]
    plane = PlaneCrossing("end", 1, SCENE.y_robot_end)
    ref = thesis_model().simulate(serve, serve.t + 0.9, planes=(plane,), stop_on=("end",))
    compliant = _run(ImpactMode.COMPLIANT, serve)[0]
    # Fly the compliant post-bounce state with the reference model to the robot's end plane.
    after = BallState.make(compliant.t, compliant.p, compliant.v_after)
    fwd = thesis_model().simulate(after, after.t + 0.5, planes=(plane,), stop_on=("end",))
    # The bounce restores 0.92 / 0.73 within the tolerances above, so the balls pass the robot's end
    # within a few centimetres of each other.
    assert np.linalg.norm(fwd.final.p - ref.final.p) < 0.05
