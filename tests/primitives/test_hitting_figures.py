"""The thesis's claims about hitting primitives (Section 3.2.3), on synthetic striking demonstrations:
reproduction, goal changes (Fig. 3.4), accelerations for a near-zero amplitude (Fig. 3.5), Table 3.2."""

import numpy as np
import pytest

from tabletennis.evaluation.accuracy import TABLE_3_2, final_errors, perturbation_errors
from tabletennis.primitives.demos import demonstration_library, striking_demonstration
from tabletennis.primitives.dmp import (
    DmpConfig, Formulation, Regression, initial_state, learn_primitive, rollout)

DG, DGD = 0.15, 0.4      # Fig. 3.4's goal change: +0.15 rad, +0.4 rad/s


def learn(demo, formulation, **config):
    return learn_primitive(demo.t, demo.position, demo.velocity, demo.acceleration,
                           formulation=formulation, config=DmpConfig(**config))


@pytest.fixture(scope="module")
def demo():
    return striking_demonstration(seed=0)


@pytest.fixture(scope="module")
def forms(demo):
    return {f: learn(demo, f) for f in Formulation}


def changed(p, **kw):
    return final_errors(p, p.goal_position + DG, p.goal_velocity + DGD, **kw)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_learned_primitive_reproduces_its_demonstration(seed):
    demo = striking_demonstration(seed=seed)
    p = learn(demo, Formulation.MUELLING)
    r = rollout(p, dt=0.002)                        # the demonstration's 500 Hz sample times
    np.testing.assert_allclose(r.t, demo.t, atol=1e-12)
    rmse = np.sqrt(np.mean((r.position - demo.position) ** 2))
    assert rmse < 3e-4                              # rad; measured ~1-2e-4
    assert np.sqrt(np.mean((r.velocity - demo.velocity) ** 2)) < 0.01
    assert np.abs(r.position[-1] - demo.position[-1]).max() < 5e-4
    assert np.abs(r.velocity[-1] - demo.velocity[-1]).max() < 0.02


def test_fig_3_4_the_thesis_form_reaches_the_changed_goal(forms):
    e = changed(forms[Formulation.MUELLING])
    assert e.position.max() < 5e-4 and e.velocity.max() < 0.02


def test_fig_3_4_ijspeerts_form_does_not_reach_the_velocity(forms):
    p = forms[Formulation.IJSPEERT]
    e = changed(p)
    ours = changed(forms[Formulation.MUELLING])
    assert e.velocity.mean() > 0.1 and e.velocity.mean() > 5 * ours.velocity.mean()
    # It has no input for g-dot_f at all: asking for +0.4 rad/s alone changes nothing.
    alone = rollout(p, initial_state(p, goal_velocity=p.goal_velocity + DGD))
    np.testing.assert_array_equal(alone.velocity, rollout(p).velocity)
    assert np.all(np.abs(alone.velocity[-1] - (p.goal_velocity + DGD)) > DGD / 2)


def test_fig_3_4_kobers_form_reaches_it_with_a_larger_error_than_ours(demo):
    # Changed before the start, Kober's extra error (~4e-4 rad/s) is below LWR's fitting error, so it
    # is compared with least-squares fits that leave the formulations' own errors visible.
    ls = {f: learn(demo, f, regression=Regression.LEAST_SQUARES)
          for f in (Formulation.KOBER, Formulation.MUELLING)}
    kober, ours = changed(ls[Formulation.KOBER]), changed(ls[Formulation.MUELLING])
    assert kober.velocity.mean() < 0.1 * DGD                       # it does adapt its velocity
    assert kober.velocity.mean() > 2 * ours.velocity.mean()
    assert kober.position.mean() > 5 * ours.position.mean()


def test_fig_3_4_changed_late_kobers_form_misses_and_ours_does_not(forms):
    # A planner's late correction (at 0.7 T_f) with the default LWR fits: Kober's linear target jumps.
    T = forms[Formulation.MUELLING].duration
    kober = changed(forms[Formulation.KOBER], change_at=0.7 * T)
    ours = changed(forms[Formulation.MUELLING], change_at=0.7 * T)
    assert ours.position.max() < 1e-3 and ours.velocity.max() < 0.03
    assert kober.velocity.mean() > 5 * ours.velocity.mean()
    assert kober.position.mean() > 10 * ours.position.mean()


def test_fig_3_5_near_zero_amplitude_keeps_our_accelerations_small():
    j = 1
    demo = striking_demonstration(seed=0, near_zero_amplitude_joints=(j,))
    assert abs(demo.position[-1, j] - demo.position[0, j]) < 0.01
    ours = changed(learn(demo, Formulation.MUELLING))
    kober = changed(learn(demo, Formulation.KOBER))
    demo_peak = np.abs(demo.acceleration[:, j]).max()
    assert ours.peak_acceleration[j] < 2 * demo_peak                 # measured ~1.4x
    assert kober.peak_acceleration[j] > 20 * ours.peak_acceleration[j]   # measured ~80x
    assert ours.position[j] < 5e-4 and ours.velocity[j] < 0.02


@pytest.fixture(scope="module")
def library():
    return [learn(d, Formulation.MUELLING) for d in demonstration_library(4, seed=10)]


@pytest.mark.parametrize("setup", TABLE_3_2, ids=[s.name for s in TABLE_3_2])
def test_table_3_2_errors_at_or_below_the_thesis(library, setup):
    r = perturbation_errors(library, setup, n_trials=24, seed=7)
    assert r.pos_err <= setup.thesis_pos_err
    assert r.vel_err <= setup.thesis_vel_err
