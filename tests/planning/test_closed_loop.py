"""Integrated smoke run: World + inverse-dynamics controller + StageMachine, fed by the reference
model's prediction of a served ball's hitting-plane crossing (the perception systems stand aside)."""

import numpy as np
import pytest
from pydrake.systems.primitives import ConstantVectorSource

from tabletennis.ball.model import BallModel, PlaneCrossing
from tabletennis.control.controller import add_arm_controller
from tabletennis.planning.strokes import READY
from tabletennis.frames import HittingPlaneConfig
from tabletennis.planning.config import PlannerConfig
from tabletennis.planning.planner import BLADE_THICKNESS, HitPlanner
from tabletennis.planning.stage_machine import StageMachine
from tabletennis.world.config import WorldConfig
from tabletennis.world.launcher import Launcher, LauncherConfig
from tabletennis.world.world import World


def _loop(config: WorldConfig, prediction):
    world = World(config)
    b = world.builder
    ctrl = add_arm_controller(b, world)
    planner_config = PlannerConfig()
    sm = b.AddSystem(StageMachine(HitPlanner(planner_config, model=world.ball_model),
                                  planner_config.stages))
    for port, value in zip((sm.valid_input, sm.t_hit_input, sm.p_WHit_input, sm.v_WHit_input),
                           prediction):
        src = b.AddSystem(ConstantVectorSource(np.atleast_1d(np.asarray(value, dtype=float))))
        b.Connect(src.get_output_port(), port)
    b.Connect(world.arm_state_output, sm.arm_state_input)
    b.Connect(sm.desired_state_output, ctrl.desired_state_input)
    b.Connect(sm.desired_acceleration_output, ctrl.desired_acceleration_input)
    world.finalize(READY)
    return world, sm


def test_the_racket_returns_a_served_ball_to_the_target():
    config = WorldConfig()
    model = BallModel.from_world(config)
    launcher = Launcher(LauncherConfig(seed=0, target_size=(1.1, 0.3)), model=model)
    serve = launcher.serves(1)[0]
    plane = HittingPlaneConfig()
    res = model.simulate(serve.launch, serve.launch.t + 3.0,
                         planes=(PlaneCrossing("hit", 1, plane.y),), stop_on=("hit",))
    c = res.crossings[-1]
    world, sm = _loop(config, (1.0, c.t, c.p, c.v))
    assert world.blade.thickness == pytest.approx(BLADE_THICKNESS)
    world.schedule_launch(serve.launch)
    world.advance_to(c.t - 0.01)
    planned = sm.plan(sm.GetMyContextFromRoot(world.simulator.get_context())).hit
    assert planned is not None
    world.advance_to(c.t + 0.9)
    rackets = [k for k, imp in enumerate(world.impacts) if imp.surface == "racket"]
    assert len(rackets) == 1
    hit = world.impacts[rackets[0]]
    assert abs(hit.t - c.t) < 0.003                       # met where and when it was planned
    assert np.linalg.norm(hit.p - c.p) < 0.01
    after = world.impacts[rackets[0] + 1]
    assert after.surface == "table" and config.scene.on_opponent_half(after.p)
    assert np.linalg.norm(after.p[:2] - planned.target.p_WTarget[:2]) < 0.15
