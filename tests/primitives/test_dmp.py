"""The DMP maths alone: canonical system, basis, moving targets, transformed systems, integration,
mid-motion changes, imitation learning and its input checks."""

import math

import numpy as np
import pytest

from tabletennis.config import from_dict, load_yaml
from tabletennis.errors import ConfigError, DmpError, TableTennisError
from tabletennis.primitives.demos import striking_demonstration
from tabletennis.primitives.dmp import (
    N_STATE_FIXED, AmplitudeScaling, Dmp, DmpConfig, Formulation, Regression, amplitude_scaling,
    basis_activations, basis_centers, basis_widths, canonical_step, change_goal, dmp_step,
    forcing_term, initial_state, learn_primitive, phase_at_time, rollout, stack_primitives,
    state_from_vector, state_size, state_to_vector, steps_ahead, time_of_phase, virtual_time)
from tabletennis.quintic import evaluate, quintic_coefficients


@pytest.fixture(scope="module")
def demo():
    return striking_demonstration(seed=3)


@pytest.fixture(scope="module")
def primitive(demo):
    return learn_primitive(demo.t, demo.position, demo.velocity, demo.acceleration)


def learn(demo, formulation, **config):
    return learn_primitive(demo.t, demo.position, demo.velocity, demo.acceleration,
                           formulation=formulation, config=DmpConfig(**config))


# Canonical system and basis -----------------------------------------------------------------------

def test_canonical_step_composes_to_the_closed_form_and_follows_a_changed_tau():
    z, tau, alpha = 1.0, 0.5, 3.0
    for _ in range(250):
        z = canonical_step(z, 0.001, tau, alpha)
    assert z == pytest.approx(float(phase_at_time(0.25, tau, alpha)), rel=1e-12)
    # Halfway, the duration doubles: the remaining decay to exp(-alpha) takes twice as long.
    for _ in range(500):
        z = canonical_step(z, 0.001, 2 * tau, alpha)
    assert z == pytest.approx(math.exp(-alpha), rel=1e-12)
    assert time_of_phase(z, 2 * tau, alpha) == pytest.approx(2 * tau)


def test_basis_widths_meet_their_overlap_at_the_neighbouring_centre():
    c = basis_centers(12, 3.0)
    assert c[0] == 1.0 and c[-1] == pytest.approx(math.exp(-3.0))
    w = basis_widths(c, 0.3)
    psi = basis_activations(c[1:], c, w)                   # row k: all bases at centre k + 1
    np.testing.assert_allclose(psi[np.arange(11), np.arange(11)], 0.3, rtol=1e-12)


def test_forcing_term_is_a_normalised_basis_average_times_z():
    c = basis_centers(8, 3.0)
    w = basis_widths(c, 0.5)
    weights = np.tile([[2.0], [-1.0]], (1, 8))             # constant weights per joint
    z = np.linspace(0.05, 1.0, 9)
    np.testing.assert_allclose(forcing_term(z, weights, c, w), np.outer(z, [2.0, -1.0]), rtol=1e-12)


# Moving target (Eq. 3.8: the shared quintic of tabletennis.quintic, ending with zero acceleration) --

def target(p0, v0, a0, p1, v1, T):
    """The MUELLING target polynomial: from (p0, v0, a0) to (p1, v1, 0) over T."""
    return quintic_coefficients(duration=T, p_i=p0, v_i=v0, a_i=a0, p_f=p1, v_f=v1, a_f=0.0)


def test_quintic_meets_its_six_boundary_conditions():
    rng = np.random.default_rng(0)
    p0, v0, a0, p1, v1 = rng.normal(size=(5, 3))
    T = 0.37
    b = target(p0, v0, a0, p1, v1, T)
    g, gd, gdd = evaluate(b, np.array([0.0, T]), duration=T)
    np.testing.assert_allclose([g[0], gd[0], gdd[0]], [p0, v0, a0], atol=1e-12)
    np.testing.assert_allclose([g[1], gd[1], gdd[1]], [p1, v1, np.zeros(3)], atol=1e-10)


def test_target_velocity_and_acceleration_are_held_outside_the_interval():
    b = target(np.zeros(2), np.zeros(2), np.zeros(2), np.array([1.0, -1.0]), np.array([2.0, 0.5]), 0.5)
    g, gd, gdd = evaluate(b, np.array([0.5, 0.6, 0.9]), duration=0.5)
    np.testing.assert_allclose(gd, [[2.0, 0.5]] * 3, atol=1e-10)
    np.testing.assert_allclose(gdd, 0.0, atol=1e-9)
    np.testing.assert_allclose(g[2] - g[0], [0.8, 0.2], atol=1e-10)
    g0, gd0, _ = evaluate(b, np.array([-0.1]), duration=0.5)
    np.testing.assert_allclose(g0[0], 0.0, atol=1e-12)


def test_target_derivatives_match_finite_differences():
    rng = np.random.default_rng(1)
    b = target(*rng.normal(size=(5, 4)), 0.4)
    u = np.linspace(0.01, 0.39, 20)
    h = 1e-6
    g_p, gd_p, _ = evaluate(b, u + h, duration=0.4)
    g_m, gd_m, _ = evaluate(b, u - h, duration=0.4)
    _, gd, gdd = evaluate(b, u, duration=0.4)
    np.testing.assert_allclose((g_p - g_m) / (2 * h), gd, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose((gd_p - gd_m) / (2 * h), gdd, rtol=1e-5, atol=1e-5)


# Transformed systems ------------------------------------------------------------------------------

def test_without_forcing_the_thesis_form_tracks_its_polynomial_exactly(demo):
    p = learn(demo, Formulation.MUELLING)
    p = p.replace(weights=np.zeros_like(p.weights))
    s = initial_state(p, goal_position=p.goal_position + 0.3, goal_velocity=p.goal_velocity - 1.0)
    r = rollout(p, s, dt=0.002)
    b = target(s.start_position, s.velocity, p.start_acceleration, s.goal_position, s.goal_velocity,
               s.duration)
    g, gd, _ = evaluate(b, r.t, duration=s.duration)
    # e = y - g obeys a homogeneous ODE from e(0) = e'(0) = 0, so only RK4's O(dt^4) error remains.
    np.testing.assert_allclose(r.position, g, rtol=0, atol=1e-7)
    np.testing.assert_allclose(r.velocity, gd, rtol=0, atol=1e-6)


def test_eta_is_one_on_the_demonstration_and_the_literal_rule_agrees_for_positive_amplitudes(demo):
    p = learn(demo, Formulation.MUELLING)
    np.testing.assert_allclose(amplitude_scaling(p, p.goal_position, p.start_position), 1.0)
    lit = p.replace(config=DmpConfig(amplitude_scaling=AmplitudeScaling.LITERAL))
    shift = np.linspace(-0.5, 0.5, 7)
    a = p.amplitude
    ours = amplitude_scaling(p, p.goal_position + shift, p.start_position)
    literal = amplitude_scaling(lit, lit.goal_position + shift, lit.start_position)
    np.testing.assert_allclose(literal, (1 + a + shift) ** 2 / (1 + a) ** 2)
    positive = a > 0
    assert positive.any() and (~positive).any()
    np.testing.assert_allclose(ours[positive], literal[positive])
    # Mirrored joints: moving the goal further along the demonstration's direction grows eta.
    np.testing.assert_allclose(ours[~positive], (1 + np.abs(a) - shift) [~positive] ** 2
                               / (1 + np.abs(a[~positive])) ** 2)


def test_kober_and_ijspeert_eta_is_the_amplitude(demo):
    for f in (Formulation.KOBER, Formulation.IJSPEERT):
        p = learn(demo, f)
        np.testing.assert_allclose(amplitude_scaling(p, p.goal_position + 0.1, p.start_position),
                                   p.amplitude + 0.1)


# Integration --------------------------------------------------------------------------------------

def test_rollout_equals_repeated_steps(primitive):
    s = initial_state(primitive, goal_position=primitive.goal_position + 0.1)
    r = rollout(primitive, s, t_end=0.1, dt=0.002)
    for k in range(1, r.t.shape[0]):
        s = dmp_step(primitive, s, 0.002)
        np.testing.assert_allclose(s.position, r.position[k], atol=1e-12)
        np.testing.assert_allclose(s.velocity, r.velocity[k], atol=1e-11)
        np.testing.assert_allclose(s.acceleration, r.acceleration[k], atol=1e-9)


def test_steps_ahead_are_the_repeated_steps(primitive):
    # DmpSource hands out a running movement's steps from these: the goal, duration and target
    # fields exactly the state's, the phase and motion the repeated step's to rounding.
    s = dmp_step(primitive, initial_state(primitive, goal_position=primitive.goal_position + 0.1),
                 0.002)
    ahead = steps_ahead(primitive, s, 0.002, 150)
    assert ahead.shape == (150, state_size(primitive.n_dofs))
    n, fixed = primitive.n_dofs, N_STATE_FIXED
    for k in range(150):
        s = dmp_step(primitive, s, 0.002)
        x = state_to_vector(s)
        np.testing.assert_array_equal(ahead[k, 1:fixed], x[1:fixed])
        np.testing.assert_array_equal(ahead[k, fixed + 3 * n:], x[fixed + 3 * n:])
        assert ahead[k, 0] == pytest.approx(x[0], rel=1e-13)
        np.testing.assert_allclose(ahead[k, fixed:fixed + n], s.position, atol=1e-12)
        np.testing.assert_allclose(ahead[k, fixed + n:fixed + 2 * n], s.velocity, atol=1e-11)
        np.testing.assert_allclose(ahead[k, fixed + 2 * n:fixed + 3 * n], s.acceleration,
                                   atol=1e-9)
    with pytest.raises(DmpError, match="steps_ahead"):
        steps_ahead(primitive, s, 0.0, 3)


def test_rk4_error_falls_with_the_fourth_power_of_the_step(demo):
    for f in Formulation:
        p = learn(demo, f)
        reference = rollout(p, dt=0.0001)
        errors = [np.abs(rollout(p, dt=dt).velocity[-1] - reference.velocity[-1]).max()
                  for dt in (0.01, 0.005)]
        assert errors[0] / errors[1] > 12.0, (f, errors)      # 2^4 = 16 in the limit


def test_rollout_lands_exactly_on_t_end(primitive):
    r = rollout(primitive, t_end=0.5, dt=0.003)
    assert r.t[-1] == pytest.approx(0.5, abs=1e-15)
    assert r.phase[-1] == pytest.approx(math.exp(-primitive.config.alpha_z), rel=1e-12)


def test_state_vector_round_trip(primitive):
    s = change_goal(primitive, dmp_step(primitive, initial_state(primitive), 0.01), duration=0.6)
    x = state_to_vector(s)
    assert x.shape == (state_size(7),)
    back = state_from_vector(x, 7)
    np.testing.assert_array_equal(state_to_vector(back), x)
    with pytest.raises(DmpError, match="shape"):
        state_from_vector(x[:-1], 7)


# Changes during the movement ----------------------------------------------------------------------

def advance(p, s, t, dt=0.001):
    for _ in range(int(round(t / dt))):
        s = dmp_step(p, s, dt)
    return s


@pytest.mark.parametrize("t_change", [0.1, 0.25, 0.4])
def test_thesis_form_reaches_a_goal_changed_mid_motion(primitive, t_change):
    p = primitive
    s = advance(p, initial_state(p), t_change)
    new_goal, new_vel = p.goal_position + 0.15, p.goal_velocity + 0.4
    s = change_goal(p, s, goal_position=new_goal, goal_velocity=new_vel)
    s = advance(p, s, p.duration - t_change)
    # The demonstration itself is reproduced to ~0.2 mrad / ~10 mrad/s at T_f (LWR's fitting error).
    assert np.abs(s.position - new_goal).max() < 1e-3
    assert np.abs(s.velocity - new_vel).max() < 0.03


def test_replanned_target_is_twice_differentiable_at_the_change(primitive):
    p = primitive
    s = advance(p, initial_state(p), 0.2)
    t = virtual_time(p, s)
    old = evaluate(s.target_coefficients, np.array([t - s.target_start]),
                   duration=s.target_end - s.target_start)
    s2 = change_goal(p, s, goal_position=p.goal_position - 0.2, goal_velocity=p.goal_velocity + 1.0)
    new = evaluate(s2.target_coefficients, np.array([t - s2.target_start]),
                   duration=s2.target_end - s2.target_start)
    for a, b in zip(old, new):
        np.testing.assert_allclose(a, b, atol=1e-9)


def test_a_new_duration_moves_the_hit_and_the_goal_is_still_reached(primitive):
    p = primitive
    s = advance(p, initial_state(p), 0.2)
    s = change_goal(p, s, duration=0.6)             # the ball comes 0.1 s later than planned
    assert virtual_time(p, s) == pytest.approx(0.2 * 0.6 / 0.5)
    remaining = 0.6 * (1.0 - 0.2 / 0.5)               # the same fraction of the new duration is left
    s = advance(p, s, remaining)
    assert s.phase == pytest.approx(math.exp(-p.config.alpha_z), rel=1e-9)
    assert np.abs(s.position - p.goal_position).max() < 1e-3
    assert np.abs(s.velocity - p.goal_velocity).max() < 0.02


def test_goal_change_after_the_hit_continues_on_the_new_line(primitive):
    p = primitive
    s = advance(p, initial_state(p), 0.55)
    s = change_goal(p, s, goal_position=p.goal_position + 0.05, goal_velocity=p.goal_velocity)
    assert s.target_end == s.target_start
    s = advance(p, s, 0.3)
    line = p.goal_position + 0.05 + p.goal_velocity * (virtual_time(p, s) - p.duration)
    assert np.abs(s.position - line).max() < 5e-3


# Imitation learning -------------------------------------------------------------------------------

def test_least_squares_fits_closer_than_lwr(demo):
    errs = {}
    for reg in Regression:
        p = learn(demo, Formulation.MUELLING, regression=reg)
        errs[reg] = np.sqrt(np.mean((rollout(p, dt=0.002).position - demo.position) ** 2))
    assert errs[Regression.LEAST_SQUARES] < errs[Regression.LWR] < 1e-3


def test_lwr_error_falls_with_more_basis_functions(demo):
    errs = [np.sqrt(np.mean((rollout(learn(demo, Formulation.MUELLING, n_basis=n), dt=0.002).position
                             - demo.position) ** 2)) for n in (15, 30, 60)]
    assert errs[0] > 2 * errs[1] > 4 * errs[2]


def test_learning_from_positions_only_at_a_lower_rate():
    demo = striking_demonstration(seed=4, rate_hz=250.0)
    p = learn_primitive(demo.t, demo.position)           # derivatives by finite differences
    r = rollout(p, dt=0.004)
    assert np.sqrt(np.mean((r.position - demo.position) ** 2)) < 1e-3
    assert np.abs(p.goal_velocity - demo.velocity[-1]).max() < 0.02


def test_learning_from_non_uniform_samples():
    demo = striking_demonstration(seed=5, rate_hz=1000.0)
    keep = np.unique(np.concatenate([[0], np.random.default_rng(5).choice(501, 240, replace=False),
                                     [500]]))
    p = learn_primitive(demo.t[keep], demo.position[keep], demo.velocity[keep],
                        demo.acceleration[keep])
    r = rollout(p, dt=0.001)
    assert np.sqrt(np.mean((r.position - demo.position) ** 2)) < 1e-3


def test_stacked_primitives_run_each_as_alone(demo):
    a = learn(demo, Formulation.MUELLING)
    other = striking_demonstration(seed=9)
    b = learn_primitive(other.t, other.position, other.velocity, other.acceleration)
    both = stack_primitives([a, b])
    assert both.n_dofs == 14
    r = rollout(both, dt=0.002)
    np.testing.assert_allclose(r.position[:, :7], rollout(a, dt=0.002).position, atol=1e-12)
    with pytest.raises(DmpError, match="formulation"):
        stack_primitives([a, learn(demo, Formulation.KOBER)])


def test_stateful_wrapper_follows_the_pure_functions(primitive):
    dmp = Dmp(primitive)
    dmp.reset(goal_position=primitive.goal_position + 0.1)
    for _ in range(100):
        dmp.step(0.001)
    dmp.set_goal(duration=0.55)
    y, yd, ydd = dmp.step(0.001)
    s = advance(primitive, initial_state(primitive, goal_position=primitive.goal_position + 0.1), 0.1)
    s = dmp_step(primitive, change_goal(primitive, s, duration=0.55), 0.001)
    np.testing.assert_allclose(y, s.position, atol=1e-12)
    assert dmp.time == pytest.approx(virtual_time(primitive, s))


# Bad input ----------------------------------------------------------------------------------------

def test_bad_demonstrations_are_named(demo):
    t, q = demo.t, demo.position
    with pytest.raises(DmpError, match="30 samples; at least 100 are needed"):
        learn_primitive(t[:30], q[:30])
    with pytest.raises(DmpError, match=r"shape \(K, D\)"):
        learn_primitive(t, q[:-1])
    bad = q.copy()
    bad[10, 2] = np.nan
    with pytest.raises(DmpError, match="positions must be finite"):
        learn_primitive(t, bad)
    with pytest.raises(DmpError, match="increase strictly"):
        learn_primitive(t[::-1], q)
    with pytest.raises(DmpError, match="velocities must have shape"):
        learn_primitive(t, q, demo.velocity[:, :3])
    flat = q.copy()
    flat[-1, 1] = flat[0, 1]
    with pytest.raises(DmpError, match=r"joint\(s\) \[1\] end where they start"):
        learn_primitive(t, flat, formulation=Formulation.KOBER)
    learn_primitive(t, flat, formulation=Formulation.MUELLING)       # Eq. 3.8 copes


def test_bad_run_inputs_are_named(primitive):
    with pytest.raises(DmpError, match="duration must be a positive"):
        initial_state(primitive, duration=-0.1)
    with pytest.raises(DmpError, match=r"goal_position must have shape \(7,\)"):
        initial_state(primitive, goal_position=np.zeros(6))
    with pytest.raises(DmpError, match="goal_velocity must be finite"):
        change_goal(primitive, initial_state(primitive), goal_velocity=np.full(7, np.inf))
    with pytest.raises(DmpError, match="dt must be"):
        dmp_step(primitive, initial_state(primitive), 0.0)
    assert issubclass(DmpError, TableTennisError)


def test_config_loads_from_yaml(tmp_path):
    path = tmp_path / "dmp.yaml"
    path.write_text("alpha_z: 4.0\nn_basis: 35\nbasis_overlap: 0.4\ntime_step: 0.002\n")
    cfg = load_yaml(DmpConfig, path)
    assert (cfg.alpha_z, cfg.n_basis, cfg.basis_overlap, cfg.time_step) == (4.0, 35, 0.4, 0.002)
    assert cfg.alpha_y == DmpConfig().alpha_y
    path.write_text("n_basis: 35\nwidth: 3\n")
    with pytest.raises(ConfigError, match="unknown field.*width"):
        load_yaml(DmpConfig, path)


def test_config_from_dict_and_bad_values():
    cfg = from_dict(DmpConfig, {"n_basis": 30, "regression": "least_squares",
                                "amplitude_scaling": "literal"})
    assert cfg.regression is Regression.LEAST_SQUARES and cfg.n_basis == 30
    for bad, name in (({"alpha_z": -1.0}, "alpha_z"), ({"n_basis": 1}, "n_basis"),
                      ({"basis_overlap": 1.0}, "basis_overlap"), ({"time_step": 0.0}, "time_step"),
                      ({"regression": "magic"}, "regression"), ({"beta_y": float("nan")}, "beta_y")):
        with pytest.raises(ConfigError, match=name):
            from_dict(DmpConfig, bad)
