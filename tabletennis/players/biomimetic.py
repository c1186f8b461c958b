"""`add_biomimetic_player`: the thesis's biomimetic player (chapter 2) wired into a world.

    world = World(scenario.world)
    player = add_biomimetic_player(world.builder, world, scenario)
    world.finalize(player.waiting_posture)

    world.ball_state_output -> perception (camera + EKF + predictor, or the true state + predictor:
                               scenario.perception.source) -> StageMachine (HitPlanner inside)
                            -> inverse-dynamics controller -> world.arm_actuation_input
    world.arm_state_output  -> StageMachine.arm_state, controller.estimated_state

Every block is built from its part of the scenario and flies the world's ball model. The returned
handles expose the blocks' ports (the evaluation reads the stage machine's `stage`, `planned_hit` and
`refusals` outputs); nothing here decides anything.
"""

from __future__ import annotations

from dataclasses import dataclass

from pydrake.systems.framework import DiagramBuilder

from tabletennis.control.controller import ArmController, add_arm_controller
from tabletennis.perception.pipeline import Perception, add_perception
from tabletennis.planning.planner import HitPlanner
from tabletennis.planning.stage_machine import StageMachine
from tabletennis.players.strategy import scenario_strategy
from tabletennis.scenario import Scenario

#: The prediction ports the stage machine reads, by name on both sides.
PREDICTION_PORTS = ("valid", "t_hit", "p_WHit", "v_WHit")


@dataclass
class BiomimeticPlayer:
    """The blocks of one biomimetic player."""

    perception: Perception
    planner: HitPlanner
    stage_machine: StageMachine
    controller: ArmController

    @property
    def waiting_posture(self):
        """Where the arm waits for a ball (the stage machine's rest posture)."""
        return self.stage_machine.rest


def add_biomimetic_player(builder: DiagramBuilder, world, scenario: Scenario, *,
                          strategy=None, rest=None) -> BiomimeticPlayer:
    """Adds the player's blocks to `builder` (the world's, not yet finalized) and connects them.

    strategy: an object with `choose(index, attempt) -> Target` in place of the scenario's own
    (players/strategy.py: uniform, or learned with planner.strategy.kind "irl"); rest: the waiting
    posture (the stage machine config's if None).
    """
    perception = add_perception(builder, world, scenario.perception, plane=scenario.planner.plane)
    if strategy is None:
        strategy = scenario_strategy(scenario)
    planner = HitPlanner(scenario.planner, model=world.ball_model, strategy=strategy)
    stage_machine = builder.AddSystem(StageMachine(planner, scenario.planner.stages, rest=rest))
    stage_machine.set_name("stage_machine")
    controller = add_arm_controller(builder, world, scenario.controller)
    for name in PREDICTION_PORTS:
        builder.Connect(perception.predictor.GetOutputPort(name),
                        stage_machine.GetInputPort(name))
    builder.Connect(world.arm_state_output, stage_machine.arm_state_input)
    builder.Connect(stage_machine.desired_state_output, controller.desired_state_input)
    builder.Connect(stage_machine.desired_acceleration_output,
                    controller.desired_acceleration_input)
    return BiomimeticPlayer(perception, planner, stage_machine, controller)
