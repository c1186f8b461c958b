"""Inverse-dynamics controller: the control law on fixed inputs, and tracking in the world."""

from __future__ import annotations

import numpy as np
import pytest

from tabletennis.control.controller import (ControllerConfig, add_arm_controller,
                                            make_inverse_dynamics_controller, track_trajectory)
from tabletennis.planning.strokes import READY
from tabletennis.errors import ConfigError
from tabletennis.world.config import WorldConfig
from tabletennis.world.world import World


@pytest.fixture(scope="module")
def world_with_controller():
    world = World(WorldConfig())
    ctrl = add_arm_controller(world.builder, world)
    return world, ctrl


def test_control_law_on_fixed_inputs(world_with_controller):
    """tau = M (a_d + Kp e + Kd e_dot) + C v - tau_g, checked against the control plant itself."""
    _, ctrl = world_with_controller
    plant = ctrl.control_plant
    kp, kd = np.full(7, 400.0), np.full(7, 40.0)
    controller = make_inverse_dynamics_controller(plant, kp, kd, None)
    ctx = controller.CreateDefaultContext()
    rng = np.random.default_rng(1)
    q, v = READY + rng.normal(0, 0.1, 7), rng.normal(0, 0.5, 7)
    q_d, v_d, a_d = READY, np.zeros(7), rng.normal(0, 2.0, 7)
    controller.GetInputPort("estimated_state").FixValue(ctx, np.concatenate([q, v]))
    controller.GetInputPort("desired_state").FixValue(ctx, np.concatenate([q_d, v_d]))
    controller.GetInputPort("desired_acceleration").FixValue(ctx, a_d)
    tau = controller.GetOutputPort("torque").Eval(ctx)
    pctx = plant.CreateDefaultContext()
    plant.SetPositions(pctx, q)
    plant.SetVelocities(pctx, v)
    a_cmd = a_d + kp * (q_d - q) + kd * (v_d - v)
    expected = (plant.CalcMassMatrix(pctx) @ a_cmd + plant.CalcBiasTerm(pctx)
                - plant.CalcGravityGeneralizedForces(pctx))
    np.testing.assert_allclose(tau, expected, rtol=1e-10, atol=1e-10)


def test_torques_are_clamped_to_the_effort_limits(world_with_controller):
    _, ctrl = world_with_controller
    controller = make_inverse_dynamics_controller(ctrl.control_plant, np.full(7, 1e6),
                                                  np.zeros(7), ctrl.effort_limits)
    ctx = controller.CreateDefaultContext()
    controller.GetInputPort("estimated_state").FixValue(ctx, np.concatenate([READY, np.zeros(7)]))
    controller.GetInputPort("desired_state").FixValue(
        ctx, np.concatenate([READY + 0.5, np.zeros(7)]))
    controller.GetInputPort("desired_acceleration").FixValue(ctx, np.zeros(7))
    tau = controller.GetOutputPort("torque").Eval(ctx)
    np.testing.assert_allclose(np.abs(tau), ctrl.effort_limits)


def test_the_world_arm_holds_its_posture_and_tracks_a_swing():
    world = World(WorldConfig())
    ctrl = add_arm_controller(world.builder, world)
    from pydrake.trajectories import PiecewisePolynomial
    q_swing = READY + np.array([0.3, 0.2, -0.2, -0.3, 0.2, 0.2, 0.0])
    traj = PiecewisePolynomial.CubicWithContinuousSecondDerivatives(
        [0.0, 0.3, 0.8, 1.2], np.array([READY, READY, q_swing, q_swing]).T,
        np.zeros(7), np.zeros(7))
    track_trajectory(world.builder, ctrl, traj)
    world.finalize()
    world.set_arm_state(READY)
    worst = 0.0
    for t in np.arange(0.02, 1.2, 0.02):
        world.advance_to(t)
        q = world.plant.GetPositions(world.plant_context, world.handles.wam)
        worst = max(worst, float(np.max(np.abs(q - traj.value(world.time).ravel()))))
    # The model matches the plant, so only the discretisation is left: a few milliradians.
    assert worst < 5e-3


def test_gains_are_checked_by_name():
    with pytest.raises(ConfigError, match="kp"):
        ControllerConfig(kp=(1.0,) * 6)
    with pytest.raises(ConfigError, match=r"kd\[2\]"):
        ControllerConfig(kd=(1.0, 1.0, -1.0, 1.0, 1.0, 1.0, 1.0))
