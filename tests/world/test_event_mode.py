"""Event mode: second-order flight in the plant, exact coefficients, and no racket hit ever missed."""

from __future__ import annotations

import numpy as np
import pytest

from tabletennis.ball.flight import fly
from tabletennis.ball.model import BallModel, BallState
from tabletennis.ball.params import BallParams, ImpactConfig, ImpactLaw
from tabletennis.world.config import EventConfig, ImpactMode, WorldConfig

from .conftest import Q_READY, free_arm_world, held_arm_world

SCENE = WorldConfig().scene


def _serve(t=0.0, spin=(0.0, 0.0, 0.0)):
    """A serve from the opponent's end onto the robot's half."""
    return BallState.make(t, [0.1, SCENE.y_opponent_end - 0.1, SCENE.table_top_z + 0.25],
                          [-0.1, 5.2, 1.2], spin)


def _flight_error(event: EventConfig) -> float:
    cfg = WorldConfig(event=event)
    world = free_arm_world(cfg)
    s0 = BallState.make(0.0, [0.0, -3.6, 0.5], [0.2, 5.0, 3.0])   # far above the table: no impact
    world.schedule_launch(s0)
    world.advance_to(0.4)
    got = world.ball_state_at_now()
    p_ref, v_ref = fly(s0.p, s0.v, s0.w, 0.4, cfg.ball, max_step=1e-4)
    assert np.linalg.norm(got.v - v_ref) < 1e-3
    return float(np.linalg.norm(got.p - p_ref))


def test_plant_flight_is_second_order_and_matches_the_reference():
    # Drag evaluated at every step: the staggered plant flight is second order in the step.
    e1 = _flight_error(EventConfig(time_step=0.001, drag_hold_steps=1))
    e2 = _flight_error(EventConfig(time_step=0.002, drag_hold_steps=1))
    assert e2 < 2e-5 and 3.0 < e2 / e1 < 5.0          # 2^2 = 4
    # The default holds the time-centred drag for 5 steps: still far below a millimetre.
    assert _flight_error(EventConfig()) < 1e-4


def test_magnus_force_in_the_plant_matches_the_reference_flight():
    ball = BallParams(magnus=True)
    cfg = WorldConfig(ball=ball)
    world = free_arm_world(cfg)
    s0 = BallState.make(0.0, [0.0, -3.6, 0.5], [0.0, 5.0, 2.0], [-150.0, 0.0, 40.0])
    world.schedule_launch(s0)
    world.advance_to(0.4)
    got = world.ball_state_at_now()
    p_ref, _ = fly(s0.p, s0.v, s0.w, 0.4, ball, max_step=1e-4)
    p_plain, _ = fly(s0.p, s0.v, s0.w, 0.4, BallParams(), max_step=1e-4)
    assert np.linalg.norm(p_ref - p_plain) > 0.05          # the spin matters ...
    assert np.linalg.norm(got.p - p_ref) < 1e-4            # ... and the plant has it


@pytest.mark.parametrize("law", [ImpactLaw.THESIS, ImpactLaw.RIGID_SPHERE])
def test_table_coefficients_are_exact_in_the_plants_own_states(law):
    cfg = WorldConfig(impacts=ImpactConfig(law=law))
    world = free_arm_world(cfg)
    s0 = BallState.make(0.0, [0.05, -1.2, SCENE.table_top_z + 0.3], [0.3, 2.5, 0.5])
    world.schedule_launch(s0)
    h = cfg.event.time_step
    model = BallModel(cfg.ball, cfg.impacts, cfg.scene)
    before = after = None
    for k in range(1, 400):
        world.advance_to(k * h)
        if world.impacts:
            after = world.ball_state_at_now()
            break
        before = world.ball_state_at_now()
    t_imp = world.impacts[0].t
    # From the plant's state before the step: fly to the contact; from the state after: fly back.
    hit = model.simulate(before, t_imp + 1e-3, max_impacts=1).impacts[0]
    assert hit.t == pytest.approx(t_imp, abs=1e-9)
    p_back, v_back = fly(after.p, after.v, after.w, t_imp - after.t, cfg.ball, max_step=1e-4)
    v_in = hit.v_before
    if law is ImpactLaw.THESIS:
        assert -v_back[2] / v_in[2] == pytest.approx(0.92, abs=1e-6)
        assert v_back[0] / v_in[0] == pytest.approx(0.73, abs=1e-6)
        assert v_back[1] / v_in[1] == pytest.approx(0.73, abs=1e-6)
    else:
        assert -v_back[2] / v_in[2] == pytest.approx(0.92, abs=1e-6)
        # Friction changes the spin; the plant carries it.
        assert np.linalg.norm(after.w) > 1.0


def test_no_racket_hit_is_missed_at_any_speed(rng):
    """Balls aimed at the swinging blade are hit; balls aimed just past its rim are not."""
    cfg = WorldConfig()
    blade_r = None
    results = []
    for case in range(12):
        hit_expected = case % 3 != 2
        q0 = Q_READY + rng.uniform(-0.2, 0.2, 7)
        v0 = rng.uniform(-1.0, 1.0, 7) * np.array([3.0, 3.0, 5.0, 5.0, 10.0, 10.0, 15.0])
        t_hit = 0.05 + 0.002 * rng.integers(0, 20)
        # Run 1: the arm alone; where is the racket at t_hit?
        probe = free_arm_world(cfg, q0, v0)
        probe.advance_to(t_hit)
        X = probe.racket_pose_now()
        V = probe.racket_velocity_now()
        blade_r = probe.blade.radius
        n = X.rotation().matrix()[:, 2]
        side = 1.0 if rng.random() < 0.5 else -1.0
        n = side * n
        u = X.rotation().matrix()[:, 0]
        offset = rng.uniform(0.0, 0.06) if hit_expected else rng.uniform(0.115, 0.14)
        speed = rng.uniform(2.0, 30.0)
        p_aim = (X.translation() + n * (cfg.ball.radius + 0.5 * probe.blade.thickness)
                 + offset * u)
        v_aim = V.translational() - speed * n
        lead = 0.03
        p_launch, v_launch = fly(p_aim, v_aim, np.zeros(3), -lead, cfg.ball, max_step=1e-4)
        # Run 2: the same arm motion with the ball.
        world = free_arm_world(cfg, q0, v0)
        world.schedule_launch(BallState.make(t_hit - lead, p_launch, v_launch))
        world.advance_to(t_hit + 0.01)
        rackets = [i for i in world.impacts if i.surface == "racket"]
        results.append((hit_expected, bool(rackets), np.linalg.norm(V.translational()), speed))
        if rackets:
            imp = rackets[0]
            assert abs(imp.t - t_hit) < 0.004
            rel_in = (imp.v_before - imp.v_surface) @ imp.n
            rel_out = (imp.v_after - imp.v_surface) @ imp.n
            assert rel_out / rel_in == pytest.approx(-0.78, abs=1e-9)
    assert blade_r == pytest.approx(0.08)
    for expected, got, racket_speed, ball_speed in results:
        assert expected == got, (f"hit expected {expected}, got {got} at racket "
                                 f"{racket_speed:.1f} m/s, relative {ball_speed:.1f} m/s")
    assert max(r[2] for r in results) > 4.0    # the sweep did include fast rackets


def test_racket_impulse_on_the_arm_conserves_momentum_along_the_normal():
    cfg = WorldConfig(event=EventConfig(racket_impulse_on_arm=True))
    world = held_arm_world(cfg, Q_READY)
    world.advance_to(0.1)
    X = world.racket_pose_now()
    n = X.rotation().matrix()[:, 2]
    p_aim = X.translation() + n * (cfg.ball.radius + 0.5 * world.blade.thickness)
    p_launch, v_launch = fly(p_aim, -8.0 * n, np.zeros(3), -0.02, cfg.ball, max_step=1e-4)
    world.schedule_launch(BallState.make(0.12, p_launch, v_launch))   # arrives at 0.14 s
    world.advance_to(0.16)
    imp = [i for i in world.impacts if i.surface == "racket"][0]
    dv_n = (imp.v_after - imp.v_before) @ imp.n
    heavy = (1.0 + 0.78) * (-(imp.v_before - imp.v_surface) @ imp.n)
    # A finite racket mass takes part of the velocity change: 1-2.5 % (docs/reference-data.md D2).
    assert 0.95 * heavy < dv_n < 0.995 * heavy


def test_parked_ball_stays_put_and_a_held_arm_keeps_its_posture():
    world = held_arm_world(WorldConfig(), Q_READY)
    world.advance_to(1.0)
    s = world.ball_state_at_now()
    np.testing.assert_allclose(s.p, WorldConfig().park_position, atol=1e-9)
    q = world.plant.GetPositions(world.plant_context, world.handles.wam)
    np.testing.assert_allclose(q, Q_READY, atol=2e-3)
    assert world.impacts == []


def test_a_launch_in_the_past_is_refused():
    world = held_arm_world(WorldConfig())
    world.advance_to(0.2)
    with pytest.raises(ValueError, match="past"):
        world.schedule_launch(_serve(t=0.1))


def test_a_racket_faster_than_the_configured_bounds_is_an_error_not_a_missed_hit():
    from tabletennis.errors import RacketSpeedError
    v0 = np.array([2.0, -2.0, 3.0, 3.0, 6.0, 6.0, 8.0])      # a fast free swing
    for event in (EventConfig(max_racket_acceleration=1.0), EventConfig(max_racket_speed=0.5)):
        world = free_arm_world(WorldConfig(event=event), Q_READY, v0)
        world.schedule_launch(BallState.make(0.0, [0.0, -2.5, 0.0], [0.0, 4.0, 1.0]))
        with pytest.raises(RacketSpeedError, match="max_racket"):
            world.advance_to(0.6)
