"""The gating network (thesis Eq. 3.2, Algorithm 2, Appendix C): its weights, its responsibility-
weighted linear Bayesian regression, and its pruning."""

import math
from dataclasses import replace

import numpy as np
import pytest

from tabletennis.errors import ConfigError, DmpError
from tabletennis.primitives.gating import (GatingConfig, features, initial_state, library_spread,
                                           responsibilities, reward_of, update)

CFG = GatingConfig()
STATES = np.array([[0.0], [1.0], [2.0], [3.0], [4.0]])   # five primitives along one axis
SPREAD = library_spread(STATES)
REWARD = np.array([0.05, 0.05, 0.9, 0.05, 0.05])         # primitive 2 is the one that works


def mean_weights(state, grid=np.linspace(-0.5, 4.5, 51)):
    return np.mean([responsibilities(state, np.array([s]), STATES, SPREAD, CFG) for s in grid], 0)


def test_weights_are_a_gaussian_around_each_primitive_normalised():
    g = initial_state(5, CFG)
    c = responsibilities(g, np.array([2.0]), STATES, SPREAD, CFG)
    assert abs(c.sum() - 1.0) < 1e-12 and np.argmax(c) == 2
    assert c[1] == pytest.approx(c[3]) and c[0] == pytest.approx(c[4])   # symmetric
    # The prior (lambda_i = [ln r_0, 0]): log(c_1 / c_2) = -d^2 / (2 w^2), d = 1 / spread.
    assert math.log(c[1] / c[2]) == pytest.approx(-0.5 / CFG.width**2 / SPREAD[0] ** 2)
    phi = features(np.array([1.5]), STATES, SPREAD, CFG.width)
    np.testing.assert_allclose(phi[:, 0], 1.0)
    np.testing.assert_allclose(phi[:, 1], np.exp(-0.5 * ((1.5 - STATES[:, 0]) / SPREAD[0]) ** 2
                                                 / CFG.width**2))
    assert np.all(phi[:, 1] <= 1.0) and phi[1, 1] == phi[2, 1]


def test_the_update_is_weighted_bayesian_linear_regression():
    # N updates equal Appendix C's batch posterior: V = (V0^-1 + beta Phi^T W Phi)^-1,
    # m = V (V0^-1 m0 + beta Phi^T W t), with W the responsibilities and t = ln r (credited by the
    # prior responsibilities c_i: posterior=False).
    cfg = replace(CFG, posterior=False)
    rng = np.random.default_rng(0)
    g0 = g = initial_state(5, cfg)
    rows, ws, ys = [], [], []
    for _ in range(30):
        s = rng.uniform(0, 4, 1)
        c = responsibilities(g, s, STATES, SPREAD, cfg)
        r = float(rng.uniform(0.01, 1.0))
        g = update(g, s, c, r, r > 0.5, STATES, SPREAD, cfg)
        rows.append(features(s, STATES, SPREAD, CFG.width)); ws.append(c); ys.append(math.log(r))
    for i in range(5):
        Phi = np.array([f[i] for f in rows])
        W = np.diag([w[i] for w in ws])
        P0 = g0.precisions[i]
        P = P0 + cfg.beta * Phi.T @ W @ Phi
        m = np.linalg.solve(P, P0 @ g0.means[i] + cfg.beta * Phi.T @ W @ np.array(ys))
        np.testing.assert_allclose(g.precisions[i], P, rtol=1e-10)
        np.testing.assert_allclose(g.means[i], m, rtol=1e-8, atol=1e-10)


@pytest.mark.parametrize("seed", [1, 2, 3, 4])
def test_on_a_problem_with_one_best_primitive_its_weight_grows_and_the_others_shrink(seed):
    # Each trial, in a state drawn along the axis, returns the ball with the probability the mixture
    # gives it (sum_i c_i p_i: primitive 2 returns 95 % of its balls, the others 5 %), reward
    # exp(-0.2 m) for a return, exp(-5 m) for a miss.
    p_return = np.array([0.05, 0.05, 0.95, 0.05, 0.05])
    g = initial_state(5, CFG)
    before = mean_weights(g)
    rng = np.random.default_rng(seed)
    returned = []
    for _ in range(200):
        s = rng.uniform(-0.5, 4.5, 1)
        c = responsibilities(g, s, STATES, SPREAD, CFG)
        ok = bool(rng.random() < c @ p_return)
        r = math.exp(-0.2) if ok else reward_of(None, CFG)
        g = update(g, s, c, r, ok, STATES, SPREAD, CFG)
        returned.append(ok)
    after = mean_weights(g)
    assert before[2] < 0.25 and after[2] > 0.6
    assert np.all(after[[0, 1, 3, 4]] < before[[0, 1, 3, 4]])
    assert np.argmax(g.means[:, 0] + g.means[:, 1]) == 2   # the best predicted at its own state
    assert not g.pruned[2] and g.pruned[[0, 1, 3, 4]].sum() >= 2
    # The mixture starts returning about a third of the balls (its prior weight on primitive 2).
    assert np.mean(returned[-100:]) > 0.6 and np.mean(returned[-100:]) > np.mean(returned[:20]) + 0.2


def test_a_primitive_whose_trials_miss_is_pruned_and_leaves_the_mixture():
    g = initial_state(5, CFG)
    miss = reward_of(None, CFG)
    assert miss == pytest.approx(math.exp(-5.0))
    n = 0
    while not g.pruned[0] and n < 10:   # misses at primitive 0's own state
        c = responsibilities(g, np.array([0.0]), STATES, SPREAD, CFG)
        g = update(g, np.array([0.0]), c, miss, False, STATES, SPREAD, CFG)
        n += 1
    assert g.pruned[0] and n <= 8 and not g.pruned[2:].any()
    assert math.exp(g.means[0].sum()) < CFG.prune_reward   # its predicted reward at its state
    assert responsibilities(g, np.array([0.0]), STATES, SPREAD, CFG)[0] == 0.0
    assert g.mean_success()[0] == 0.0 and np.isnan(g.mean_success()[4])
    assert g.trials == n and g.responsibility[0] >= CFG.prune_after


def test_rewards_and_bad_inputs():
    assert reward_of(0.0, CFG) == 1.0 and reward_of(7.0, CFG) == pytest.approx(math.exp(-5.0))
    g = initial_state(5, CFG)
    with pytest.raises(DmpError, match="reward"):
        update(g, np.array([0.0]), np.full(5, 0.2), 0.0, False, STATES, SPREAD, CFG)
    with pytest.raises(DmpError, match="responsibilities"):
        update(g, np.array([0.0]), np.full(4, 0.25), 0.5, False, STATES, SPREAD, CFG)
    with pytest.raises(DmpError, match="augmented state"):
        features(np.array([0.0, 1.0]), STATES, SPREAD)
    with pytest.raises(DmpError, match="augmented state"):
        responsibilities(g, np.array([np.nan]), STATES, SPREAD, CFG)
    with pytest.raises(ConfigError, match="width"):
        GatingConfig(width=0.0)
    with pytest.raises(ConfigError, match="prior_log_reward"):
        GatingConfig(prior_log_reward=0.5)
