"""`add_adaptive_player`: the player that chooses where and when to meet the ball along its predicted
path (planning/adaptive.py), wired into a world.

    world.ball_state_output -> perception (camera + EKF, or the true state: scenario.perception.
                               source) -> BallPathPredictor -> AdaptiveStageMachine (HitPlanner
                               inside) -> inverse-dynamics controller -> world.arm_actuation_input
    world.arm_state_output  -> AdaptiveStageMachine.arm_state, controller.estimated_state

The same blocks and ports as the biomimetic player (players/biomimetic.py) but for the predictor
(the whole path instead of one plane's crossing) and the stage machine; nothing here decides anything.
"""

from __future__ import annotations

from pydrake.systems.framework import DiagramBuilder

from tabletennis.control.controller import add_arm_controller
from tabletennis.perception.pipeline import add_perception
from tabletennis.planning.adaptive import AdaptiveStageMachine
from tabletennis.planning.planner import HitPlanner
from tabletennis.players.biomimetic import BiomimeticPlayer
from tabletennis.players.strategy import scenario_strategy
from tabletennis.scenario import Scenario


def add_adaptive_player(builder: DiagramBuilder, world, scenario: Scenario, *, strategy=None,
                        rest=None) -> BiomimeticPlayer:
    """Adds the adaptive player's blocks to `builder` (the world's, not yet finalized) and connects
    them; the handles have the biomimetic player's fields (its stage machine is adaptive)."""
    perception = add_perception(builder, world, scenario.perception, plane=None, path=True)
    if strategy is None:
        strategy = scenario_strategy(scenario)
    planner = HitPlanner(scenario.planner, model=world.ball_model, strategy=strategy)
    stage_machine = builder.AddSystem(AdaptiveStageMachine(
        planner, scenario.planner.stages, scenario.planner.adaptive, rest=rest))
    stage_machine.set_name("adaptive_stage_machine")
    controller = add_arm_controller(builder, world, scenario.controller)
    builder.Connect(perception.path.path_output, stage_machine.path_input)
    builder.Connect(world.arm_state_output, stage_machine.arm_state_input)
    builder.Connect(stage_machine.desired_state_output, controller.desired_state_input)
    builder.Connect(stage_machine.desired_acceleration_output,
                    controller.desired_acceleration_input)
    return BiomimeticPlayer(perception, planner, stage_machine, controller)
