"""Each IRL method recovers a planted reward on a small synthetic problem.

The problem: m = 5 features, rallies of 4 strokes; in every state the player picks one of 12
candidate actions whose features are random in [0, 1]. The expert picks by a softmax over a planted
reward w* = (1.5, -1, 0.6, 0, 0) (beta = 4); three sub-optimal players pick uniformly or by small
random rewards. States are 2-d and set the candidates' mean, so neighbours in state are comparable.
"""

import numpy as np
import pytest

from tabletennis.errors import ConfigError
from tabletennis.strategy.evaluation import compare_weights
from tabletennis.strategy.irl import (MmsConfig, RelEntConfig, horizon_means, mmg, mmg_qp, mms,
                                      rally_feature_counts, relative_entropy)

W_STAR = np.array([1.5, -1.0, 0.6, 0.0, 0.0])


def play(rng, w, beta, rallies, strokes=4, n_cand=12):
    F, S, R = [], [], []
    for r in range(rallies):
        for _ in range(strokes):
            s = rng.uniform(0, 1, 2)
            cand = np.clip(rng.normal(0.5, 0.25, (n_cand, 5)) + 0.2 * (s[0] - 0.5), 0, 1)
            u = beta * cand @ w
            p = np.exp(u - u.max())
            i = rng.choice(n_cand, p=p / p.sum())
            F.append(cand[i])
            S.append(s)
            R.append(r)
    return np.array(F), np.array(S), np.array(R)


@pytest.fixture(scope="module")
def problem():
    rng = np.random.default_rng(11)
    E = play(rng, W_STAR, 4.0, 120)
    others = [play(rng, w, 1.0, 120) for w in (np.zeros(5), rng.normal(0, 0.5, 5),
                                                rng.normal(0, 0.5, 5))]
    return E, others


def cosine(a, b):
    return float(a @ b / np.linalg.norm(a) / np.linalg.norm(b))


def check(w):
    assert np.linalg.norm(w) == pytest.approx(1.0)
    cw = compare_weights(np.append(w, np.zeros(15)), np.append(W_STAR, np.zeros(15)))
    assert cw["sign_agreement"] == 1.0
    assert cosine(w[:3], W_STAR[:3]) > 0.9


def test_mmg_recovers_the_planted_reward(problem):
    (FE, _, RE), others = problem
    f_E = rally_feature_counts(FE, RE).mean(axis=0)
    pol = np.array([rally_feature_counts(F, R).mean(axis=0) for F, _, R in others])
    res = mmg(f_E, pol)
    check(res.w)
    assert res.margin > 0             # the expert's value beats every sub-optimal policy


def test_mmg_projection_agrees_with_the_qp():
    rng = np.random.default_rng(3)
    for _ in range(5):
        pol = rng.uniform(0, 1, (6, 4))
        f_E = rng.uniform(0, 1, 4) + 0.8
        a, b = mmg(f_E, pol, eps=1e-12, max_iter=5000), mmg_qp(f_E, pol)
        assert a.distance == pytest.approx(b.distance, rel=1e-3)
        assert cosine(a.w, b.w) > 0.999
        assert a.margin == pytest.approx(b.margin, abs=2e-3)


def test_mms_recovers_the_planted_reward(problem):
    (FE, SE, RE), others = problem
    FN = np.vstack([F for F, _, _ in others])
    SN = np.vstack([S for _, S, _ in others])
    RN = np.concatenate([R + 1000 * i for i, (_, _, R) in enumerate(others)])
    cfg = MmsConfig(horizon=2, k=5, state_scale=(0.2, 0.2))
    check(mms(FE, RE, SE, FN, RN, SN, cfg))
    with pytest.raises(ConfigError, match="state_scale"):
        mms(FE, RE, SE, FN, RN, SN, MmsConfig(state_scale=(0.2, 0.2, 0.2)))


def test_relative_entropy_recovers_the_planted_reward(problem):
    (FE, _, RE), others = problem
    f_E = rally_feature_counts(FE, RE).mean(axis=0)
    FN = np.vstack([rally_feature_counts(F, R) for F, _, R in others])
    res = relative_entropy(f_E, FN, RelEntConfig(l1=0.02))
    check(res.w)
    # at the optimum the tilted sub-optimal features match the expert's up to the l1 term
    a = FN @ res.w_raw
    p = np.exp(a - a.max())
    p /= p.sum()
    grad = f_E - p @ FN
    active = res.w_raw != 0
    np.testing.assert_allclose(grad[active], 0.02 * np.sign(res.w_raw[active]), atol=1e-4)
    assert np.all(np.abs(grad[~active]) <= 0.02 + 1e-4)
    assert res.l1 == 0.02
    # separable and too little l1: unbounded; lambda is doubled until it is bounded, or it says so
    low = relative_entropy(f_E, FN, RelEntConfig(l1=1e-3))
    assert low.l1 > 1e-3 and np.isfinite(low.w_raw).all()
    with pytest.raises(ConfigError, match="unbounded"):
        relative_entropy(f_E, FN, RelEntConfig(l1=1e-4, max_raise=1))


def test_horizon_means_and_counts_by_hand():
    F = np.array([[1.0], [2.0], [3.0], [10.0], [20.0]])
    R = np.array([0, 0, 0, 1, 1])
    np.testing.assert_allclose(horizon_means(F, R, 2)[:, 0], [1.5, 2.5, 3.0, 15.0, 20.0])
    np.testing.assert_allclose(horizon_means(F, R, 1)[:, 0], F[:, 0])
    np.testing.assert_allclose(rally_feature_counts(F, R, 0.5)[:, 0],
                               [(1 + 1.0 + 0.75) / 1.75, (10 + 10) / 1.5])
    with pytest.raises(ConfigError, match="contiguous"):
        rally_feature_counts(F, np.array([0, 1, 0, 1, 1]))
