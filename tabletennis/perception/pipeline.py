"""`add_perception`: adds the camera, the filter and the predictor to a world's builder, wired.

    world = World(WorldConfig())
    perception = add_perception(world.builder, world, PerceptionConfig())
    # ... the stage machine reads perception.predictor's valid / t_hit / p_WHit / v_WHit ...
    world.finalize()

    world.ball_state_output -> VisionSystem -> BallEstimator -> HittingPlanePredictor

Each block runs at the camera rate, the filter `estimator.delay` after the frame and the predictor
`predictor.delay` after the filter (config.py). The camera is told the world's plant step in event
mode (the ball readout then holds the next step's state, vision.py); a compliant world is continuous.
"""

from __future__ import annotations

from dataclasses import dataclass

from pydrake.systems.framework import DiagramBuilder

from tabletennis.frames import HittingPlaneConfig
from tabletennis.perception.config import PerceptionConfig
from tabletennis.perception.estimator import BallEstimator
from tabletennis.perception.predictor import HittingPlanePredictor
from tabletennis.perception.vision import VisionSystem


@dataclass
class Perception:
    """The three blocks `add_perception` added (their ports are the chain's interface)."""

    vision: VisionSystem
    estimator: BallEstimator
    predictor: HittingPlanePredictor


def add_perception(builder: DiagramBuilder, world, config: PerceptionConfig | None = None, *,
                   plane: HittingPlaneConfig | None = None) -> Perception:
    """Adds and connects the chain to `world` (a tabletennis.world.World, not yet finalized)."""
    config = config or PerceptionConfig()
    wc = world.config
    source_step = wc.event.time_step if world.event_mode else 0.0
    vision = builder.AddSystem(VisionSystem(config.vision, source_step=source_step))
    vision.set_name("vision")
    t0 = config.vision.offset
    estimator = builder.AddSystem(BallEstimator(config.estimator, ball=wc.ball,
                                                impacts=wc.impacts, scene=wc.scene, offset=t0))
    estimator.set_name("ball_estimator")
    predictor = builder.AddSystem(HittingPlanePredictor(
        config.predictor, plane=plane, ball=wc.ball, impacts=wc.impacts, scene=wc.scene,
        offset=t0 + config.estimator.delay))
    predictor.set_name("hitting_plane_predictor")
    builder.Connect(world.ball_state_output, vision.GetInputPort("ball_state"))
    for name in ("p_WBall_measured", "t_measured", "measurement_valid"):
        builder.Connect(vision.GetOutputPort(name), estimator.GetInputPort(name))
    for name in ("x_hat", "has_track", "t_estimate", "track_id"):
        builder.Connect(estimator.GetOutputPort(name), predictor.GetInputPort(name))
    return Perception(vision, estimator, predictor)
