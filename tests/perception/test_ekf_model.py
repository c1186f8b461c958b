"""The filter's process model: its mean is Eq. (2.1) with the thesis's bounce, its Jacobian the mean's."""

import numpy as np
import pytest

from tabletennis.ball.flight import symplectic_euler_step
from tabletennis.ball.params import BallParams, ImpactConfig
from tabletennis.frames import SceneConfig
from tabletennis.perception.ekf_model import (EstimatorError, FilterDynamics, initial_state,
                                              mahalanobis_sq, process_noise)

SCENE = SceneConfig()
DT = 1.0 / 60.0


@pytest.fixture
def dyn():
    return FilterDynamics(BallParams(), ImpactConfig().table, SCENE, max_step=2e-3)


def fd_jacobian(dyn, x, dt, eps=1e-6):
    J = np.zeros((6, 6))
    for k in range(6):
        d = np.zeros(6)
        d[k] = eps
        J[:, k] = (dyn.transition(x + d, dt).x - dyn.transition(x - d, dt).x) / (2 * eps)
    return J


def test_mean_without_bounce_is_symplectic_euler(dyn):
    x = np.array([0.1, -2.5, -0.4, 0.3, 5.0, 1.0])
    tr = dyn.transition(x, DT)
    p, v = x[:3], x[3:]
    for _ in range(9):     # ceil(16.7 ms / 2 ms) equal steps
        p, v = symplectic_euler_step(p, v, DT / 9, dyn.ball)
    assert not tr.bounced
    np.testing.assert_allclose(tr.x, np.concatenate([p, v]), atol=1e-12)


@pytest.mark.parametrize("x", [
    np.array([0.1, -2.5, -0.4, 0.3, 5.0, 1.0]),
    np.array([-0.6, -1.2, -0.2, -1.0, 8.0, -3.0]),
    np.array([0.0, -3.0, 0.0, 0.0, 12.0, 2.0]),
])
def test_jacobian_matches_finite_differences_in_free_flight(dyn, x):
    tr = dyn.transition(x, DT)
    assert not tr.bounced
    np.testing.assert_allclose(tr.F, fd_jacobian(dyn, x, DT), atol=1e-7)


@pytest.mark.parametrize("height", [0.01, 0.03, 0.05])
def test_jacobian_matches_finite_differences_through_a_bounce(dyn, height):
    z = dyn.z_contact + height
    x = np.array([0.2, -1.0, z, 0.4, 5.0, -3.5])
    tr = dyn.transition(x, DT)
    assert tr.bounced and 0.0 < tr.t_bounce < DT
    np.testing.assert_allclose(tr.F, fd_jacobian(dyn, x, DT), atol=1e-6)
    # The bounce does something: the vertical velocity changed sign.
    assert tr.x[5] > 0.0


def test_bounce_applies_the_thesis_factors(dyn):
    # A ball exactly at contact height after the first step: the velocity is scaled by eps_T.
    x = np.array([0.0, -1.0, dyn.z_contact + 1e-4, 0.0, 4.0, -2.0])
    tr = dyn.transition(x, 1e-3)
    assert tr.bounced
    v1 = symplectic_euler_step(x[:3], x[3:], 1e-3, dyn.ball)[1]
    c = ImpactConfig().table
    np.testing.assert_allclose(tr.x[3:], [c.tangential_factor * v1[0], c.tangential_factor * v1[1],
                                          -c.normal_restitution * v1[2]], rtol=1e-12)
    assert tr.p_bounce[2] == pytest.approx(dyn.z_contact, abs=1e-12)


def test_no_bounce_beside_the_table(dyn):
    x = np.array([1.5, -1.0, dyn.z_contact + 0.02, 0.0, 4.0, -3.0])
    tr = dyn.transition(x, DT)
    assert not tr.bounced and tr.x[2] < dyn.z_contact


def test_magnus_is_switched_off_in_the_filter():
    dyn = FilterDynamics(BallParams(magnus=True), ImpactConfig().table, SCENE, 2e-3)
    assert dyn.ball.magnus_K == 0.0


def test_process_noise_is_a_covariance():
    Q = process_noise(DT, 0.5)
    np.testing.assert_allclose(Q, Q.T)
    assert np.all(np.linalg.eigvalsh(Q) > 0.0)
    assert Q[3, 3] == pytest.approx(0.5 * DT)


def test_initial_state_recovers_a_ballistic_velocity(dyn):
    ball = dyn.ball
    x = np.array([0.0, -3.0, -0.5, 0.5, 6.0, 1.5])
    times = np.array([0.0, DT, 2 * DT])
    zs = [x[:3]]
    for _ in range(2):
        x = dyn.transition(x, DT).x
        zs.append(x[:3])
    R = np.diag([9e-6, 36e-6, 9e-6])
    x0, P0 = initial_state(np.array(zs), times, ball, R, 0.3)
    np.testing.assert_allclose(x0[:3], zs[-1])
    assert np.linalg.norm(x0[3:] - x[3:]) < 0.02          # m/s: the chord is second order
    assert np.all(np.linalg.eigvalsh(P0) > 0.0)
    assert mahalanobis_sq(x0[3:] - x[3:], P0[3:, 3:]) < 1.0


def test_bad_input_is_named(dyn):
    with pytest.raises(EstimatorError, match="6 finite"):
        dyn.transition(np.zeros(5), DT)
    with pytest.raises(EstimatorError, match="non-negative"):
        dyn.transition(np.zeros(6), -1.0)
    with pytest.raises(EstimatorError, match="max_step"):
        FilterDynamics(BallParams(), ImpactConfig().table, SCENE, 0.0)


def test_the_compiled_steps_give_the_python_steps_numbers_to_the_bit(dyn, monkeypatch):
    """transition's steps that cannot bounce are taken compiled (`_plain_steps`): over random
    states above, at and a little inside the table, at rest and moving, for one or several frames,
    with and without the Jacobian, the state, the Jacobian and the bounce are those of the Python
    steps, bit for bit."""
    import tabletennis.perception.ekf_model as em

    rng = np.random.default_rng(5)
    cases = []
    for i in range(600):
        p = np.array([rng.uniform(-0.8, 0.8), rng.uniform(-1.5, 1.5),
                      dyn.z_contact + rng.uniform(-0.002, 0.4)])
        v = (np.zeros(3) if i % 50 == 0 else
             np.array([rng.normal(0.0, 1.0), rng.uniform(-6.0, 6.0), rng.uniform(-4.0, 3.0)]))
        cases.append((np.r_[p, v], float(rng.choice([1 / 60, 2 / 60, rng.uniform(0.0, 0.2)])),
                      bool(i % 3)))

    def run(compiled):
        monkeypatch.setattr(em, "_COMPILED", compiled)
        return [dyn.transition(x, dt, jac) for x, dt, jac in cases]

    bounced = 0
    for a, b in zip(run(False), run(True)):
        np.testing.assert_array_equal(a.x.view(np.int64), b.x.view(np.int64))
        assert (a.F is None) == (b.F is None)
        if a.F is not None:
            np.testing.assert_array_equal(a.F.view(np.int64), b.F.view(np.int64))
        assert (a.bounced, a.t_bounce) == (b.bounced, b.t_bounce)
        if a.p_bounce is not None:
            np.testing.assert_array_equal(a.p_bounce, b.p_bounce)
        bounced += a.bounced
    assert bounced > 20   # the bounce steps, left to Python, are among them
