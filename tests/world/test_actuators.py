"""The motors' torque-speed envelope: the line it draws, and what it does to a plan no WAM can follow.

A controller tracking a reference six times faster than a joint can turn (the failure the stage
machine's unchecked backswing once caused) saturates the torques. With the envelope in the world's
actuation path the arm follows as fast as its motors allow; with the bare effort clamp it reached 3 to
14 times the speed limits. The coupling of the arm's joints (gravity, and the reaction of the other
joints' torques) can still back-drive a joint somewhat beyond its no-load speed; the bounds below are
set from measurement (single joints up to 1.39x, all together up to 1.62x).
"""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.systems.primitives import LogVectorOutput
from pydrake.trajectories import PiecewisePolynomial

from tabletennis.control.controller import add_arm_controller, track_trajectory
from tabletennis.planning.strokes import READY
from tabletennis.world.actuators import available_torque
from tabletennis.world.config import WorldConfig
from tabletennis.world.world import World

TAU = np.array([75.0, 125.0, 39.0, 30.0, 3.0, 4.0, 1.0])
V = np.array([2.39, 3.55, 5.96, 5.57, 19.8, 19.8, 38.1])


def test_the_envelope_is_the_dc_motor_line_from_stall_to_no_load():
    lo, hi = available_torque(np.zeros(7), TAU, V)
    np.testing.assert_allclose(hi, TAU)
    np.testing.assert_allclose(lo, -TAU)
    lo, hi = available_torque(0.5 * V, TAU, V)            # half the no-load speed: half forwards
    np.testing.assert_allclose(hi, 0.5 * TAU)
    np.testing.assert_allclose(lo, -TAU)                  # braking: the full current limit
    lo, hi = available_torque(V, TAU, V)
    np.testing.assert_allclose(hi, 0.0, atol=1e-12)       # at the no-load speed: nothing forwards
    lo, hi = available_torque(-1.5 * V, TAU, V)           # beyond it backwards: it must brake
    np.testing.assert_allclose(lo, 0.5 * TAU)
    np.testing.assert_allclose(hi, TAU)


def _too_fast_plan(world: World, joints, speed: float, duration: float) -> PiecewisePolynomial:
    lim = world.arm_limits
    t = np.linspace(0.0, duration, 151)
    mid, amp = 0.5 * (lim.q_lo + lim.q_hi), 0.35 * (lim.q_hi - lim.q_lo)
    Q = np.tile(READY[:, None], (1, t.size))
    for j in joints:
        f = speed * lim.v_max[j] / (2 * np.pi * amp[j])    # peak reference speed: speed x limit
        Q[j] = mid[j] + amp[j] * np.sin(2 * np.pi * f * t) * np.minimum(t / 0.3, 1.0)
        Q[j, 0] = READY[j]
    return PiecewisePolynomial.CubicWithContinuousSecondDerivatives(t, Q, np.zeros(7), np.zeros(7))


def _worst_speed_ratio(joints, duration: float = 1.5) -> float:
    world = World(WorldConfig())
    track_trajectory(world.builder, add_arm_controller(world.builder, world),
                     _too_fast_plan(world, joints, 6.0, duration))
    arm = LogVectorOutput(world.arm_state_output, world.builder, publish_period=2e-3)
    tau = LogVectorOutput(world.motors.GetOutputPort("torque"), world.builder,
                          publish_period=2e-3)
    world.finalize(READY)
    world.advance_to(duration)
    ctx = world.simulator.get_context()
    x, applied = arm.FindLog(ctx).data(), tau.FindLog(ctx).data()
    lim = world.arm_limits
    lo, hi = available_torque(x[7:].T, lim.tau_max, lim.v_max)
    # The plant never received more than the motors give at the speed they turned at.
    assert np.all(applied.T <= hi + 1e-9) and np.all(applied.T >= lo - 1e-9)
    return float(np.max(np.abs(x[7:]) / lim.v_max[:, None]))


@pytest.mark.parametrize("joint", [0, 1, 3])
def test_a_plan_six_times_too_fast_for_one_joint_is_followed_only_as_fast_as_its_motor_allows(joint):
    assert _worst_speed_ratio([joint]) < 1.5


def test_a_plan_too_fast_for_every_joint_at_once_stays_near_the_limits():
    assert _worst_speed_ratio(list(range(7))) < 1.75


@pytest.mark.parametrize("stall_ratio", [1.0, 1.6])
def test_the_system_clamps_to_the_pure_envelope(stall_ratio):
    from tabletennis.world.actuators import MotorLimits

    motors = MotorLimits(TAU, V, stall_ratio)
    ctx = motors.CreateDefaultContext()
    rng = np.random.default_rng(4)
    for _ in range(50):
        u, v = rng.normal(size=7) * 2 * TAU, rng.normal(size=7) * 1.5 * V
        motors.GetInputPort("command").FixValue(ctx, u)
        motors.GetInputPort("arm_state").FixValue(ctx, np.r_[rng.normal(size=7), v])
        lo, hi = available_torque(v, TAU, V, stall_ratio)
        np.testing.assert_allclose(motors.GetOutputPort("torque").Eval(ctx),
                                   np.clip(u, lo, hi), rtol=0, atol=1e-12)
