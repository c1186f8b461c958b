"""`add_perception`: adds the camera, the filter and the predictor to a world's builder, wired.

    world = World(WorldConfig())
    perception = add_perception(world.builder, world, PerceptionConfig())
    # ... the stage machine reads perception.predictor's valid / t_hit / p_WHit / v_WHit ...
    world.finalize()

    world.ball_state_output -> VisionSystem -> BallEstimator -> HittingPlanePredictor   (noisy)
    world.ball_state_output -> TrueBallState -------------> HittingPlanePredictor      (true)
                                               (either) -> BallPathPredictor (path=True)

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
from tabletennis.perception.path_predictor import BallPathPredictor
from tabletennis.perception.predictor import HittingPlanePredictor
from tabletennis.perception.true_state import TrueBallState
from tabletennis.perception.vision import VisionSystem


@dataclass
class Perception:
    """The blocks `add_perception` added (their ports are the chain's interface): `estimate` is the
    block whose x_hat / has_track / t_estimate / track_id outputs the predictors read (the estimator,
    or the true state); vision and estimator are None with the true state; predictor None without a
    hitting plane, path None unless asked for."""

    estimate: object
    predictor: HittingPlanePredictor | None = None
    path: BallPathPredictor | None = None
    vision: VisionSystem | None = None
    estimator: BallEstimator | None = None
    true_state: TrueBallState | None = None


_ESTIMATE_PORTS = ("x_hat", "has_track", "t_estimate", "track_id")


def add_perception(builder: DiagramBuilder, world, config: PerceptionConfig, *,
                   plane: HittingPlaneConfig | None, path: bool = False) -> Perception:
    """Adds and connects the chain to `world` (a tabletennis.world.World, not yet finalized);
    config.source chooses the camera and filter or the true state. plane: the hitting plane of a
    HittingPlanePredictor (None: none); path: also a BallPathPredictor (the whole predicted flight)."""
    if config.source is PerceptionSource.TRUE:
        true_state = builder.AddSystem(TrueBallState(config.vision, config.estimator,
                                                     source_step=world.ball_readout_step))
        true_state.set_name("true_ball_state")
        builder.Connect(world.ball_state_output, true_state.GetInputPort("ball_state"))
        chain = Perception(true_state, true_state=true_state)
    else:
        chain = _add_camera_and_filter(builder, world, config)
    if plane is not None:
        predictor = builder.AddSystem(HittingPlanePredictor(
            config.predictor, model=world.ball_model, plane=plane,
            offset=config.vision.offset + config.estimator.delay))
        predictor.set_name("hitting_plane_predictor")
        for name in _ESTIMATE_PORTS:
            builder.Connect(chain.estimate.GetOutputPort(name), predictor.GetInputPort(name))
        chain.predictor = predictor
    if path:
        path_predictor = builder.AddSystem(BallPathPredictor(config.predictor,
                                                             model=world.ball_model))
        path_predictor.set_name("ball_path_predictor")
        for name in _ESTIMATE_PORTS:
            builder.Connect(chain.estimate.GetOutputPort(name), path_predictor.GetInputPort(name))
        chain.path = path_predictor
    return chain


def _add_camera_and_filter(builder: DiagramBuilder, world, config: PerceptionConfig) -> Perception:
    vision = builder.AddSystem(VisionSystem(config.vision, source_step=world.ball_readout_step))
    vision.set_name("vision")
    t0 = config.vision.offset
    estimator = builder.AddSystem(BallEstimator(config.estimator, model=world.ball_model,
                                                offset=t0))
    estimator.set_name("ball_estimator")
    builder.Connect(world.ball_state_output, vision.GetInputPort("ball_state"))
    for name in ("p_WBall_measured", "t_measured", "measurement_valid"):
        builder.Connect(vision.GetOutputPort(name), estimator.GetInputPort(name))
    return Perception(estimator, vision=vision, estimator=estimator)
