"""HittingPlanePredictor: when and where the ball will cross the robot's virtual hitting plane.

The thesis (section 2.3.1) starts the stroke from the predicted time t_hp to the ball's intersection
with a fixed virtual hitting plane in front of the robot, and the intersection x_hp. Here the plane
is y = HittingPlaneConfig.y (frames.py). From the filter's estimate the predictor rolls the
reference ball model forward (spin-free, with the coarse step PredictorConfig.max_step and planar
surfaces: `prediction_model`) through the table bounce until the ball's centre crosses the plane, and
reports (pure function `predict_hit`):

    status  0 OK               the ball crosses the plane at t_hit
            1 NO_TRACK         the filter holds no track
            2 NOT_APPROACHING  the ball does not move towards the robot (v_y below min_approach_speed)
            3 NEVER_REACHES    the rollout ends on the net or the floor, or at the horizon, first
            4 ALREADY_PAST     the ball's centre is already beyond the plane (y > plane y)

The bounce reported is the last table bounce on the robot's half before the plane. Once the ball has
bounced the rollout no longer contains it; the system then keeps the bounce it predicted earlier in
the same track (track_id), and NaN if it never saw one. Values that do not hold (t_hit, p_WHit,
v_WHit when valid is 0; p_WBounce when unknown) are NaN, so that a consumer that forgets `valid`
fails loudly.

The system runs once per camera period, PredictorConfig.delay after the filter, and holds its
outputs in discrete state until the next run.

Input ports (the BallEstimator's outputs):
    x_hat        (6)  [p_WBall, v_WBall] estimate
    has_track    (1)
    t_estimate   (1)  the time x_hat refers to [s]
    track_id     (1)
Output ports:
    valid        (1)  1.0 when the prediction holds (status 0), else 0.0
    t_hit        (1)  ABSOLUTE simulation time [s] the ball's centre crosses the plane
    p_WHit       (3)  ball position there [m]
    v_WHit       (3)  ball velocity there [m/s] (the incoming velocity i of Eq. 2.3)
    p_WBounce    (3)  the bounce point (ball centre) on the robot's half before it [m]
    status       (1)  the PredictionStatus code above
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import BasicVector, Context, DiscreteValues, LeafSystem

from tabletennis.ball.model import BallModel, BallState, Geometry, PlaneCrossing
from tabletennis.config import from_dict
from tabletennis.errors import ConfigError
from tabletennis.frames import HittingPlaneConfig
from tabletennis.perception.config import PredictorConfig


class PredictionStatus(enum.IntEnum):
    OK = 0
    NO_TRACK = 1
    NOT_APPROACHING = 2
    NEVER_REACHES = 3
    ALREADY_PAST = 4


@dataclass(frozen=True)
class HitPrediction:
    """The predicted crossing of the hitting plane (NaN where it does not hold)."""

    status: PredictionStatus
    t_hit: float
    p_WHit: np.ndarray
    v_WHit: np.ndarray
    p_WBounce: np.ndarray
    t_bounce: float

    @property
    def valid(self) -> bool:
        return self.status is PredictionStatus.OK


def _nan3() -> np.ndarray:
    return np.full(3, np.nan)


def _refused(status: PredictionStatus) -> HitPrediction:
    return HitPrediction(status, math.nan, _nan3(), _nan3(), _nan3(), math.nan)


def prediction_model(model: BallModel, max_step: float = 0.05) -> BallModel:
    """The predictor's model: the scenario's ball model without spin (the thesis's model neglects
    it), at a coarse RK4 step, with the surfaces as planes (events.Geometry.PLANES: the table's top
    face, the net's plane, the floor; a state a little inside the table, moving down over it, bounces
    at once). A BallModel.simulate rollout with the exact boxes cost about 1.5 ms at a 40 ms step,
    most of it in bisections; with planes each event is the root of a step's cubic by a few Newton
    iterations. The tests hold it to the reference model at 1 ms within 1 mm and 0.1 ms at 50 ms."""
    return model.variant(max_step=max_step, geometry=Geometry.PLANES, magnus=False)


def predict_hit(model: BallModel, state: BallState, plane: HittingPlaneConfig,
                config: PredictorConfig) -> HitPrediction:
    """Rolls `state` forward with `model` (`prediction_model`) to the plane y = plane.y (module
    docstring). Pure."""
    y = plane.y
    if state.p[1] > y:
        return _refused(PredictionStatus.ALREADY_PAST)
    if state.v[1] < config.min_approach_speed:
        return _refused(PredictionStatus.NOT_APPROACHING)
    res = model.simulate(state, state.t + config.horizon, planes=(PlaneCrossing("hit", 1, y),),
                         stop_on=("hit", "net", "floor"))
    if res.stopped_by != "hit":
        return _refused(PredictionStatus.NEVER_REACHES)
    crossing = res.crossings[-1]
    bounces = [i for i in res.impacts if i.surface == "table"]
    scene = model.scene
    if bounces and scene.on_robot_half(bounces[-1].p):
        p_b, t_b = bounces[-1].p.copy(), bounces[-1].t
    else:
        p_b, t_b = _nan3(), math.nan
    return HitPrediction(PredictionStatus.OK, crossing.t, crossing.p.copy(), crossing.v.copy(),
                         p_b, t_b)


# State layout: valid, t_hit, p (3), v (3), p_bounce (3), status, t_bounce, bounce_track_id.
_VALID, _T = 0, 1
_PH, _VH, _PB = slice(2, 5), slice(5, 8), slice(8, 11)
_STATUS, _T_B, _B_ID = 11, 12, 13


class HittingPlanePredictor(LeafSystem):
    """Predicted crossing of the virtual hitting plane (see the module docstring for ports)."""

    def __init__(self, config: PredictorConfig | dict, *, model: BallModel,
                 plane: HittingPlaneConfig, offset: float = 0.0):
        super().__init__()
        self.config = config = config if isinstance(config, PredictorConfig) else from_dict(
            PredictorConfig, config)
        if not isinstance(plane, HittingPlaneConfig):
            raise ConfigError(f"HittingPlanePredictor.plane must be a HittingPlaneConfig, got "
                              f"{plane!r}")
        self.plane = plane
        self.model = prediction_model(model, config.max_step)
        x0 = np.full(14, np.nan)
        x0[_VALID] = 0.0
        x0[_STATUS] = float(PredictionStatus.NO_TRACK)
        x0[_B_ID] = -1.0
        self._state = self.DeclareDiscreteState(x0)
        self._x_hat = self.DeclareVectorInputPort("x_hat", 6)
        self._has_track = self.DeclareVectorInputPort("has_track", 1)
        self._t_estimate = self.DeclareVectorInputPort("t_estimate", 1)
        self._track_id = self.DeclareVectorInputPort("track_id", 1)
        self.DeclarePeriodicDiscreteUpdateEvent(period_sec=config.period,
                                                offset_sec=offset + config.delay,
                                                update=self._update)
        # The same update on demand (CalcForcedDiscreteVariableUpdate): tests and benchmarks.
        self.DeclareForcedDiscreteUpdateEvent(self._update)
        only = {self.xd_ticket()}
        for name, sl in (("valid", slice(_VALID, _VALID + 1)), ("t_hit", slice(_T, _T + 1)),
                         ("p_WHit", _PH), ("v_WHit", _VH), ("p_WBounce", _PB),
                         ("status", slice(_STATUS, _STATUS + 1))):
            self.DeclareVectorOutputPort(name, sl.stop - sl.start, self._make_calc(sl),
                                         prerequisites_of_calc=only)

    def _make_calc(self, sl: slice):
        def calc(context: Context, out: BasicVector) -> None:
            out.SetFromVector(context.get_discrete_state(self._state).get_value()[sl])
        return calc

    def _update(self, context: Context, discrete_state: DiscreteValues) -> None:
        old = context.get_discrete_state(self._state).get_value()
        s = old.copy()
        track = float(self._track_id.Eval(context)[0])
        if self._has_track.Eval(context)[0] < 0.5:
            pred = _refused(PredictionStatus.NO_TRACK)
        else:
            x = np.asarray(self._x_hat.Eval(context), dtype=float)
            t = float(self._t_estimate.Eval(context)[0])
            pred = predict_hit(self.model, BallState.make(t, x[:3], x[3:]), self.plane,
                               self.config)
        s[_VALID] = 1.0 if pred.valid else 0.0
        s[_T] = pred.t_hit
        s[_PH] = pred.p_WHit
        s[_VH] = pred.v_WHit
        s[_STATUS] = float(pred.status)
        if np.all(np.isfinite(pred.p_WBounce)):
            s[_PB], s[_T_B], s[_B_ID] = pred.p_WBounce, pred.t_bounce, track
        elif old[_B_ID] != track or pred.status is PredictionStatus.NO_TRACK:
            s[_PB], s[_T_B], s[_B_ID] = np.nan, np.nan, -1.0
        discrete_state.get_mutable_vector(self._state).set_value(s)
