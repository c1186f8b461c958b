"""Inverse-dynamics tracking control of the arm, on its own arm-only control plant.

    tau = M(q) (a_d + Kp (q_d - q) + Kd (v_d - v)) + C(q, v) v - tau_g(q)

Drake's InverseDynamics system evaluates the right-hand side on a separate plant that holds only the
WAM and its racket (Drake's inverse-dynamics blocks reject a plant with a floating body, the ball).
The PD law around it is made of Drake's stateless C++ blocks rather than InverseDynamicsController,
whose PID block always carries an integral state: that continuous state made the simulator integrate
it at every step of the discrete plant, about a fifth of the step's time, for an integral gain we do not
use. The torques are clamped to the joint effort limits before they reach the world's plant.

    ctrl = add_arm_controller(world.builder, world, ControllerConfig())
    builder.Connect(source_q_v, ctrl.desired_state_input)           # [q_d, v_d] (14)
    builder.Connect(source_a, ctrl.desired_acceleration_input)      # a_d (7)
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.controllers import InverseDynamics
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import (Adder, ConstantVectorSource, Demultiplexer, Gain,
                                        MatrixGain, Saturation, TrajectorySource)
from pydrake.trajectories import Trajectory

from tabletennis.config import require_nonnegative
from tabletennis.errors import ConfigError
from tabletennis.world.models import add_arm_only


@dataclass(frozen=True)
class ControllerConfig:
    """Gains of the inverse-dynamics controller (per joint; a_cmd = a_d + kp e + kd e_dot).

    kp 400 / kd 40 (critically damped at 20 rad/s) tracked strokes in a Drake prototype
    (docs/reference-data.md D1).
    """

    kp: tuple[float, ...] = (400.0,) * 7
    kd: tuple[float, ...] = (40.0,) * 7
    clamp_to_effort_limits: bool = True

    def __post_init__(self) -> None:
        for name in ("kp", "kd"):
            gains = getattr(self, name)
            if len(gains) != 7:
                raise ConfigError(f"ControllerConfig.{name} needs 7 gains, got {len(gains)}")
            for i, g in enumerate(gains):
                require_nonnegative("ControllerConfig", **{f"{name}[{i}]": g})


@dataclass
class ArmController:
    """Handles of the controller added to a builder (`controller` is one Diagram block)."""

    controller: Diagram
    control_plant: MultibodyPlant
    effort_limits: np.ndarray = field(repr=False)

    @property
    def desired_state_input(self):
        return self.controller.GetInputPort("desired_state")

    @property
    def desired_acceleration_input(self):
        return self.controller.GetInputPort("desired_acceleration")

    @property
    def estimated_state_input(self):
        return self.controller.GetInputPort("estimated_state")

    @property
    def torque_output(self):
        return self.controller.GetOutputPort("torque")


def make_control_plant(world) -> MultibodyPlant:
    """The arm-only plant (WAM + racket, base welded as in the world), finalized."""
    plant = MultibodyPlant(time_step=0.0)
    plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, -world.config.ball.gravity])
    add_arm_only(plant, world.config.scene)
    plant.Finalize()
    return plant


def make_inverse_dynamics_controller(control_plant: MultibodyPlant, kp: np.ndarray, kd: np.ndarray,
                                     effort_limits: np.ndarray | None) -> Diagram:
    """The stateless controller Diagram.

    Input ports: estimated_state [q, v] (2n), desired_state [q_d, v_d] (2n), desired_acceleration (n).
    Output ports: torque (n), clamped to +-effort_limits when given.
    """
    n = control_plant.num_velocities()
    b = DiagramBuilder()
    negate = b.AddSystem(Gain(-1.0, 2 * n))
    error = b.AddSystem(Adder(2, 2 * n))                     # x_d - x
    pd = b.AddSystem(MatrixGain(np.hstack([np.diag(kp), np.diag(kd)])))
    command = b.AddSystem(Adder(2, n))                       # a_d + Kp e + Kd e_dot
    inverse = b.AddSystem(InverseDynamics(control_plant))
    b.Connect(negate.get_output_port(), error.get_input_port(1))
    b.Connect(error.get_output_port(), pd.get_input_port())
    b.Connect(pd.get_output_port(), command.get_input_port(0))
    b.Connect(command.get_output_port(), inverse.get_input_port_desired_acceleration())
    state_in = b.ExportInput(negate.get_input_port(), "estimated_state")
    b.ConnectInput(state_in, inverse.get_input_port_estimated_state())
    b.ExportInput(error.get_input_port(0), "desired_state")
    b.ExportInput(command.get_input_port(1), "desired_acceleration")
    torque = inverse.get_output_port_generalized_force()
    if effort_limits is not None:
        clamp = b.AddSystem(Saturation(-effort_limits, effort_limits))
        b.Connect(torque, clamp.get_input_port())
        torque = clamp.get_output_port()
    b.ExportOutput(torque, "torque")
    diagram = b.Build()
    diagram.set_name("arm_inverse_dynamics")
    return diagram


def add_arm_controller(builder: DiagramBuilder, world, config: ControllerConfig | None = None
                       ) -> ArmController:
    """Adds an inverse-dynamics controller wired to the world's arm state and torque ports."""
    config = config or ControllerConfig()
    control_plant = make_control_plant(world)
    world.keep_alive(control_plant)   # InverseDynamics points to it
    limits = np.array([world.plant.get_joint_actuator(a).effort_limit()
                       for a in world.plant.GetJointActuatorIndices(world.handles.wam)])
    controller = builder.AddSystem(make_inverse_dynamics_controller(
        control_plant, np.array(config.kp), np.array(config.kd),
        limits if config.clamp_to_effort_limits else None))
    builder.Connect(world.arm_state_output, controller.GetInputPort("estimated_state"))
    builder.Connect(controller.GetOutputPort("torque"), world.arm_actuation_input)
    return ArmController(controller, control_plant, limits)


def hold_posture(builder: DiagramBuilder, ctrl: ArmController, q: np.ndarray) -> None:
    """Wires constant references so that the controller holds the arm at posture q (7)."""
    q = np.asarray(q, dtype=float)
    if q.shape != (7,):
        raise ConfigError(f"a posture needs 7 joint angles, got shape {q.shape}")
    hold = builder.AddSystem(ConstantVectorSource(np.concatenate([q, np.zeros(7)])))
    hold.set_name("held_posture")
    zero = builder.AddSystem(ConstantVectorSource(np.zeros(7)))
    zero.set_name("zero_acceleration")
    builder.Connect(hold.get_output_port(), ctrl.desired_state_input)
    builder.Connect(zero.get_output_port(), ctrl.desired_acceleration_input)


def track_trajectory(builder: DiagramBuilder, ctrl: ArmController,
                     trajectory: Trajectory) -> TrajectorySource:
    """Wires a joint trajectory (7 rows, twice differentiable) as the controller's reference."""
    if trajectory.rows() != 7 or trajectory.cols() != 1:
        raise ConfigError(f"a joint trajectory needs 7 x 1 values, got "
                          f"{trajectory.rows()} x {trajectory.cols()}")
    source = builder.AddSystem(TrajectorySource(trajectory, output_derivative_order=2))
    source.set_name("joint_trajectory")
    split = builder.AddSystem(Demultiplexer([14, 7]))
    split.set_name("joint_trajectory_split")
    builder.Connect(source.get_output_port(), split.get_input_port())
    builder.Connect(split.get_output_port(0), ctrl.desired_state_input)
    builder.Connect(split.get_output_port(1), ctrl.desired_acceleration_input)
    return source
