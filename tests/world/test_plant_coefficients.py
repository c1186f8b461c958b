"""The world's ball constants measured from the plant's own states, against the thesis's numbers.

Thesis section 2.4.1: c_w = 0.47 (air drag, "estimated from real table tennis trajectories"), and the
restitution factors e_R = 0.78 (racket), e_Tz = 0.92 and e_Tx = 0.73 (table), "determined
experimentally". Here nothing is read from a configuration or from the impact record the law wrote:
the drag coefficient is fitted to the plant's sampled flight, and each impact's ratios come from the
plant's ball states on either side of it (flown to the impact's instant, the one thing taken from the
record) and, for the racket, the plant's blade pose and velocity. Event mode must hold the thesis's
values to solver precision; compliant contact (Hunt-Crossley) holds them only near the speeds it was
tuned at, to the tolerances below (benchmarks/contact_coefficients.py maps the rest).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from tabletennis.ball.flight import fly
from tabletennis.ball.model import BallState
from tabletennis.ball.params import BallParams
from tabletennis.planning.strokes import READY
from tabletennis.world.config import ImpactMode, WorldConfig

from .conftest import free_arm_world, held_arm_world

#: The thesis's values (section 2.4.1), written out: these tests compare the plant with them.
THESIS_C_W, THESIS_E_R, THESIS_E_TZ, THESIS_E_TX = 0.47, 0.78, 0.92, 0.73
ARM_ASIDE = np.array([2.0, 0.5, 0.0, 1.5, 0.0, 0.0, 0.0])   # clear of a bounce at (0, -1) m
#: Plant states this long before and after an impact are used (compliant contact lasts about 1 ms;
#: event mode resolves the impact inside one 2 ms step, so its neighbouring steps are used).
MARGIN = {ImpactMode.EVENT: 0.0, ImpactMode.COMPLIANT: 3e-3}
STEP = {ImpactMode.EVENT: 2e-3, ImpactMode.COMPLIANT: 1e-3}


def _sample(world, t_end: float, step: float):
    """(ball state, racket pose, racket velocity) of the plant every `step` until t_end."""
    out = []
    while world.time < t_end - 1e-12:
        world.advance_to(world.time + step)
        out.append((world.ball_state_at_now(), world.racket_pose_now(),
                    world.racket_velocity_now()))
    return out


def _ratios_from_plant(samples, t_c: float, n: np.ndarray, v_surface: np.ndarray,
                       ball: BallParams, margin: float) -> tuple[float, float]:
    """(e_n, e_t) from the plant's ball states around the impact at t_c: the last state at least
    `margin` before it flown forward to t_c, the first at least `margin` after it flown back."""
    before = [s for s, *_ in samples if s.t <= t_c - margin][-1]
    after = next(s for s, *_ in samples if s.t >= t_c + margin)
    _, v_in = fly(before.p, before.v, before.w, t_c - before.t, ball, max_step=1e-4)
    _, v_out = fly(after.p, after.v, after.w, t_c - after.t, ball, max_step=1e-4)
    rel_in, rel_out = v_in - v_surface, v_out - v_surface
    n = n / np.linalg.norm(n)
    t_in, t_out = rel_in - (rel_in @ n) * n, rel_out - (rel_out @ n) * n
    e_t = (float(np.linalg.norm(t_out) / np.linalg.norm(t_in)) if np.linalg.norm(t_in) > 1e-6
           else float("nan"))
    return float(-(rel_out @ n) / (rel_in @ n)), e_t


def _table_bounce(mode: ImpactMode, v_contact) -> tuple[float, float]:
    config = WorldConfig(mode=mode)
    world = free_arm_world(config, ARM_ASIDE)
    p_contact = np.array([0.0, -1.0, config.scene.table_top_z + config.ball.radius])
    p0, v0 = fly(p_contact, np.asarray(v_contact, float), np.zeros(3), -0.15, config.ball, 1e-4)
    world.schedule_launch(BallState.make(0.0, p0, v0))
    samples = _sample(world, 0.2, STEP[mode])
    t_c = next(i.t for i in world.impacts if i.surface == "table")
    return _ratios_from_plant(samples, t_c, np.array([0.0, 0.0, 1.0]), np.zeros(3), config.ball,
                              MARGIN[mode])


def _racket_restitution(mode: ImpactMode, speed: float) -> float:
    """The ball fired at `speed` along the blade's normal onto the blade of the arm held at READY."""
    config = WorldConfig(mode=mode)
    world = held_arm_world(config, READY)
    world.advance_to(0.1)
    X = world.racket_pose_now()
    n = X.rotation().matrix()[:, 2]
    p_aim = X.translation() + n * (config.ball.radius + 0.5 * world.blade.thickness)
    p0, v0 = fly(p_aim, -speed * n, np.zeros(3), -0.02, config.ball, 1e-4)
    world.schedule_launch(BallState.make(0.12, p0, v0))
    samples = _sample(world, 0.16, STEP[mode])
    t_c = next(i.t for i in world.impacts if i.surface == "racket")
    _, X_c, V_c = [s for s in samples if s[0].t <= t_c - MARGIN[mode]][-1]
    e_n, _ = _ratios_from_plant(samples, t_c, X_c.rotation().matrix()[:, 2],
                                V_c.translational(), config.ball, MARGIN[mode])
    return e_n


@pytest.mark.parametrize("mode", [ImpactMode.EVENT, ImpactMode.COMPLIANT])
def test_the_drag_coefficient_fitted_to_the_plants_flight_is_the_thesiss(mode):
    # 0.4 s of free flight sampled every 20 ms; c_w fitted by the reference flight equation
    # (Eq. 2.1) with every other constant the thesis's. Measured: event 0.46992 (its drag is held
    # over 5 steps), compliant 0.47000; 10 % more drag fits 0.517.
    world = free_arm_world(WorldConfig(mode=mode))
    s0 = BallState.make(0.0, [0.0, -3.6, 0.5], [0.2, 6.0, 3.0])   # far above the table: no impact
    world.schedule_launch(s0)
    samples = [s for s, *_ in _sample(world, 0.4, 0.02)]
    P = np.array([s.p for s in samples])

    def rms(c_w: float) -> float:
        ball = BallParams(drag_coefficient=c_w)
        p, v, t, out = s0.p, s0.v, s0.t, []
        for s in samples:
            p, v = fly(p, v, np.zeros(3), s.t - t, ball, max_step=1e-3)
            t = s.t
            out.append(p)
        return float(np.sqrt(np.mean(np.sum((np.array(out) - P) ** 2, axis=1))))

    fit = minimize_scalar(rms, bounds=(0.2, 0.8), method="bounded", options={"xatol": 1e-5})
    assert fit.x == pytest.approx(THESIS_C_W, abs=0.005)
    assert fit.fun < 1e-4                                  # and the flight equation fits it


def test_event_mode_holds_the_racket_coefficient_at_every_speed_in_the_plants_states():
    for speed in (2.0, 8.0, 20.0):
        assert _racket_restitution(ImpactMode.EVENT, speed) == pytest.approx(THESIS_E_R, abs=1e-6)


def test_event_mode_holds_the_table_coefficients_in_the_plants_states():
    for v in ([0.0, 0.0, -2.4], [0.0, 4.0, -3.0], [0.5, 5.0, -2.0]):
        e_n, e_t = _table_bounce(ImpactMode.EVENT, v)
        assert e_n == pytest.approx(THESIS_E_TZ, abs=1e-6)
        if v[1]:
            assert e_t == pytest.approx(THESIS_E_TX, abs=1e-6)


def test_compliant_contact_holds_the_coefficients_near_its_tuning_speeds_in_the_plants_states():
    # Measured: racket 0.780 at 3 m/s; table e_n 0.925 for a 2.4 m/s drop, (e_n, e_t) =
    # (0.907, 0.732) at a serve's bounce (4 m/s along, 3 m/s down). (Event mode: within 4e-8.)
    assert _racket_restitution(ImpactMode.COMPLIANT, 3.0) == pytest.approx(THESIS_E_R, abs=0.03)
    e_n, _ = _table_bounce(ImpactMode.COMPLIANT, [0.0, 0.0, -2.4])
    assert e_n == pytest.approx(THESIS_E_TZ, abs=0.02)
    e_n, e_t = _table_bounce(ImpactMode.COMPLIANT, [0.0, 4.0, -3.0])
    assert e_n == pytest.approx(THESIS_E_TZ, abs=0.03)
    assert e_t == pytest.approx(THESIS_E_TX, abs=0.05)
