"""`add_momp_player`: the learned player of thesis Chapter 3 (the Mixture of Motor Primitives) wired
into a world.

    world.ball_state_output -> perception (camera + EKF, or the true state) -> BallPathPredictor
                            (or HittingPlanePredictor: scenario.momp.hitting_point, CRKR)
                            -> MompStageMachine (the meta-parameters: planning/momp_meta.py)
    MompStageMachine.augmented_state -> MixtureGating -> mixture_weights -> DmpSource, MompStageMachine
    MompStageMachine.dmp_* (goal, duration, start, reset, start posture) -> DmpSource (the library's
                            primitives, combined for the stroke's weights)
    DmpSource.desired_*, MompStageMachine.desired_* -> ReferenceSwitch (MompStageMachine.use_dmp:
                            the source's while the stroke runs) -> inverse-dynamics controller
                            -> world.arm_actuation_input
    world.arm_state_output  -> MompStageMachine.arm_state, controller.estimated_state

The movement library and the learned state (gating posterior, CrKR trials) come from
`scenario.momp` (files), or are handed in. The handles carry the learned state each episode starts
from: `configure_episode` (called by the evaluation before every episode) writes it, and the
exploration seed, into the systems' parameters; the learner replaces `learned` between trials.
Nothing here decides anything.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from pydrake.systems.framework import DiagramBuilder

from tabletennis.control.controller import ArmController, add_arm_controller
from tabletennis.control.switch import ReferenceSwitch
from tabletennis.errors import ConfigError
from tabletennis.perception.pipeline import Perception, add_perception
from tabletennis.planning.momp import MompStageMachine
from tabletennis.planning.planner import HitPlanner
from tabletennis.players.biomimetic import PREDICTION_PORTS
from tabletennis.primitives.demonstrations import load_movement_library
from tabletennis.primitives.dmp_source import DmpSource
from tabletennis.primitives.gating_system import MixtureGating
from tabletennis.primitives.learned_state import (LearnedState, initial_learned_state,
                                                  load_learned_state)
from tabletennis.primitives.momp import MovementLibrary
from tabletennis.primitives.momp_config import MetaParameters
from tabletennis.players.strategy import scenario_strategy
from tabletennis.scenario import Scenario

#: The stage machine's outputs that drive the DmpSource, by the source's input names.
DMP_PORTS = {"dmp_goal_position": "goal_position", "dmp_goal_velocity": "goal_velocity",
             "dmp_duration": "duration", "dmp_start": "start", "dmp_reset": "reset",
             "dmp_start_position": "start_position"}


@dataclass
class MompPlayer:
    """The blocks of one learned player, the library it mixes and the learned state its next
    episode starts from (`only`: one primitive plays alone, None: the mixture)."""

    perception: Perception
    planner: HitPlanner
    stage_machine: MompStageMachine
    controller: ArmController
    gating: MixtureGating
    source: DmpSource
    switch: ReferenceSwitch
    library: MovementLibrary
    learned: LearnedState
    only: int | None = None

    @property
    def waiting_posture(self):
        return self.stage_machine.rest

    def configure_episode(self, root_context, seed: int) -> None:
        """Writes the learned state, `only` and the exploration seed into the systems' parameters
        (before the episode's initialization)."""
        gc = self.gating.GetMyMutableContextFromRoot(root_context)
        self.gating.set_gating_state(gc, self.learned.gating)
        self.gating.set_only(gc, self.only)
        sc = self.stage_machine.GetMyMutableContextFromRoot(root_context)
        self.stage_machine.set_crkr(sc, self.learned.crkr)
        self.stage_machine.set_exploration_seed(sc, int(seed) % 2**53)


def momp_library(scenario: Scenario) -> MovementLibrary:
    """The movement library of `scenario.momp.library` (ConfigError if none is set)."""
    if scenario.momp.library is None:
        raise ConfigError("the momp player needs a movement library: set scenario.momp.library "
                          "(tabletennis evaluate --library FILE)")
    return MovementLibrary.from_entries(load_movement_library(scenario.momp.library))


def momp_learned_state(scenario: Scenario, library: MovementLibrary) -> LearnedState:
    """The learned state of `scenario.momp.state`, or the prior (with CrKR fitted to the
    demonstrations when the meta-parameters are CRKR)."""
    cfg = scenario.momp
    crkr = cfg.crkr if cfg.meta_parameters is MetaParameters.CRKR else None
    if cfg.state is not None:
        state = load_learned_state(cfg.state, library, cfg.crkr)
        if crkr is not None and state.crkr is None:
            fresh = initial_learned_state(library, cfg.gating, crkr, cfg.crkr_output_scale)
            state = LearnedState(state.gating, fresh.crkr, state.trials)
        return state
    return initial_learned_state(library, cfg.gating, crkr, cfg.crkr_output_scale)


def add_momp_player(builder: DiagramBuilder, world, scenario: Scenario, *, strategy=None,
                    rest=None, library: MovementLibrary | None = None,
                    learned: LearnedState | None = None) -> MompPlayer:
    """Adds the learned player's blocks to `builder` (the world's, not yet finalized) and connects
    them (module docstring). rest: the waiting posture; None: the scenario's
    (StageMachineConfig.waiting), where the analytical players wait and so where their strokes,
    the demonstrations, start."""
    cfg = scenario.momp
    library = library if library is not None else momp_library(scenario)
    learned = learned if learned is not None else momp_learned_state(scenario, library)
    if strategy is None:
        strategy = scenario_strategy(scenario)
    planner = HitPlanner(scenario.planner, model=world.ball_model, strategy=strategy)
    # The meta-parameters' search judges hits by the analytic motions to them; the mixture's
    # motion has no cruise, so the search uses quintics only (with the cruise it chose hits only
    # a cruise reaches: of the first 200 serves, 99 hit against 105 without).
    stages = replace(scenario.planner.stages, cruise_ramp=0.0)
    sm = builder.AddSystem(MompStageMachine(planner, library, stages, cfg,
                                            scenario.planner.adaptive, rest=rest))
    sm.set_name("momp_stage_machine")
    path = sm.chooser.uses_path
    perception = add_perception(builder, world, scenario.perception,
                                plane=None if path else scenario.planner.plane, path=path)
    gating = builder.AddSystem(MixtureGating(library, cfg.gating, learned.gating))
    gating.set_name("mixture_gating")
    source = builder.AddSystem(DmpSource(list(library.primitives), time_step=cfg.dmp_time_step,
                                         combine=True))
    source.set_name("dmp_source")
    controller = add_arm_controller(builder, world, scenario.controller)
    if path:
        builder.Connect(perception.path.path_output, sm.path_input)
    else:
        for name in PREDICTION_PORTS:
            builder.Connect(perception.predictor.GetOutputPort(name), sm.GetInputPort(name))
    builder.Connect(world.arm_state_output, sm.arm_state_input)
    builder.Connect(sm.GetOutputPort("augmented_state"), gating.augmented_state_input)
    builder.Connect(gating.mixture_weights_output, sm.mixture_weights_input)
    builder.Connect(gating.mixture_weights_output, source.GetInputPort("mixture_weights"))
    for out, inp in DMP_PORTS.items():
        builder.Connect(sm.GetOutputPort(out), source.GetInputPort(inp))
    switch = builder.AddSystem(ReferenceSwitch(7))
    switch.set_name("reference_switch")
    builder.Connect(sm.desired_state_output, switch.GetInputPort("a_desired_state"))
    builder.Connect(sm.desired_acceleration_output, switch.GetInputPort("a_desired_acceleration"))
    builder.Connect(source.GetOutputPort("desired_state"), switch.GetInputPort("b_desired_state"))
    builder.Connect(source.GetOutputPort("desired_acceleration"),
                    switch.GetInputPort("b_desired_acceleration"))
    builder.Connect(sm.use_dmp_output, switch.GetInputPort("use_b"))
    builder.Connect(switch.desired_state_output, controller.desired_state_input)
    builder.Connect(switch.desired_acceleration_output, controller.desired_acceleration_input)
    return MompPlayer(perception, planner, sm, controller, gating, source, switch, library,
                      learned)
