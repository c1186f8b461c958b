"""Cost-regularised Kernel Regression (thesis Appendix B): it recovers a known smooth mapping, its
variance is calibrated, costly trials count less and leave room to explore."""

import numpy as np
import pytest

from tabletennis.errors import ConfigError, DmpError
from tabletennis.primitives.crkr import Crkr, CrkrConfig, spread

NOISE = 0.1


def truth(S):
    return (np.sin(2 * S[:, 0]) + 0.5 * S[:, 1])[:, None]


def fitted(n=200, seed=1, costs=None):
    rng = np.random.default_rng(seed)
    S = rng.uniform(-1, 1, (n, 2))
    D = truth(S) + NOISE * rng.standard_normal((n, 1))
    scale = D.std(axis=0)
    # Equal costs with ridge * cost = noise^2 / scale^2 make CrKR a Gaussian process (crkr.py).
    ridge = float((NOISE / scale[0]) ** 2)
    return Crkr(S, D, np.ones(n) if costs is None else costs, spread(S), scale,
                CrkrConfig(width=1.0, ridge=ridge)), rng


def test_it_recovers_a_known_smooth_mapping_with_a_calibrated_variance():
    model, rng = fitted()
    T = rng.uniform(-0.9, 0.9, (400, 2))
    Y = truth(T) + NOISE * rng.standard_normal((400, 1))
    z, err = [], []
    for s, y, f in zip(T, Y, truth(T)):
        mean, var = model.predict(s)
        err.append(mean - f)
        z.append((y - mean) / (np.sqrt(var) * model.output_scale))
    z, err = np.array(z).ravel(), np.array(err).ravel()
    assert np.sqrt(np.mean(err**2)) < 0.5 * NOISE            # the mean: closer than one noise
    assert 0.8 < z.std() < 1.25                             # a new trial's spread is predicted
    assert 0.9 < np.mean(np.abs(z) < 2.0) < 0.99            # ~95 % inside two standard deviations
    # Far from every trial the policy knows nothing: the variance is k(s, s) + ridge.
    assert model.predict(np.array([5.0, 5.0]))[1] == pytest.approx(1.0 + model.config.ridge)


def test_costly_trials_pull_less_and_leave_more_variance():
    S = np.array([[0.0], [0.0]])
    D = np.array([[0.0], [1.0]])
    cheap_second = Crkr(S, D, np.array([10.0, 0.1]), np.ones(1), np.ones(1), CrkrConfig(ridge=0.5))
    mean, var = cheap_second.predict(np.array([0.0]))
    assert mean[0] > 0.8   # the cheap (good) trial's meta-parameter wins
    costly = Crkr(S[:1], D[:1], np.array([10.0]), np.ones(1), np.ones(1), CrkrConfig(ridge=0.5))
    cheap = Crkr(S[:1], D[:1], np.array([0.1]), np.ones(1), np.ones(1), CrkrConfig(ridge=0.5))
    assert costly.predict(np.array([0.0]))[1] > cheap.predict(np.array([0.0]))[1]


def test_draws_are_seeded_and_spread_as_predicted():
    model, _ = fitted(50)
    s = np.array([0.3, -0.2])
    a = model.sample(s, np.random.default_rng(7))[0]
    b = model.sample(s, np.random.default_rng(7))[0]
    np.testing.assert_array_equal(a, b)
    draws = np.array([model.sample(s, np.random.default_rng(k))[0] for k in range(400)])
    mean, var = model.predict(s)
    assert draws.std() == pytest.approx(np.sqrt(var) * model.output_scale[0], rel=0.15)


def test_adding_trials_keeps_the_demonstrations_and_drops_the_oldest_beyond_the_cap():
    S = np.zeros((2, 1)); D = np.zeros((2, 1))
    m = Crkr(S, D, np.ones(2), np.ones(1), np.ones(1), CrkrConfig(max_points=3), keep=2)
    for k in range(3):
        m = m.add(np.array([float(k + 1)]), np.array([float(k + 1)]), 0.5)
    assert m.size == 3 and m.states[:2, 0].tolist() == [0.0, 0.0] and m.states[2, 0] == 3.0
    assert m.costs[2] == 2.0   # cost = 1 / reward
    with pytest.raises(DmpError, match="reward"):
        m.add(np.array([0.0]), np.array([0.0]), 0.0)
    with pytest.raises(DmpError, match="costs"):
        Crkr(S, D, np.array([1.0, -1.0]), np.ones(1), np.ones(1))
    with pytest.raises(DmpError, match="state"):
        m.predict(np.array([0.0, 1.0]))
    with pytest.raises(ConfigError, match="max_points"):
        CrkrConfig(max_points=0)
