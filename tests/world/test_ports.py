"""One world, one switch: the same ports in both modes, and the ball-state readout is the true state."""

from __future__ import annotations

import numpy as np
import pytest

from tabletennis.ball.model import BallState
from tabletennis.config import from_dict
from tabletennis.errors import ConfigError
from tabletennis.world.config import EventConfig, ImpactMode, WorldConfig

from .conftest import free_arm_world


def _read_ball_port(world) -> np.ndarray:
    port = world.ball_state_output
    return port.Eval(port.get_system().GetMyContextFromRoot(world.simulator.get_context()))


@pytest.mark.parametrize("mode", list(ImpactMode))
def test_both_modes_expose_the_same_ports_and_a_true_ball_state(mode):
    world = free_arm_world(WorldConfig(mode=mode))
    assert world.arm_actuation_input.size() == 7
    assert world.arm_state_output.size() == 14
    assert world.ball_state_output.size() == 9
    world.schedule_launch(BallState.make(0.0, [0.0, -3.5, 0.3], [0.3, 5.0, 2.0], [0, 0, 10.0]))
    for t in (0.1, 0.2, 0.3):
        world.advance_to(t)
        exact = world.ball_state_at_now()
        port = _read_ball_port(world)
        np.testing.assert_allclose(port[0:3], exact.p, atol=1e-12)
        np.testing.assert_allclose(port[3:6], exact.v, atol=2e-4)   # held drag: h/2 |a - a_held|
        np.testing.assert_allclose(port[6:9], exact.w, atol=1e-12)


def test_parked_ball_reads_at_rest():
    world = free_arm_world(WorldConfig())
    world.advance_to(0.1)
    port = _read_ball_port(world)
    np.testing.assert_allclose(port[3:6], 0.0, atol=1e-12)


def test_bad_world_configs_name_the_value():
    with pytest.raises(ConfigError, match="time_step"):
        EventConfig(time_step=0.02)
    with pytest.raises(ConfigError, match="mode"):
        from_dict(WorldConfig, {"mode": "rigid"})
    with pytest.raises(ConfigError, match="discrete_contact_approximation"):
        EventConfig(discrete_contact_approximation="tamsi")
    with pytest.raises(ConfigError, match="drag_hold_steps"):
        EventConfig(drag_hold_steps=0)


def test_world_config_loads_from_yaml(tmp_path):
    from tabletennis.config import load_yaml, to_dict
    path = tmp_path / "world.yaml"
    path.write_text("mode: compliant\n"
                    "scene: {table_gap: 0.5}\n"
                    "ball: {magnus: true}\n"
                    "impacts: {law: rigid_sphere, table: {normal_restitution: 0.9,"
                    " tangential_factor: 0.7, friction: 0.2}}\n"
                    "event: {time_step: 0.001}\n")
    cfg = load_yaml(WorldConfig, path)
    assert cfg.mode is ImpactMode.COMPLIANT and cfg.scene.y_robot_end == -0.5
    assert cfg.ball.magnus and cfg.impacts.table.normal_restitution == 0.9
    assert from_dict(WorldConfig, to_dict(cfg)) == cfg
    path.write_text("scene: {table_gap: -1}\n")
    with pytest.raises(ConfigError, match="table_gap"):
        load_yaml(WorldConfig, path)
