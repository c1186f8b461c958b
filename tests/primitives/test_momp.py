"""The mixture's motion (thesis Eq. 3.1, Algorithm 3): the combined primitive moves exactly as the
weighted average of the primitives' motions, the library mixes starts and durations, and the
DmpSource plays the same mixture stacked or combined."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from tabletennis.errors import DmpError
from tabletennis.primitives.demos import demonstration_library
from tabletennis.primitives.dmp import change_goal, initial_state, learn_primitive, rollout
from tabletennis.primitives.dmp_source import DmpSource
from tabletennis.primitives.library import LibraryEntry
from tabletennis.primitives.momp import MovementLibrary, SampledMotion, combine_primitives
from tabletennis.primitives.primitive import stack_primitives

L, D = 4, 7


@pytest.fixture(scope="module")
def library():
    demos = demonstration_library(L, seed=3)
    prims = [learn_primitive(d.t, d.position, d.velocity, d.acceleration, ) for d in demos]
    return MovementLibrary.from_entries(
        [LibraryEntry(p, name=f"p{i}", augmented_state=np.full(6, float(i)))
         for i, p in enumerate(prims)])


def stacked_average(prims, c, y0, g, gd, tau, change=None):
    """The L primitives run stacked (each from rest at y0), averaged with c; change = (after_steps,
    g2, gd2, tau2) switches the goal mid-way."""
    st = stack_primitives(prims)
    z = np.zeros(L * D)
    tile = lambda v: np.tile(v, L)  # noqa: E731
    s = initial_state(st, start_position=tile(y0), start_velocity=z, start_acceleration=z,
                      goal_position=tile(g), goal_velocity=tile(gd), duration=tau)
    runs = []
    if change is not None:
        k, g2, gd2, tau2 = change
        first = rollout(st, s, t_end=k * 0.002, dt=0.002)
        runs.append(first)
        s = s.replace(phase=float(first.phase[-1]), position=first.position[-1],
                      velocity=first.velocity[-1], acceleration=first.acceleration[-1])
        s = change_goal(st, s, goal_position=tile(g2), goal_velocity=tile(gd2), duration=tau2)
    runs.append(rollout(st, s, t_end=0.3, dt=0.002))
    return [np.einsum("l,kld->kd", c, r.position.reshape(-1, L, D)) for r in runs]


def test_the_combined_primitive_moves_as_the_weighted_average_even_through_a_goal_change(library):
    prims = list(library.primitives)
    c = np.array([0.1, 0.5, 0.0, 0.4])
    y0 = prims[0].start_position + 0.03
    g, gd = prims[1].goal_position - 0.2, prims[1].goal_velocity * 0.7
    g2, gd2 = g + 0.05, gd + 0.2
    expect = stacked_average(prims, c, y0, g, gd, 0.45, change=(60, g2, gd2, 0.43))
    z = np.zeros(D)
    m1 = combine_primitives(prims, c, y0, g)
    s = initial_state(m1, start_position=y0, start_velocity=z, start_acceleration=z,
                      goal_position=g, goal_velocity=gd, duration=0.45)
    first = rollout(m1, s, t_end=60 * 0.002, dt=0.002)
    np.testing.assert_allclose(first.position, expect[0], atol=1e-12)
    s = s.replace(phase=float(first.phase[-1]), position=first.position[-1],
                  velocity=first.velocity[-1], acceleration=first.acceleration[-1])
    m2 = combine_primitives(prims, c, y0, g2)   # a new goal: a new combination (its eta)
    s = change_goal(m2, s, goal_position=g2, goal_velocity=gd2, duration=0.43)
    np.testing.assert_allclose(rollout(m2, s, t_end=0.3, dt=0.002).position, expect[1],
                               atol=1e-12)
    with pytest.raises(DmpError, match="mixture weights"):
        combine_primitives(prims, np.zeros(L), y0, g)


def test_the_library_mixes_starts_durations_and_motions(library):
    c = library.weights([1.0, 1.0, 0.0, 2.0])
    assert c.sum() == pytest.approx(1.0)
    assert library.duration(c) == pytest.approx(c @ library.durations)
    g = library.primitives[0].goal_position
    np.testing.assert_allclose(library.start(c, g), c @ library.starts)
    np.testing.assert_allclose(library.start(c, g, relative=True), g - c @ library.amplitudes)
    # One primitive alone, started where it was demonstrated, reproduces its demonstration's end.
    p = library.primitives[2]
    run = library.rollout(library.one_hot(2), p.start_position, p.goal_position,
                          p.goal_velocity, p.duration, dt=0.002)
    np.testing.assert_allclose(run.position[-1], p.goal_position, atol=2e-3)
    motion = SampledMotion(1.0, run)
    assert motion.t1 == pytest.approx(1.0 + p.duration)
    q, qd, _ = motion.at(1.0 + 0.5 * run.t[1])   # halfway between the first two samples
    np.testing.assert_allclose(q, 0.5 * (run.position[0] + run.position[1]))
    np.testing.assert_allclose(motion.sample([0.0, 9.0])[0], run.position[[0, -1]])   # held
    with pytest.raises(DmpError, match="augmented state"):
        MovementLibrary.from_entries([LibraryEntry(p)])
    with pytest.raises(DmpError, match="primitive index"):
        library.one_hot(L)


def test_the_dmp_source_plays_the_mixture_combined_as_stacked(library):
    prims = list(library.primitives)
    c = np.array([0.2, 0.0, 0.5, 0.3])
    outs = []
    for combine in (False, True):
        s = DmpSource(prims, time_step=0.002, combine=combine)
        ctx = s.CreateDefaultContext()
        s.GetInputPort("mixture_weights").FixValue(ctx, c)
        s.GetInputPort("start_position").FixValue(ctx, prims[0].start_position)
        goal = s.GetInputPort("goal_position").FixValue(ctx, prims[2].goal_position)
        s.GetInputPort("goal_velocity").FixValue(ctx, prims[2].goal_velocity)
        s.GetInputPort("duration").FixValue(ctx, [0.4])
        sim = Simulator(s, ctx)
        sim.AdvanceTo(0.2)
        goal.GetMutableData().set_value(prims[2].goal_position + 0.1)
        sim.AdvanceTo(0.4)
        outs.append(np.array(s.GetOutputPort("desired_state").Eval(ctx)))
    np.testing.assert_allclose(outs[1], outs[0], atol=1e-10)


def test_a_sampled_motion_at_one_time_is_its_sample_there_bit_for_bit():
    """SampledMotion.at (the control loop's scalar path) against sample() at that one time: the
    same numbers inside the span, at its knots and ends, and held outside it."""
    from tabletennis.primitives.integration import Rollout
    rng = np.random.default_rng(2)
    for _ in range(60):
        n = int(rng.integers(2, 200))
        t = np.cumsum(np.r_[0.0, rng.uniform(1e-3, 3e-3, n - 1)])
        run = Rollout(t, np.linspace(1.0, 0.0, n), *(rng.normal(size=(n, 7)) for _ in range(3)))
        motion = SampledMotion(float(rng.uniform(0.0, 5.0)), run)
        times = np.r_[motion.t0 + rng.uniform(-0.1, t[-1] + 0.1, 30), motion.t0 + t, motion.t1]
        for tt in times:
            for one, many in zip(motion.at(tt), motion.sample(np.array([tt]))):
                np.testing.assert_array_equal(one, many[0])
    np.testing.assert_array_equal(motion.at(motion.t1 + 1.0)[0], run.position[-1])
