"""DmpSource alone: fixed input ports, forced periodic updates, and one short Simulator run."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from tabletennis.errors import DmpError
from tabletennis.primitives.demos import striking_demonstration
from tabletennis.primitives.dmp import (
    change_goal, dmp_step, initial_state, learn_primitive, rollout)
from tabletennis.primitives.dmp_source import DmpSource

D = 7


def learn(seed):
    d = striking_demonstration(seed=seed)
    return learn_primitive(d.t, d.position, d.velocity, d.acceleration)


@pytest.fixture(scope="module")
def primitive():
    return learn(0)


def tick(system, context, n=1):
    """Runs the periodic update n times, as the Simulator would at t, t + dt, ..."""
    for _ in range(n):
        context.SetDiscreteState(system.EvalUniquePeriodicDiscreteUpdate(context))
        context.SetTime(context.get_time() + system.time_step)


def out(system, context, name):
    return system.GetOutputPort(name).Eval(context)


def start_at_rest(p, **kwargs):
    return initial_state(p, start_velocity=np.zeros(D), start_acceleration=np.zeros(D), **kwargs)


def test_ports_are_named_as_documented(primitive):
    s = DmpSource(primitive)
    inputs = {s.get_input_port(i).get_name(): s.get_input_port(i).size()
              for i in range(s.num_input_ports())}
    outputs = {s.get_output_port(i).get_name(): s.get_output_port(i).size()
               for i in range(s.num_output_ports())}
    assert inputs == {"goal_position": D, "goal_velocity": D, "duration": 1, "start": 1,
                      "start_position": D, "mixture_weights": 1, "reset": 1}
    assert outputs == {"desired_position": D, "desired_velocity": D, "desired_acceleration": D,
                       "desired_state": 2 * D, "phase": 1, "started": 1}
    assert not s.HasAnyDirectFeedthrough()      # every input is latched into the state first


def test_holds_its_start_until_told_to_go_then_runs_the_primitive(primitive):
    s = DmpSource(primitive)
    ctx = s.CreateDefaultContext()
    q0 = primitive.start_position + 0.02
    s.GetInputPort("start_position").FixValue(ctx, q0)
    go = s.GetInputPort("start").FixValue(ctx, [0.0])
    tick(s, ctx, 20)
    np.testing.assert_array_equal(out(s, ctx, "desired_position"), q0)
    np.testing.assert_array_equal(out(s, ctx, "desired_velocity"), np.zeros(D))
    np.testing.assert_array_equal(out(s, ctx, "desired_acceleration"), np.zeros(D))
    assert out(s, ctx, "started")[0] == 0.0 and out(s, ctx, "phase")[0] == 1.0
    go.GetMutableData().set_value(np.array([1.0]))
    tick(s, ctx)                                           # the update that sees "go": z = 1
    assert out(s, ctx, "started")[0] == 1.0 and out(s, ctx, "phase")[0] == 1.0
    tick(s, ctx, 150)
    go.GetMutableData().set_value(np.array([0.0]))        # latched: dropping "start" does not stop it
    tick(s, ctx, 100)
    expected = rollout(primitive, start_at_rest(primitive, start_position=q0), t_end=0.25, dt=0.001)
    np.testing.assert_allclose(out(s, ctx, "desired_position"), expected.position[-1], atol=1e-12)
    np.testing.assert_allclose(out(s, ctx, "desired_velocity"), expected.velocity[-1], atol=1e-10)
    np.testing.assert_allclose(out(s, ctx, "desired_acceleration"), expected.acceleration[-1],
                               atol=1e-8)
    np.testing.assert_allclose(out(s, ctx, "desired_state"),
                               np.concatenate([expected.position[-1], expected.velocity[-1]]),
                               atol=1e-10)


def test_goal_and_duration_changed_through_the_ports_mid_motion(primitive):
    p = primitive
    s = DmpSource(p)
    ctx = s.CreateDefaultContext()
    goal = s.GetInputPort("goal_position").FixValue(ctx, p.goal_position)
    vel = s.GetInputPort("goal_velocity").FixValue(ctx, p.goal_velocity)
    dur = s.GetInputPort("duration").FixValue(ctx, [p.duration])
    tick(s, ctx, 1 + 200)                       # start, then 0.2 s
    new_goal, new_vel, new_T = p.goal_position + 0.15, p.goal_velocity + 0.4, 0.55
    goal.GetMutableData().set_value(new_goal)
    vel.GetMutableData().set_value(new_vel)
    dur.GetMutableData().set_value(np.array([new_T]))
    n_rest = int(round(new_T * (1 - 0.2 / p.duration) / 0.001))    # the remaining phase, new scale
    tick(s, ctx, n_rest)
    # The same as the pure functions ...
    st = start_at_rest(p, start_position=p.start_position)
    for _ in range(200):
        st = dmp_step(p, st, 0.001)
    st = change_goal(p, st, goal_position=new_goal, goal_velocity=new_vel, duration=new_T)
    for _ in range(n_rest):
        st = dmp_step(p, st, 0.001)
    np.testing.assert_allclose(out(s, ctx, "desired_position"), st.position, atol=1e-12)
    # ... and at the new hitting time it is at the new goal.
    assert out(s, ctx, "phase")[0] == pytest.approx(np.exp(-p.config.alpha_z), rel=1e-9)
    assert np.abs(out(s, ctx, "desired_position") - new_goal).max() < 1e-3
    assert np.abs(out(s, ctx, "desired_velocity") - new_vel).max() < 0.03


def test_mixture_outputs_the_weighted_average():
    a, b = learn(0), learn(1)
    s = DmpSource([a, b])
    ctx = s.CreateDefaultContext()
    q0 = 0.5 * (a.start_position + b.start_position)
    weights = s.GetInputPort("mixture_weights").FixValue(ctx, [3.0, 1.0])
    tick(s, ctx, 1 + 300)
    ra = rollout(a, start_at_rest(a, start_position=q0, duration=s.primitive.duration), t_end=0.3)
    rb = rollout(b, start_at_rest(b, start_position=q0, duration=s.primitive.duration), t_end=0.3)
    np.testing.assert_allclose(out(s, ctx, "desired_position"),
                               0.75 * ra.position[-1] + 0.25 * rb.position[-1], atol=1e-12)
    weights.GetMutableData().set_value(np.array([0.0, 2.0]))
    np.testing.assert_allclose(out(s, ctx, "desired_position"),          # not before the update
                               0.75 * ra.position[-1] + 0.25 * rb.position[-1], atol=1e-12)
    tick(s, ctx)
    rb = rollout(b, start_at_rest(b, start_position=q0, duration=s.primitive.duration), t_end=0.301)
    np.testing.assert_allclose(out(s, ctx, "desired_position"), rb.position[-1], atol=1e-12)


def test_bad_inputs_stop_with_a_named_error(primitive):
    s = DmpSource(primitive)
    ctx = s.CreateDefaultContext()
    s.GetInputPort("duration").FixValue(ctx, [-0.3])
    with pytest.raises(DmpError, match="duration must be a positive"):
        tick(s, ctx)
    s2 = DmpSource([primitive, primitive])
    ctx2 = s2.CreateDefaultContext()
    s2.GetInputPort("mixture_weights").FixValue(ctx2, [1.0, -1.0])
    with pytest.raises(DmpError, match="mixture_weights"):
        tick(s2, ctx2)
    with pytest.raises(DmpError, match="time_step"):
        DmpSource(primitive, time_step=0.0)


def test_simulated_alone_it_reaches_the_goal_at_the_hitting_time(primitive):
    p = primitive
    s = DmpSource(p, time_step=0.002)
    ctx = s.CreateDefaultContext()
    s.GetInputPort("goal_position").FixValue(ctx, p.goal_position - 0.1)
    s.GetInputPort("goal_velocity").FixValue(ctx, p.goal_velocity + 0.3)
    sim = Simulator(s, ctx)
    sim.AdvanceTo(p.duration + 0.001)           # past the update at T_f (outputs are held)
    assert np.abs(out(s, ctx, "desired_position") - (p.goal_position - 0.1)).max() < 1e-3
    assert np.abs(out(s, ctx, "desired_velocity") - (p.goal_velocity + 0.3)).max() < 0.03


def test_reset_returns_a_running_source_to_its_start_and_a_new_start_runs_afresh(primitive):
    s = DmpSource(primitive, time_step=0.002)
    ctx = s.CreateDefaultContext()
    q0 = primitive.start_position + 0.01
    s.GetInputPort("start_position").FixValue(ctx, q0)
    go = s.GetInputPort("start").FixValue(ctx, [1.0])
    reset = s.GetInputPort("reset").FixValue(ctx, [0.0])
    tick(s, ctx, 1 + 50)
    first = np.array(out(s, ctx, "desired_position"))
    assert out(s, ctx, "started")[0] == 1.0 and np.max(np.abs(first - q0)) > 1e-3
    go.GetMutableData().set_value(np.array([0.0]))
    reset.GetMutableData().set_value(np.array([1.0]))
    tick(s, ctx)
    assert out(s, ctx, "started")[0] == 0.0 and out(s, ctx, "phase")[0] == 1.0
    np.testing.assert_array_equal(out(s, ctx, "desired_position"), q0)
    np.testing.assert_array_equal(out(s, ctx, "desired_velocity"), np.zeros(D))
    reset.GetMutableData().set_value(np.array([0.0]))
    tick(s, ctx, 10)   # waiting: nothing moves
    np.testing.assert_array_equal(out(s, ctx, "desired_position"), q0)
    go.GetMutableData().set_value(np.array([1.0]))
    tick(s, ctx, 1 + 50)   # the same 50 steps again, from z = 1
    np.testing.assert_allclose(out(s, ctx, "desired_position"), first, atol=1e-12)
