"""Shared builders for world tests: a world whose arm is free (zero torque) or held by the controller."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.systems.primitives import ConstantVectorSource

from tabletennis.control.controller import add_arm_controller
from tabletennis.world.config import WorldConfig
from tabletennis.world.world import World

# A ready posture with the racket about 0.3 m above the table, over the robot's half.
Q_READY = np.array([0.0, 0.5, 0.0, 1.5, -1.75, 0.0, 0.0])


def free_arm_world(config: WorldConfig, q0=Q_READY, v0=None) -> World:
    """World whose arm gets zero torque: it moves under gravity from (q0, v0)."""
    world = World(config)
    zero = world.builder.AddSystem(ConstantVectorSource(np.zeros(7)))
    world.builder.Connect(zero.get_output_port(), world.arm_actuation_input)
    world.finalize()
    world.set_arm_state(q0, v0)
    return world


def held_arm_world(config: WorldConfig, q=Q_READY) -> World:
    """World whose arm the inverse-dynamics controller holds at posture q."""
    world = World(config)
    ctrl = add_arm_controller(world.builder, world)
    desired = world.builder.AddSystem(ConstantVectorSource(np.concatenate([q, np.zeros(7)])))
    accel = world.builder.AddSystem(ConstantVectorSource(np.zeros(7)))
    world.builder.Connect(desired.get_output_port(), ctrl.desired_state_input)
    world.builder.Connect(accel.get_output_port(), ctrl.desired_acceleration_input)
    world.finalize()
    world.set_arm_state(q)
    return world


@pytest.fixture
def rng():
    return np.random.default_rng(20261213)
