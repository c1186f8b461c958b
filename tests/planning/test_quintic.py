import numpy as np
import pytest

from tabletennis.errors import TrajectoryError
from tabletennis.planning.quintic import (Segment, evaluate,
                                          min_peak_final_acceleration, peak_acceleration,
                                          quintic_coefficients, thesis_final_acceleration)


def _peak_acc(alpha, T):
    _, _, a = evaluate(alpha, np.linspace(0.0, T, 3001))
    return np.max(np.abs(a), axis=0)


def test_boundary_conditions_are_met():
    rng = np.random.default_rng(3)
    for _ in range(20):
        T = rng.uniform(0.1, 1.0)
        b = rng.normal(size=(6, 7)) * [1, 3, 20, 1, 3, 20][0]
        alpha = quintic_coefficients(T, *b)
        p0, v0, a0 = evaluate(alpha, 0.0)
        p1, v1, a1 = evaluate(alpha, T)
        np.testing.assert_allclose(np.array([p0, v0, a0, p1, v1, a1]), b, atol=1e-9)


def test_derivatives_are_consistent():
    rng = np.random.default_rng(4)
    alpha = quintic_coefficients(0.3, *rng.normal(size=(6, 7)))
    h = 1e-6
    p_m, v_m, _ = evaluate(alpha, 0.1 - h)
    p_p, v_p, _ = evaluate(alpha, 0.1 + h)
    _, v, a = evaluate(alpha, 0.1)
    np.testing.assert_allclose((p_p - p_m) / (2 * h), v, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose((v_p - v_m) / (2 * h), a, rtol=1e-5, atol=1e-5)


def test_min_peak_final_acceleration_beats_zero_final_acceleration():
    rng = np.random.default_rng(5)
    for _ in range(30):
        T = rng.uniform(0.25, 0.35)
        p_i, p_f = rng.normal(size=(2, 7))
        v_i = np.zeros(7)
        v_f = rng.normal(size=7) * 3.0
        a_f = min_peak_final_acceleration(T, p_i, v_i, p_f, v_f)
        best = _peak_acc(quintic_coefficients(T, p_i, v_i, 0.0, p_f, v_f, a_f), T)
        zero = _peak_acc(quintic_coefficients(T, p_i, v_i, 0.0, p_f, v_f, 0.0), T)
        assert np.all(best <= zero + 1e-9)
        assert np.mean(best < 0.99 * zero) > 0.5
        # and hits every boundary condition, including its own a_f
        alpha = quintic_coefficients(T, p_i, v_i, 0.0, p_f, v_f, a_f)
        p1, v1, a1 = evaluate(alpha, T)
        np.testing.assert_allclose(p1, p_f, atol=1e-9)
        np.testing.assert_allclose(v1, v_f, atol=1e-9)
        np.testing.assert_allclose(a1, a_f, atol=1e-7)


def test_exact_peak_matches_dense_sampling():
    rng = np.random.default_rng(7)
    alpha = quintic_coefficients(0.3, *rng.normal(size=(6, 7)) * 5)
    np.testing.assert_allclose(peak_acceleration(alpha, 0.3), _peak_acc(alpha, 0.3), rtol=1e-3)


def test_thesis_closed_form_is_near_the_minimiser_for_a_typical_stroke():
    # rest-to-hit: zero start velocity, a fast end velocity (the case Eq. 5.9 was derived for)
    T, p_i, p_f, v_f = 0.3, 0.0, 0.5, 4.0
    closed = float(thesis_final_acceleration(T, p_i, 0.0, p_f, v_f))
    exact = float(min_peak_final_acceleration(T, p_i, 0.0, p_f, v_f)[0])
    pk = lambda a: _peak_acc(quintic_coefficients(T, p_i, 0.0, 0.0, p_f, v_f, a), T)[0]
    assert pk(closed) <= 1.02 * pk(exact)
    assert pk(exact) < 0.9 * pk(0.0)


def test_min_peak_final_acceleration_is_the_brute_force_minimax():
    rng = np.random.default_rng(6)
    T = 0.3
    p_i, p_f, v_f = rng.normal(), rng.normal(), 3 * rng.normal()
    a_f = float(min_peak_final_acceleration(T, p_i, 0.0, p_f, v_f)[0])
    grid = np.linspace(a_f - 100, a_f + 100, 2001)
    peaks = [_peak_acc(quintic_coefficients(T, p_i, 0.0, 0.0, p_f, v_f, a), T)[0] for a in grid]
    best = float(np.min(peaks))
    ours = _peak_acc(quintic_coefficients(T, p_i, 0.0, 0.0, p_f, v_f, a_f), T)[0]
    assert ours <= 1.001 * best


def test_bad_duration_raises():
    with pytest.raises(TrajectoryError, match="T=0"):
        quintic_coefficients(0.0, 0, 0, 0, 1, 0, 0)
    with pytest.raises(TrajectoryError):
        min_peak_final_acceleration(-1.0, 0, 0, 1, 0)


def test_segment_holds_its_ends():
    seg = Segment.make(1.0, 1.5, np.zeros(7), np.zeros(7), np.zeros(7), np.ones(7), np.zeros(7),
                       np.zeros(7))
    q, qd, qdd = seg.at(2.0)
    np.testing.assert_allclose(q, 1.0, atol=1e-12)
    np.testing.assert_allclose(qd, 0.0, atol=1e-9)
    q, _, _ = seg.at(0.0)
    np.testing.assert_allclose(q, 0.0, atol=1e-12)
