"""`add_perception`: adds the camera, the filter and the predictor to a world's builder, wired.

    world = World(WorldConfig())
    perception = add_perception(world.builder, world, PerceptionConfig())
    # ... the stage machine reads perception.predictor's valid / t_hit / p_WHit / v_WHit ...
    world.finalize()

    world.ball_state_output -> VisionSystem -> BallEstimator -> HittingPlanePredictor   (noisy)
    world.ball_state_output -> TrueBallState -------------> HittingPlanePredictor      (true)

Each block runs at the camera rate, the filter `estimator.delay` after the frame and the predictor
`predictor.delay` after the filter (config.py). The filter and the predictor fly the world's ball
model (`world.ball_model`); the camera stamps its captures by the world's ball readout step
(`world.ball_readout_step`: a discrete plant's readout holds the next step's state, vision.py).
"""

from __future__ import annotations

from dataclasses import dataclass

from pydrake.systems.framework import DiagramBuilder

from tabletennis.frames import HittingPlaneConfig
from tabletennis.perception.config import PerceptionConfig, PerceptionSource
from tabletennis.perception.estimator import BallEstimator
from tabletennis.perception.predictor import HittingPlanePredictor
from tabletennis.perception.true_state import TrueBallState
from tabletennis.perception.vision import VisionSystem


@dataclass
class Perception:
    """The blocks `add_perception` added (their ports are the chain's interface); vision and
    estimator are None with the true state (true_state None with the camera)."""

    predictor: HittingPlanePredictor
    vision: VisionSystem | None = None
    estimator: BallEstimator | None = None
    true_state: TrueBallState | None = None


def add_perception(builder: DiagramBuilder, world, config: PerceptionConfig, *,
                   plane: HittingPlaneConfig) -> Perception:
    """Adds and connects the chain to `world` (a tabletennis.world.World, not yet finalized);
    config.source chooses the camera and filter or the true state."""
    if config.source is PerceptionSource.TRUE:
        true_state = builder.AddSystem(TrueBallState(config.vision, config.estimator,
                                                     source_step=world.ball_readout_step))
        true_state.set_name("true_ball_state")
        predictor = builder.AddSystem(HittingPlanePredictor(
            config.predictor, model=world.ball_model, plane=plane,
            offset=config.vision.offset + config.estimator.delay))
        predictor.set_name("hitting_plane_predictor")
        builder.Connect(world.ball_state_output, true_state.GetInputPort("ball_state"))
        for name in ("x_hat", "has_track", "t_estimate", "track_id"):
            builder.Connect(true_state.GetOutputPort(name), predictor.GetInputPort(name))
        return Perception(predictor, true_state=true_state)
    vision = builder.AddSystem(VisionSystem(config.vision, source_step=world.ball_readout_step))
    vision.set_name("vision")
    t0 = config.vision.offset
    estimator = builder.AddSystem(BallEstimator(config.estimator, model=world.ball_model,
                                                offset=t0))
    estimator.set_name("ball_estimator")
    predictor = builder.AddSystem(HittingPlanePredictor(
        config.predictor, model=world.ball_model, plane=plane,
        offset=t0 + config.estimator.delay))
    predictor.set_name("hitting_plane_predictor")
    builder.Connect(world.ball_state_output, vision.GetInputPort("ball_state"))
    for name in ("p_WBall_measured", "t_measured", "measurement_valid"):
        builder.Connect(vision.GetOutputPort(name), estimator.GetInputPort(name))
    for name in ("x_hat", "has_track", "t_estimate", "track_id"):
        builder.Connect(estimator.GetOutputPort(name), predictor.GetInputPort(name))
    return Perception(predictor, vision=vision, estimator=estimator)
