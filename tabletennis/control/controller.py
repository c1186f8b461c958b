"""Inverse-dynamics tracking control of the arm, on its own arm-only control plant.

Drake's InverseDynamicsController rejects a plant with a floating body (the ball), so the controller
gets the usual separate plant: the WAM and its racket, welded as in the world, nothing else. Its
output torques are clamped to the joint effort limits before they reach the world's plant.

    ctrl = add_arm_controller(world.builder, world, ControllerConfig())
    builder.Connect(source.q_v_output, ctrl.desired_state_input)        # [q_d, v_d] (14)
    builder.Connect(source.a_output, ctrl.desired_acceleration_input)   # a_d (7)
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.controllers import InverseDynamicsController
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import Saturation

from tabletennis.config import require_nonnegative
from tabletennis.errors import ConfigError
from tabletennis.world.models import add_arm_only


@dataclass(frozen=True)
class ControllerConfig:
    """Gains of the inverse-dynamics controller (per joint; a_cmd = a_d + kp e + kd e_dot + ki int e).

    kp 400 / kd 40 (critically damped at 20 rad/s) tracked strokes in drake-notes.md's prototype.
    """

    kp: tuple[float, ...] = (400.0,) * 7
    kd: tuple[float, ...] = (40.0,) * 7
    ki: tuple[float, ...] = (0.0,) * 7
    clamp_to_effort_limits: bool = True

    def __post_init__(self) -> None:
        for name in ("kp", "kd", "ki"):
            gains = getattr(self, name)
            if len(gains) != 7:
                raise ConfigError(f"ControllerConfig.{name} needs 7 gains, got {len(gains)}")
            for i, g in enumerate(gains):
                require_nonnegative("ControllerConfig", **{f"{name}[{i}]": g})


@dataclass
class ArmController:
    """Handles of the controller blocks added to a builder."""

    controller: InverseDynamicsController
    control_plant: MultibodyPlant
    saturation: Saturation | None
    effort_limits: np.ndarray = field(repr=False)

    @property
    def desired_state_input(self):
        return self.controller.get_input_port_desired_state()

    @property
    def desired_acceleration_input(self):
        return self.controller.get_input_port_desired_acceleration()

    @property
    def torque_output(self):
        return (self.saturation.get_output_port() if self.saturation is not None
                else self.controller.get_output_port_control())


def make_control_plant(world) -> MultibodyPlant:
    """The arm-only plant (WAM + racket, base welded as in the world), finalized."""
    plant = MultibodyPlant(time_step=0.0)
    plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, -world.config.ball.gravity])
    add_arm_only(plant, world.config.scene)
    plant.Finalize()
    return plant


def add_arm_controller(builder: DiagramBuilder, world, config: ControllerConfig | None = None
                       ) -> ArmController:
    """Adds an inverse-dynamics controller wired to the world's arm state and torque ports."""
    config = config or ControllerConfig()
    control_plant = make_control_plant(world)
    controller = builder.AddSystem(InverseDynamicsController(
        control_plant, kp=np.array(config.kp), ki=np.array(config.ki), kd=np.array(config.kd),
        has_reference_acceleration=True))
    controller.set_name("arm_inverse_dynamics")
    builder.Connect(world.arm_state_output, controller.get_input_port_estimated_state())
    limits = np.array([world.plant.get_joint_actuator(a).effort_limit()
                       for a in world.plant.GetJointActuatorIndices(world.handles.wam)])
    saturation = None
    if config.clamp_to_effort_limits:
        saturation = builder.AddSystem(Saturation(-limits, limits))
        saturation.set_name("arm_torque_limits")
        builder.Connect(controller.get_output_port_control(), saturation.get_input_port())
        builder.Connect(saturation.get_output_port(), world.arm_actuation_input)
    else:
        builder.Connect(controller.get_output_port_control(), world.arm_actuation_input)
    return ArmController(controller, control_plant, saturation, limits)
