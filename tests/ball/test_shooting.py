"""The one shooting solver: each Jacobian update converges on a flight with a closed-form answer."""

from __future__ import annotations

import numpy as np
import pytest

from tabletennis.ball.shooting import JacobianUpdate, shoot
from tabletennis.errors import ShootingError

G = 9.81
P0 = np.array([0.0, 0.0, 0.5])
T = 0.6


def landing_residual(target):
    """Drag-free flight: where the ball is after T seconds, minus the target (smooth, nonlinear
    through the quadratic speed term added to make Newton work)."""
    def r(v):
        p = P0 + v * T + np.array([0.0, 0.0, -0.5 * G * T * T])
        return p + 0.01 * (v @ v) * np.array([0.0, 1.0, 0.0]) - target
    return r


@pytest.mark.parametrize("update", list(JacobianUpdate))
def test_every_update_converges_to_the_velocity_that_lands_on_the_target(update):
    target = np.array([0.4, -2.0, 0.0])
    res = shoot(landing_residual(target), np.array([0.5, -3.0, 2.0]), tolerance=1e-10,
                max_steps=40, update=update)
    assert res.converged and np.max(np.abs(res.residual)) < 1e-10
    assert np.max(np.abs(landing_residual(target)(res.x))) < 1e-10
    if update is not JacobianUpdate.CHORD:
        assert res.steps <= 12


def test_it_stops_after_max_steps_and_reports_the_last_evaluated_iterate():
    target = np.array([0.4, -2.0, 0.0])
    r = landing_residual(target)
    res = shoot(r, np.array([5.0, 5.0, 5.0]), tolerance=1e-14, max_steps=1,
                update=JacobianUpdate.CHORD)
    assert not res.converged and res.steps == 1
    np.testing.assert_array_equal(res.residual, r(res.x))


def test_a_degenerate_flight_names_the_velocity():
    def r(v):
        return None if v[0] > 1.0 else v - np.array([2.0, 0.0, 0.0])
    with pytest.raises(ShootingError, match=r"the flight from .* is degenerate"):
        shoot(r, np.zeros(3), tolerance=1e-9, max_steps=5)
