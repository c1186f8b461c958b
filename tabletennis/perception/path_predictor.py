"""BallPathPredictor: the ball's whole predicted flight, for a player that chooses where to meet it.

The thesis's player meets the ball on a fixed virtual hitting plane (HittingPlanePredictor); a player
that chooses its hitting point along the ball's path (Koç, Maeda and Peters, "Online optimal trajectory
generation for robot table tennis", RAS 2018) needs the path itself. From the filter's estimate (or the
true state) this system rolls the same spin-free model as the hitting-plane predictor (predictor.py's
`prediction_model`: the scenario's ball model, planar surfaces, a coarse step) forward through the
table bounce until the ball is past the robot (y > `y_beyond`), hits the net or the floor, or the
horizon ends, and outputs it as a `PredictedPath` (its FlightPath knots, ball/path.py). The output is
computed when read and cached by Drake until its inputs change (once per camera frame).

Input ports (the BallEstimator's outputs):
    x_hat (6), has_track (1), t_estimate (1), track_id (1)
Output port:
    path (abstract): a PredictedPath, or None without a track or for a ball moving away
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem

from tabletennis.ball.model import BallModel, BallState, PlaneCrossing
from tabletennis.ball.path import FlightPath
from tabletennis.perception.config import PredictorConfig
from tabletennis.perception.predictor import prediction_model


@dataclass(frozen=True)
class PredictedPath:
    """One prediction of the ball's flight. path: its knots from t_estimate; t_bounce, p_WBounce:
    its (last) bounce on the robot's half before the end of the path (NaN if none); track_id: the
    filter's track it belongs to; ends: what ended it ("beyond", "net", "floor", or None at the
    horizon)."""

    track_id: int
    t_estimate: float
    path: FlightPath
    t_bounce: float
    p_WBounce: np.ndarray
    ends: str | None

    def __deepcopy__(self, memo) -> "PredictedPath":
        return self   # immutable by convention


def predict_path(model: BallModel, state: BallState, config: PredictorConfig, *,
                 y_beyond: float, track_id: int = 0) -> PredictedPath | None:
    """The flight of `state` (module docstring), or None for a ball not moving towards the robot."""
    if state.v[1] < config.min_approach_speed or state.p[1] > y_beyond:
        return None
    res = model.simulate(state, state.t + config.horizon,
                         planes=(PlaneCrossing("beyond", 1, y_beyond),),
                         stop_on=("beyond", "net", "floor"), record=True)
    if res.path is None:
        return None
    scene = model.scene
    bounces = [i for i in res.impacts if i.surface == "table" and scene.on_robot_half(i.p)]
    t_b = bounces[-1].t if bounces else float("nan")
    p_b = bounces[-1].p.copy() if bounces else np.full(3, np.nan)
    return PredictedPath(int(track_id), float(state.t), res.path, t_b, p_b, res.stopped_by)


class BallPathPredictor(LeafSystem):
    """The predicted flight of the ball as an abstract output (module docstring)."""

    def __init__(self, config: PredictorConfig, *, model: BallModel, y_beyond: float = 0.3):
        super().__init__()
        self.config = config
        self.model = prediction_model(model, config.max_step)
        self.y_beyond = float(y_beyond)
        self._x_hat = self.DeclareVectorInputPort("x_hat", 6)
        self._has_track = self.DeclareVectorInputPort("has_track", 1)
        self._t_estimate = self.DeclareVectorInputPort("t_estimate", 1)
        self._track_id = self.DeclareVectorInputPort("track_id", 1)
        self.path_output = self.DeclareAbstractOutputPort(
            "path", lambda: AbstractValue.Make(None), self._calc,
            prerequisites_of_calc={self.all_input_ports_ticket()})

    def _calc(self, context, output) -> None:
        if self._has_track.Eval(context)[0] < 0.5:
            output.set_value(None)
            return
        x = np.asarray(self._x_hat.Eval(context), dtype=float)
        t = float(self._t_estimate.Eval(context)[0])
        output.set_value(predict_path(self.model, BallState.make(t, x[:3], x[3:]), self.config,
                                      y_beyond=self.y_beyond,
                                      track_id=int(self._track_id.Eval(context)[0])))
