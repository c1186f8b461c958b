"""Impact laws: thesis coefficients, rigid-sphere friction physics, racket speed of Eq. 2.3."""

import numpy as np
import pytest

from tabletennis.ball.impact import racket_speed_for_rebound, surface_impact, table_bounce
from tabletennis.ball.params import BallParams, ImpactConfig, ImpactLaw, SurfaceCoefficients

BALL = BallParams()
UP = np.array([0.0, 0.0, 1.0])


def test_thesis_table_law_is_eps_T():
    cfg = ImpactConfig()
    v = np.array([0.4, 4.0, -3.0])
    v2, w2 = table_bounce(v, np.array([1.0, 2.0, 3.0]), cfg.table, ImpactLaw.THESIS, BALL)
    np.testing.assert_allclose(v2, [0.73 * 0.4, 0.73 * 4.0, 0.92 * 3.0])
    np.testing.assert_allclose(w2, [1.0, 2.0, 3.0])


def test_rigid_sphere_sliding_and_rolling_regimes():
    c = SurfaceCoefficients(0.92, 0.73, 0.2)
    # Oblique: friction saturates at mu (1 + e) |v_n|.
    v = np.array([0.0, 4.0, -3.0])
    v2, _ = surface_impact(v, np.zeros(3), UP, c, ImpactLaw.RIGID_SPHERE, BALL)
    assert v2[1] == pytest.approx(4.0 - 0.2 * 1.92 * 3.0)
    # Steep and slow: the contact point stops slipping; a hollow shell keeps 3/5 of v_t.
    v = np.array([0.0, 1.0, -3.0])
    v2, w2 = surface_impact(v, np.zeros(3), UP, c, ImpactLaw.RIGID_SPHERE, BALL)
    assert v2[1] == pytest.approx(0.6 * 1.0)
    slip = v2 - BALL.radius * np.cross(w2, UP)
    assert abs(slip[1]) < 1e-12


def test_rigid_sphere_conserves_angular_momentum_about_the_contact_point():
    # Both impulses act at the contact point, so L_C = I w + m (r_c x v) is conserved
    # (normal part aside, which passes through the centre too).
    rng = np.random.default_rng(3)
    c = SurfaceCoefficients(0.9, 0.73, 0.25)
    for _ in range(20):
        v = rng.normal(size=3) * 3
        v[2] = -abs(v[2]) - 0.5
        w = rng.normal(size=3) * 80
        v2, w2 = surface_impact(v, w, UP, c, ImpactLaw.RIGID_SPHERE, BALL)
        m, r = BALL.mass, BALL.radius
        I = BALL.inertia_ratio * m * r * r
        r_c = r * UP   # centre relative to contact point
        L1 = I * w + m * np.cross(r_c, v)
        L2 = I * w2 + m * np.cross(r_c, v2)
        np.testing.assert_allclose(L1[:2], L2[:2], atol=1e-12)


def test_racket_speed_of_eq_2_3_produces_the_outgoing_normal_velocity():
    rng = np.random.default_rng(0)
    cfg = ImpactConfig()
    for _ in range(20):
        i = rng.normal(size=3) * 4
        o = rng.normal(size=3) * 4
        n = (o - i) / np.linalg.norm(o - i)   # Eq. 2.2
        speed = racket_speed_for_rebound(i, o, n, cfg.racket.normal_restitution)
        v_r = speed * n
        if (i - v_r) @ n >= 0:
            continue
        out, _ = surface_impact(i, np.zeros(3), n, cfg.racket, ImpactLaw.THESIS, BALL,
                                v_surface=v_r)
        np.testing.assert_allclose(out, o, atol=1e-12)  # tangential i == tangential o by Eq. 2.2


def test_separating_ball_is_untouched_and_heavy_racket_limit():
    c = ImpactConfig().racket
    v = np.array([0.0, 0.0, 1.0])
    np.testing.assert_array_equal(surface_impact(v, np.zeros(3), UP, c, ImpactLaw.THESIS, BALL)[0], v)
    v = np.array([0.0, 0.0, -3.0])
    light, _ = surface_impact(v, np.zeros(3), UP, c, ImpactLaw.THESIS, BALL, mass_ratio=0.0108)
    heavy, _ = surface_impact(v, np.zeros(3), UP, c, ImpactLaw.THESIS, BALL)
    # A 0.25 kg effective racket takes 1 % of the velocity change (docs/reference-data.md D2).
    assert (light[2] + 3.0) == pytest.approx((heavy[2] + 3.0) / 1.0108)
