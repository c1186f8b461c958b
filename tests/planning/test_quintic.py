"""The one fifth-order polynomial (tabletennis.quintic, thesis Appendix A): boundary conditions, the
extrapolation rule outside [0, T], the final acceleration of Eq. 5.9 and its exact minimiser, the
keyword-only call style and the input checks."""

import numpy as np
import pytest

from tabletennis.errors import TableTennisError, TrajectoryError
from tabletennis.quintic import (Segment, evaluate, min_peak_final_acceleration, peak_acceleration,
                                 polynomial, quintic_coefficients, thesis_final_acceleration)

NAMES = ("p_i", "v_i", "a_i", "p_f", "v_f", "a_f")


def coefficients(T, b):
    """quintic_coefficients with the boundary values b (6, n) in the order of NAMES."""
    return quintic_coefficients(duration=T, **dict(zip(NAMES, b)))


def _peak_acc(alpha, T):
    _, _, a = evaluate(alpha, np.linspace(0.0, T, 3001), duration=T)
    return np.max(np.abs(a), axis=0)


def _eq_5_4_matrix(T):
    """M of Eq. 5.4 with t_i = 0, t_f = T."""
    return np.array([
        [1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [0.0, 1.0, 0.0, 0.0, 0.0, 0.0],
        [0.0, 0.0, 2.0, 0.0, 0.0, 0.0],
        [1.0, T, T**2, T**3, T**4, T**5],
        [0.0, 1.0, 2 * T, 3 * T**2, 4 * T**3, 5 * T**4],
        [0.0, 0.0, 2.0, 6 * T, 12 * T**2, 20 * T**3],
    ])


def test_boundary_conditions_are_met():
    rng = np.random.default_rng(3)
    for _ in range(20):
        T = rng.uniform(0.1, 1.0)
        b = rng.normal(size=(6, 7)) * np.array([1, 3, 20, 1, 3, 20])[:, None]
        alpha = coefficients(T, b)
        p0, v0, a0 = evaluate(alpha, 0.0, duration=T)
        p1, v1, a1 = evaluate(alpha, T, duration=T)
        np.testing.assert_allclose(np.array([p0, v0, a0, p1, v1, a1]), b, atol=1e-9)
        g, gd, gdd = evaluate(alpha, np.array([0.0, T]), duration=T)   # the array path agrees
        np.testing.assert_allclose(np.array([g[0], gd[0], gdd[0], g[1], gd[1], gdd[1]]), b, atol=1e-9)


def test_the_closed_form_solves_eq_5_4():
    rng = np.random.default_rng(8)
    for T in (0.05, 0.3, 1.0, 2.5):
        b = rng.normal(size=(6, 5))
        np.testing.assert_allclose(coefficients(T, b), np.linalg.solve(_eq_5_4_matrix(T), b),
                                   rtol=1e-9, atol=1e-9)


def test_scalar_boundary_values_broadcast_against_vectors():
    alpha = quintic_coefficients(duration=0.4, p_i=np.array([0.0, 1.0, -2.0]), v_i=0.0, a_i=0.0,
                                 p_f=1.0, v_f=np.array([0.5, 0.0, 1.0]), a_f=0.0)
    assert alpha.shape == (6, 3)
    p, v, a = evaluate(alpha, 0.4, duration=0.4)
    np.testing.assert_allclose(p, 1.0, atol=1e-12)
    np.testing.assert_allclose(v, [0.5, 0.0, 1.0], atol=1e-12)
    assert quintic_coefficients(duration=1.0, p_i=0, v_i=0, a_i=0, p_f=1, v_f=0, a_f=0).shape == (6, 1)


def test_derivatives_are_consistent():
    rng = np.random.default_rng(4)
    alpha = coefficients(0.3, rng.normal(size=(6, 7)))
    h = 1e-6
    p_m, v_m, _ = evaluate(alpha, 0.1 - h, duration=0.3)
    p_p, v_p, _ = evaluate(alpha, 0.1 + h, duration=0.3)
    _, v, a = evaluate(alpha, 0.1, duration=0.3)
    np.testing.assert_allclose((p_p - p_m) / (2 * h), v, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose((v_p - v_m) / (2 * h), a, rtol=1e-5, atol=1e-5)


def test_outside_the_span_the_nearer_ends_acceleration_is_held():
    rng = np.random.default_rng(9)
    T = 0.3
    b = rng.normal(size=(6, 4)) * np.array([1, 3, 20, 1, 3, 20])[:, None]   # a_i, a_f != 0
    alpha = coefficients(T, b)
    for tau, (p, v, a), d in ((T + 0.07, b[3:], 0.07), (-0.05, b[:3], -0.05)):
        expected = (p + v * d + 0.5 * a * d * d, v + a * d, a)
        got = evaluate(alpha, tau, duration=T)
        np.testing.assert_allclose(np.array(got), np.array(expected), rtol=1e-9, atol=1e-9)
        got = evaluate(alpha, np.array([tau, tau]), duration=T)     # the array path: the same rule
        np.testing.assert_allclose(np.array(got)[:, 1], np.array(expected), rtol=1e-9, atol=1e-9)
    # Samples inside and outside in one array (2 of 9 outside), and a 2-D array of times: the same
    # numbers as one at a time.
    mixed = np.array([-0.05, 0.0, 0.1, T, T + 0.07, 0.2, 0.25, 0.29, 0.15])
    one_by_one = np.array([evaluate(alpha, float(x), duration=T) for x in mixed]).transpose(1, 0, 2)
    np.testing.assert_allclose(np.array(evaluate(alpha, mixed, duration=T)), one_by_one,
                               rtol=1e-12, atol=1e-12)
    grid = np.array(evaluate(alpha, mixed[:8].reshape(2, 4), duration=T))
    np.testing.assert_allclose(grid.reshape(3, 8, 4), one_by_one[:, :8], rtol=1e-12, atol=1e-12)
    # Position, velocity and acceleration are continuous across both ends.
    for edge in (0.0, T):
        inside = np.array(evaluate(alpha, np.array([edge - 1e-9, edge + 1e-9]), duration=T))
        np.testing.assert_allclose(inside[:, 0], inside[:, 1], rtol=1e-6, atol=1e-6)
    # The bare polynomial is what evaluate follows inside, and not what it does outside.
    taus = np.linspace(0.0, T, 7)
    np.testing.assert_array_equal(np.array(polynomial(alpha, taus)),
                                  np.array(evaluate(alpha, taus, duration=T)))
    assert not np.allclose(polynomial(alpha, T + 0.2)[2], evaluate(alpha, T + 0.2, duration=T)[2])


def test_a_zero_end_acceleration_continues_as_a_line_and_a_zero_duration_is_a_point():
    alpha = quintic_coefficients(duration=0.5, p_i=[0.0, 0.0], v_i=0.0, a_i=[1.0, -3.0],
                                 p_f=[1.0, -1.0], v_f=[2.0, 0.5], a_f=0.0)
    g, gd, gdd = evaluate(alpha, np.array([0.5, 0.6, 0.9]), duration=0.5)
    np.testing.assert_allclose(gd, [[2.0, 0.5]] * 3, atol=1e-10)
    np.testing.assert_allclose(gdd, 0.0, atol=1e-9)
    np.testing.assert_allclose(g[2] - g[0], [0.8, 0.2], atol=1e-10)
    line = np.zeros((6, 2))
    line[0], line[1] = [1.0, 2.0], [0.5, -1.0]
    g, gd, gdd = evaluate(line, np.array([-0.2, 0.0, 0.3]), duration=0.0)
    np.testing.assert_allclose(g, [[0.9, 2.2], [1.0, 2.0], [1.15, 1.7]], atol=1e-15)
    np.testing.assert_allclose(gd, [[0.5, -1.0]] * 3, atol=0)


def test_min_peak_final_acceleration_beats_zero_final_acceleration():
    rng = np.random.default_rng(5)
    for _ in range(30):
        T = rng.uniform(0.25, 0.35)
        p_i, p_f = rng.normal(size=(2, 7))
        v_i = np.zeros(7)
        v_f = rng.normal(size=7) * 3.0
        a_f = min_peak_final_acceleration(T, p_i, v_i, p_f, v_f)
        kw = dict(duration=T, p_i=p_i, v_i=v_i, a_i=0.0, p_f=p_f, v_f=v_f)
        best = _peak_acc(quintic_coefficients(**kw, a_f=a_f), T)
        zero = _peak_acc(quintic_coefficients(**kw, a_f=0.0), T)
        assert np.all(best <= zero + 1e-9)
        assert np.mean(best < 0.99 * zero) > 0.5
        # and hits every boundary condition, including its own a_f
        alpha = quintic_coefficients(**kw, a_f=a_f)
        p1, v1, a1 = evaluate(alpha, T, duration=T)
        np.testing.assert_allclose(p1, p_f, atol=1e-9)
        np.testing.assert_allclose(v1, v_f, atol=1e-9)
        np.testing.assert_allclose(a1, a_f, atol=1e-7)


def test_exact_peak_matches_dense_sampling():
    rng = np.random.default_rng(7)
    alpha = coefficients(0.3, rng.normal(size=(6, 7)) * 5)
    np.testing.assert_allclose(peak_acceleration(alpha, duration=0.3), _peak_acc(alpha, 0.3),
                               rtol=1e-3)


def _peak_for(T, p_i, p_f, v_f, a_f):
    alpha = quintic_coefficients(duration=T, p_i=p_i, v_i=0.0, a_i=0.0, p_f=p_f, v_f=v_f, a_f=a_f)
    return _peak_acc(alpha, T)[0]


def test_thesis_closed_form_is_near_the_minimiser_for_a_typical_stroke():
    # rest-to-hit: zero start velocity, a fast end velocity (the case Eq. 5.9 was derived for)
    T, p_i, p_f, v_f = 0.3, 0.0, 0.5, 4.0
    closed = float(thesis_final_acceleration(duration=T, p_i=p_i, v_i=0.0, p_f=p_f, v_f=v_f)[0])
    exact = float(min_peak_final_acceleration(T, p_i, 0.0, p_f, v_f)[0])
    assert _peak_for(T, p_i, p_f, v_f, closed) <= 1.02 * _peak_for(T, p_i, p_f, v_f, exact)
    assert _peak_for(T, p_i, p_f, v_f, exact) < 0.9 * _peak_for(T, p_i, p_f, v_f, 0.0)


def test_min_peak_final_acceleration_is_the_brute_force_minimax():
    rng = np.random.default_rng(6)
    T = 0.3
    p_i, p_f, v_f = rng.normal(), rng.normal(), 3 * rng.normal()
    a_f = float(min_peak_final_acceleration(T, p_i, 0.0, p_f, v_f)[0])
    grid = np.linspace(a_f - 100, a_f + 100, 2001)
    best = float(np.min([_peak_for(T, p_i, p_f, v_f, a) for a in grid]))
    assert _peak_for(T, p_i, p_f, v_f, a_f) <= 1.001 * best


def test_the_compiled_minimax_rounds_give_the_numpy_rounds_answer_bit_for_bit(monkeypatch):
    """min_peak_final_acceleration's compiled rounds (quintic._min_peak_compiled) against its numpy
    rounds: random hits of 1-8 joints, with and without a start acceleration, short and long
    durations, and motions with nothing to do (bound 0: a_f = 0)."""
    import tabletennis.quintic as quintic
    rng = np.random.default_rng(11)
    nonzero = 0
    for i in range(400):
        n = 7 if i % 3 else int(rng.integers(1, 9))
        T = float(rng.uniform(0.05, 1.5)) if i % 40 else float(rng.choice([1e-3, 5.0]))
        p_i, v_i, p_f, v_f = (rng.normal(0.0, s, n) for s in (1.0, 3.0, 1.0, 5.0))
        if i % 37 == 0:
            v_i, v_f, p_f = np.zeros(n), np.zeros(n), p_i.copy()
        a_i = rng.normal(0.0, 20.0, n) if i % 2 else 0.0
        answers = []
        for compiled in (False, True):
            monkeypatch.setattr(quintic, "_COMPILED", compiled)
            answers.append(min_peak_final_acceleration(T, p_i, v_i, p_f, v_f, a_i=a_i))
        np.testing.assert_array_equal(answers[0], answers[1])
        nonzero += int(np.count_nonzero(answers[0]))
    assert nonzero > 1000


def test_positional_and_incomplete_calls_are_rejected():
    with pytest.raises(TypeError):
        quintic_coefficients(0.3, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0)        # planner's old order
    with pytest.raises(TypeError):
        quintic_coefficients(0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.3)        # the DMP's old order
    with pytest.raises(TypeError):
        quintic_coefficients(duration=0.3, p_i=0.0, v_i=0.0, a_i=0.0, p_f=1.0, v_f=0.0)   # no a_f
    alpha = quintic_coefficients(duration=0.3, p_i=0.0, v_i=0.0, a_i=0.0, p_f=1.0, v_f=0.0, a_f=0.0)
    with pytest.raises(TypeError):
        evaluate(alpha, 0.1, 0.3)
    with pytest.raises(TypeError):
        evaluate(alpha, 0.1)                                             # the span is required
    with pytest.raises(TypeError):
        peak_acceleration(alpha, 0.3)
    with pytest.raises(TypeError):
        thesis_final_acceleration(0.3, 0.0, 0.0, 1.0, 0.0)


def test_bad_input_raises_a_trajectory_error_naming_it():
    ok = dict(p_i=0.0, v_i=0.0, a_i=0.0, p_f=1.0, v_f=0.0, a_f=0.0)
    with pytest.raises(TrajectoryError, match="duration=0"):
        quintic_coefficients(duration=0.0, **ok)
    with pytest.raises(TrajectoryError, match="duration=nan"):
        quintic_coefficients(duration=float("nan"), **ok)
    with pytest.raises(TrajectoryError, match="number of seconds"):
        quintic_coefficients(duration=np.array([0.3, 0.4]), **ok)
    with pytest.raises(TrajectoryError, match="number of seconds"):
        quintic_coefficients(duration=True, **ok)
    with pytest.raises(TrajectoryError, match="finite.*'v_f'"):
        quintic_coefficients(duration=0.3, **{**ok, "v_f": [0.0, np.inf]})
    with pytest.raises(TrajectoryError, match=r"one shape.*\(3,\).*\(2,\)"):
        quintic_coefficients(duration=0.3, **{**ok, "p_i": np.zeros(3), "p_f": np.ones(2)})
    with pytest.raises(TrajectoryError, match=r"\(n,\) arrays"):
        quintic_coefficients(duration=0.3, **{**ok, "p_i": np.zeros((2, 2))})
    alpha = quintic_coefficients(duration=0.3, **ok)
    with pytest.raises(TrajectoryError, match=r"shape \(6, n\), got \(5, 1\)"):
        evaluate(alpha[:5], 0.1, duration=0.3)
    with pytest.raises(TrajectoryError, match="non-negative"):
        evaluate(alpha, 0.1, duration=-0.1)
    with pytest.raises(TrajectoryError):
        min_peak_final_acceleration(-1.0, 0, 0, 1, 0)
    with pytest.raises(TrajectoryError, match="duration=0.0"):
        Segment.make(1.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0)
    assert issubclass(TrajectoryError, TableTennisError) and issubclass(TrajectoryError, ValueError)


def test_segment_holds_its_ends():
    seg = Segment.make(1.0, 1.5, np.zeros(7), np.zeros(7), np.zeros(7), np.ones(7), np.zeros(7),
                       np.zeros(7))
    q, qd, qdd = seg.at(2.0)
    np.testing.assert_allclose(q, 1.0, atol=1e-12)
    np.testing.assert_allclose(qd, 0.0, atol=1e-9)
    q, _, _ = seg.at(0.0)
    np.testing.assert_allclose(q, 0.0, atol=1e-12)


def test_segment_follows_the_same_rule_in_absolute_time():
    rng = np.random.default_rng(10)
    b = rng.normal(size=(6, 7))
    seg = Segment.make(2.0, 2.3, *b)
    for t in (1.9, 2.0, 2.1, 2.3, 2.45):
        np.testing.assert_allclose(np.array(seg.at(t)), np.array(evaluate(seg.alpha, t - 2.0,
                                                                          duration=0.3)),
                                   rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(np.array(seg.at(2.0)), b[:3], atol=1e-12)   # its start state
    np.testing.assert_allclose(np.array(seg.end()), b[3:], atol=1e-9)
    q, qd, qdd = Segment.hold(0.0, np.arange(3.0)).at(5.0)
    np.testing.assert_array_equal(q, np.arange(3.0))
    assert not qd.any() and not qdd.any()


def test_a_cruise_lowers_the_peak_speed_and_keeps_the_boundary_states():
    from tabletennis.quintic import with_cruise
    # joint 0 travels 1 rad from rest to 0.5 rad/s (a hit) in 0.4 s; joint 1 barely moves
    q0, v0, a0 = np.zeros(2), np.array([0.2, 0.0]), np.array([1.0, 0.0])
    q1, v1, a1 = np.array([1.0, 0.1]), np.array([0.5, 0.0]), np.array([-10.0, 0.0])
    seg = Segment.make(0.0, 0.4, q0, v0, a0, q1, v1, a1)
    assert with_cruise(seg, np.array([5.0, 5.0])) is None     # within the limit: unchanged
    c = with_cruise(seg, np.array([2.0, 2.0]), 0.25)
    ts = np.linspace(0.0, 0.4, 4001)
    (q, v, a), (qc, vc, ac) = seg.sample(ts), c.sample(ts)
    # the fast joint: cruise speed from its travel (the Hermite ramps' areas), below the quintic's
    tau = 0.1
    v_c = (1.0 - 0.5 * tau * (0.2 + 0.5) - tau * tau * (1.0 + 10.0) / 12.0) / (0.4 - tau)
    assert np.max(np.abs(vc[:, 0])) == pytest.approx(v_c, rel=1e-3)
    assert np.max(np.abs(vc[:, 0])) < 0.75 * np.max(np.abs(v[:, 0]))
    # the slow joint keeps its quintic exactly
    np.testing.assert_allclose(qc[:, 1], q[:, 1], atol=1e-12)
    # the same boundary states, and continuous in position, velocity and acceleration
    for got, want in zip(c.at(0.0), (q0, v0, a0)):
        np.testing.assert_allclose(got, want, atol=1e-12)
    for got, want in zip(c.end(), (q1, v1, a1)):
        np.testing.assert_allclose(got, want, atol=1e-9)
    for k in (0, 1):
        for left, right in zip(c.parts[k].end(), c.parts[k + 1].at(c.parts[k].t1)):
            np.testing.assert_allclose(left, right, atol=1e-9)



def test_speed_shapes_add_a_cruise_only_when_the_quintic_is_too_fast():
    from tabletennis.quintic import speed_shapes
    seg = Segment.make(0.0, 0.4, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0)   # rest to rest: peak 4.69 rad/s
    assert len(speed_shapes(seg, np.array([5.0]), 0.25)) == 1
    assert len(speed_shapes(seg, np.array([4.0]), 0.0)) == 1      # the thesis's quintic only
    two = speed_shapes(seg, np.array([3.5]), 0.25)
    assert len(two) == 2 and two[0] is seg
    ts = np.linspace(0.0, 0.4, 2001)                              # 1 / (0.75 x 0.4) = 3.33
    assert np.max(np.abs(two[1].sample(ts)[1])) == pytest.approx(1.0 / 0.3, rel=1e-3)


def test_state_at_is_segment_at_remembered_per_segment_and_time():
    from tabletennis.planning.stages import state_at
    a = Segment.make(0.0, 0.3, np.zeros(7), 0.0, 0.0, np.ones(7), 0.5, 0.0)
    b = Segment.make(0.0, 0.3, np.zeros(7), 0.0, 0.0, -np.ones(7), 0.0, 0.0)
    for t in (0.1, 0.1, 0.2, 0.4):          # inside, the same again, and past the end
        for seg in (a, b, a):
            got, want = state_at(seg, t), seg.at(t)
            for x, y in zip(got, want):
                np.testing.assert_array_equal(x, y)
                assert not x.flags.writeable   # shared between callers: nobody may change it
    assert state_at(a, 0.1)[0][0] > 0.0 > state_at(b, 0.1)[0][0]
