"""The two impact modes and the reference model agree on the same serves."""

from __future__ import annotations

import numpy as np
import pytest

from tabletennis.ball.flight import fly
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


def _plant_bounce(mode, serve):
    """(e_n, e_t) of the serve's bounce from the plant's own ball states 4 ms either side of it
    (flown to the bounce's instant by the flight equation), and the plant state 4 ms after it."""
    config = WorldConfig(mode=mode)
    world = free_arm_world(config, q0=np.array([2.0, 0.5, 0, 1.5, 0, 0, 0]))
    world.schedule_launch(serve)
    states = []
    while world.time < serve.t + 0.9:
        world.advance_to(world.time + 1e-3 if mode is ImpactMode.COMPLIANT else
                         world.time + config.event.time_step)
        states.append(world.ball_state_at_now())
    t_c = next(i.t for i in world.impacts if i.surface == "table")
    before = [b for b in states if b.t <= t_c - 4e-3][-1]
    after = next(b for b in states if b.t >= t_c + 4e-3)
    _, v_in = fly(before.p, before.v, before.w, t_c - before.t, config.ball, max_step=1e-4)
    _, v_out = fly(after.p, after.v, after.w, t_c - after.t, config.ball, max_step=1e-4)
    e_n = -v_out[2] / v_in[2]
    e_t = np.linalg.norm(v_out[:2]) / np.linalg.norm(v_in[:2])
    return e_n, e_t, after


@pytest.mark.parametrize("k", range(len(SERVES)))
def test_after_the_bounce_the_modes_agree_where_compliant_contact_holds_the_coefficients(k):
    # Coefficients from each plant's own states (not from the impact records). Measured (serves
    # 0 / 1 / 2): compliant e_n 0.922 / 0.931 / 0.927 against event mode's 0.920; e_t 0.810 /
    # 0.844 / 0.829 against 0.730 (at these shallow bounces, 28 degrees, compliant friction keeps
    # more of the ball's speed along the table than the thesis law; it was tuned to 0.73 at a
    # 37 degree bounce); the balls pass the robot's end 0.82 / 0.62 / 0.50 cm apart. With the
    # thesis's table restitution 10 % lower (event mode and the reference model), e_n differs by
    # 0.09-0.10 and the balls pass 3.0-3.7 cm apart.
    serve = SERVES[k]
    e_n_event, e_t_event, _ = _plant_bounce(ImpactMode.EVENT, serve)
    e_n, e_t, after = _plant_bounce(ImpactMode.COMPLIANT, serve)
    assert abs(e_n - e_n_event) < 0.02
    assert abs(e_t - e_t_event) < 0.15
    plane = PlaneCrossing("end", 1, SCENE.y_robot_end)
    ref = thesis_model().simulate(serve, serve.t + 0.9, planes=(plane,), stop_on=("end",))
    # Fly the compliant plant's post-bounce state with the reference model to the robot's end plane.
    fwd = thesis_model().simulate(after, after.t + 0.5, planes=(plane,), stop_on=("end",))
    assert np.linalg.norm(fwd.final.p - ref.final.p) < 0.015
