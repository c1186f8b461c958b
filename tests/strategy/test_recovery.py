"""End to end on a quick simulated study (one set per game): MMS recovers the planted expert's reward
and its key elements, and finds none of them in the control; the games come out as in the thesis."""

import pytest

from tabletennis.strategy.evaluation import (KEY_ELEMENTS, EvaluationConfig, Experiment,
                                             compare_weights, expert_rank, key_elements)
from tabletennis.strategy.matches import MatchSimulator, study_config
from tabletennis.strategy.players import CONTROL_EXPERT, THESIS_EXPERT, default_roster, reward_vector


@pytest.fixture(scope="module")
def studies():
    sim = MatchSimulator(study_config(quick=True, seed=0))
    return {name: sim.study(default_roster(planted)) for name, planted in
            (("planted", THESIS_EXPERT), ("control", CONTROL_EXPERT))}


def test_the_expert_wins_and_the_naive_players_lose(studies):
    s = studies["planted"]
    me, them = s.game("Expert", "competitive").score
    assert me == 11 and them < 11
    for i in range(1, 6):
        a, b = s.game(f"Naive {i}", "competitive").score
        assert b == 11 and a < 11


def test_mms_recovers_the_planted_reward_and_its_key_elements(studies):
    ex = Experiment(studies["planted"].data, config=EvaluationConfig())
    w = ex.learn_all("MMS", 3)
    cmp = compare_weights(w, reward_vector(THESIS_EXPERT))
    assert cmp["sign_agreement"] == 1.0 and cmp["rank_correlation"] > 0.5
    assert all(key_elements(w)[k]["found"] for k in KEY_ELEMENTS)
    assert expert_rank(ex.loso("MMS", 3)) == 1
    assert w[-1] > 0                        # winning is rewarded


def test_no_key_element_comes_out_of_the_control(studies):
    ex = Experiment(studies["control"].data, config=EvaluationConfig())
    w = ex.learn_all("MMS", 3)
    assert not any(key_elements(w)[k]["found"] for k in KEY_ELEMENTS)
    # and the control's own dominant weights still come out with their signs
    assert compare_weights(w, reward_vector(CONTROL_EXPERT))["sign_agreement"] >= 0.6
