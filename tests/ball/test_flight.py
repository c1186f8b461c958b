"""Flight model: the thesis's drag constant, integrator orders, terminal velocity, Magnus direction."""

import math

import numpy as np
import pytest

from tabletennis.ball.flight import acceleration, fly, rk4_step, symplectic_euler_step
from tabletennis.ball.params import BallParams
from tabletennis.config import from_dict
from tabletennis.errors import ConfigError


def test_drag_constant_is_the_thesis_value():
    # C = c_w rho A / (2 m) with the thesis's 0.47, 1.293, 0.0013, 0.0027 (section 2.4.1).
    assert BallParams().drag_C == pytest.approx(0.47 * 1.293 * 0.0013 / (2 * 0.0027), rel=1e-12)
    assert BallParams().drag_C == pytest.approx(0.1463, abs=1e-4)


def test_drag_free_flight_is_a_parabola():
    ball = BallParams(drag_coefficient=0.0)
    p0, v0 = np.array([0.1, -2.0, 0.3]), np.array([0.5, 4.0, 2.0])
    p, v = fly(p0, v0, np.zeros(3), 0.7, ball)
    g = np.array([0, 0, -ball.gravity])
    np.testing.assert_allclose(p, p0 + v0 * 0.7 + 0.5 * g * 0.49, atol=1e-12)
    np.testing.assert_allclose(v, v0 + g * 0.7, atol=1e-12)


def test_terminal_velocity_of_a_long_fall():
    ball = BallParams()
    _, v = fly(np.zeros(3), np.zeros(3), np.zeros(3), 20.0, ball, max_step=2e-2)
    assert -v[2] == pytest.approx(math.sqrt(ball.gravity / ball.drag_C), rel=1e-6)


def _error(step_fn, h, T=0.5):
    ball = BallParams()
    p0, v0 = np.array([0.0, -3.0, 0.2]), np.array([0.3, 6.0, 1.5])
    p_ref, _ = fly(p0, v0, np.zeros(3), T, ball, max_step=1e-3)  # RK4 at 1 ms: 1e-13 m
    p, v = p0, v0
    for _ in range(round(T / h)):
        p, v = step_fn(p, v, h, ball)
    return np.linalg.norm(p - p_ref)


def test_rk4_is_fourth_order_and_symplectic_euler_first_order():
    rk4 = lambda p, v, h, b: rk4_step(p, v, np.zeros(3), h, b)  # noqa: E731
    e1, e2 = _error(rk4, 0.02), _error(rk4, 0.01)
    assert 12 < e1 / e2 < 20          # 2^4 = 16
    s1, s2 = _error(symplectic_euler_step, 0.004), _error(symplectic_euler_step, 0.002)
    assert 1.8 < s1 / s2 < 2.2        # 2^1


def test_magnus_topspin_pushes_down_and_is_off_by_default():
    v = np.array([0.0, 5.0, 0.0])          # travelling +y
    w_top = np.array([-100.0, 0.0, 0.0])   # topspin for a ball moving +y rotates about -x
    a_off = acceleration(v, w_top, BallParams())
    a_on = acceleration(v, w_top, BallParams(magnus=True))
    np.testing.assert_allclose(a_off, acceleration(v, np.zeros(3), BallParams()))
    assert a_on[2] < a_off[2] - 1.0        # about 1.9 m/s^2 extra downwards at 100 rad/s, 5 m/s
    assert a_on[2] - a_off[2] == pytest.approx(-BallParams(magnus=True).magnus_K * 500.0)


def test_bad_params_are_rejected_by_name():
    with pytest.raises(ConfigError, match="mass"):
        BallParams(mass=-1.0)
    with pytest.raises(ConfigError, match="radius"):
        from_dict(BallParams, {"radius": "big"})
