"""`scenario_strategy`: the strategy the scenario's players aim their returns with.

    strategy = scenario_strategy(scenario)      # UniformStrategy, or IrlStrategy for kind "irl"
    planner = HitPlanner(scenario.planner, model=world.ball_model, strategy=strategy)

planner.strategy.kind "uniform" (the default, thesis 2.3.3) is planning's `UniformStrategy`;
"irl" is `tabletennis.strategy.learned.IrlStrategy` on the reward file planner.strategy.reward, its
opponent drawn per ball index from planner.strategy.seed (the scenario's derived strategy seed), its
candidate returns flown with the world's ball, impacts and table. The choice is made here, above
both planning and the strategy package (which imports planning), so that no import cycle forms.
"""

from __future__ import annotations

from tabletennis.planning.strategy import StrategyKind, UniformStrategy
from tabletennis.scenario import Scenario
from tabletennis.strategy.ballistics import BallisticsConfig
from tabletennis.strategy.learned import IrlStrategy, IrlStrategyConfig, load_reward


def scenario_strategy(scenario: Scenario):
    """The scenario's strategy (module docstring): anything with choose(index, attempt) -> Target;
    the learned one also has opponent(index) -> (p_WOpponent, v_WOpponent). A missing or malformed
    reward file raises DataFormatError naming the file and the field."""
    cfg = scenario.planner.strategy
    world = scenario.world
    if cfg.kind is StrategyKind.UNIFORM:
        return UniformStrategy(cfg, scene=world.scene)
    ballistics = BallisticsConfig(ball=world.ball, impacts=world.impacts, scene=world.scene)
    return IrlStrategy(load_reward(cfg.reward), IrlStrategyConfig(seed=cfg.seed,
                                                                  ballistics=ballistics))
