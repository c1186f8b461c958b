"""HittingPlanePredictor: when and where the ball will cross the robot's virtual hitting plane.

The thesis (section 2.3.1) starts the stroke from the predicted time t_hp to the ball's intersection
with a fixed virtual hitting plane in front of the robot, and the intersection x_hp. Here the plane
is y = HittingPlaneConfig.y (frames.py). From the filter's estimate the predictor rolls the
reference ball model forward (spin-free: tabletennis.ball's RK4 flight and table impact law, with
the coarse step PredictorConfig.max_step and its own event location, `PredictionModel`) through the
table bounce until the ball's centre crosses the plane, and reports (pure function `predict_hit`):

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

import dataclasses
import enum
import math
from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import BasicVector, Context, DiscreteValues, LeafSystem

from tabletennis.ball.flight import hermite, rk4_step
from tabletennis.ball.impact import surface_impact
from tabletennis.ball.model import BallState
from tabletennis.ball.params import BallParams, ImpactConfig
from tabletennis.config import from_dict
from tabletennis.errors import ConfigError
from tabletennis.frames import HittingPlaneConfig, SceneConfig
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


class PredictionModel:
    """The predictor's rollout: the spin-free reference flight and table bounce, coarse and fast.

    A BallModel.simulate rollout to the plane costs about 1.5 ms even at a 40 ms step, most of it in
    the 40-step bisections that locate the bounce and the crossing. This rollout flies the same
    model (`rk4_step` of tabletennis.ball.flight, the table's impact law `surface_impact` of
    tabletennis.ball.impact) with steps of `max_step`, and locates each event inside a step as the
    root of the step's cubic Hermite interpolant by a few safeguarded Newton iterations, then flies
    RK4 exactly to it. Events: the table's top face (contact height table_top_z + radius, the
    contact point over the table), the net (the ball's centre passing the net's plane lower than its
    top plus a radius, within its length plus a radius), the floor, and the plane. Not modelled:
    the table's edges and side faces (a ball hitting them is out of play anyway). The tests hold it
    to BallModel at a 1 ms step within 1 mm and 0.1 ms at the default 50 ms step.
    """

    def __init__(self, ball: BallParams | None = None, impacts: ImpactConfig | None = None,
                 scene: SceneConfig | None = None, max_step: float = 0.05):
        if not (math.isfinite(max_step) and max_step > 0):
            raise ConfigError(f"PredictionModel.max_step must be positive, got {max_step!r}")
        self.ball = dataclasses.replace(ball or BallParams(), magnus=False)
        self.impacts = impacts or ImpactConfig()
        self.scene = scene = scene or SceneConfig()
        self.max_step = float(max_step)
        r = self.ball.radius
        self.z_table = scene.table_top_z + r
        self.z_floor = scene.floor_z + r
        self.z_net = scene.net_top_z + r
        self.x_net = scene.net_half_length + r

    def _over_table(self, p) -> bool:
        s = self.scene
        return abs(p[0]) <= 0.5 * s.table_width and s.y_opponent_end <= p[1] <= s.y_robot_end

    def _bounce(self, v: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return surface_impact(v, w, _Z_W, self.impacts.table, self.impacts.law, self.ball)

    def rollout(self, state: BallState, y_plane: float, horizon: float) -> tuple[
            str, BallState | None, BallState | None]:
        """Flies `state` until its centre crosses y = y_plane: (event, crossing state, last table
        bounce (the state just before it) or None); event is "plane", "net", "floor" or "horizon".
        """
        t, p, v, w = state.t, state.p.astype(float), state.v.astype(float), state.w.astype(float)
        t_end = t + horizon
        bounce = None
        # A ball at or just under the contact height, moving down over the table: bounce now.
        if p[2] <= self.z_table and p[2] > self.z_table - 0.02 and v[2] < 0 and self._over_table(p):
            bounce = BallState(t, p.copy(), v.copy(), w.copy())
            v, w = self._bounce(v, w)
        while t < t_end:
            h = min(self.max_step, t_end - t)
            p1, v1 = rk4_step(p, v, w, h, self.ball)
            events = []
            s = _first_root(p, v, p1, v1, h, 2, self.z_table, falling=True)
            if s is not None:
                ps = hermite(p, v, p1, v1, h, s)
                if self._over_table(ps):
                    events.append((s, "table"))
            s = _first_root(p, v, p1, v1, h, 1, self.scene.y_net, falling=False)
            if s is not None:
                ps = hermite(p, v, p1, v1, h, s)
                if ps[2] < self.z_net and abs(ps[0]) <= self.x_net and ps[2] > self.z_floor:
                    events.append((s, "net"))
            s = _first_root(p, v, p1, v1, h, 2, self.z_floor, falling=True)
            if s is not None:
                events.append((s, "floor"))
            s = _first_root(p, v, p1, v1, h, 1, y_plane, falling=False)
            if s is not None:
                events.append((s, "plane"))
            if not events:
                t, p, v = t + h, p1, v1
                continue
            s, kind = min(events)
            th = s * h
            ph, vh = rk4_step(p, v, w, th, self.ball) if th > 0 else (p, v)
            if kind == "plane":
                return "plane", BallState(t + th, ph, vh, w.copy()), bounce
            if kind != "table":
                return kind, None, bounce
            bounce = BallState(t + th, ph.copy(), vh.copy(), w.copy())
            v_after, w = self._bounce(vh, w)
            t, p, v = t + th, ph, v_after
        return "horizon", None, bounce


_Z_W = np.array([0.0, 0.0, 1.0])


def _first_root(p0, v0, p1, v1, h, axis, value, *, falling):
    """Fraction s in (0, 1] where the step's Hermite cubic of coordinate `axis` reaches `value`,
    moving down (falling) or up (not falling) through it; None if it does not within the step."""
    a0 = float(p0[axis]) - value
    a1 = float(p1[axis]) - value
    if falling:
        if not (a0 > 0.0 >= a1):
            return None
    elif not (a0 < 0.0 <= a1):
        return None
    # Hermite: f(s) = a0 + c1 s + c2 s^2 + c3 s^3.
    d0, d1 = h * float(v0[axis]), h * float(v1[axis])
    c1 = d0
    c2 = -3.0 * a0 - 2.0 * d0 + 3.0 * a1 - d1
    c3 = 2.0 * a0 + d0 - 2.0 * a1 + d1
    lo, hi = 0.0, 1.0
    s = a0 / (a0 - a1)                       # the chord's root
    for _ in range(30):
        f = a0 + s * (c1 + s * (c2 + s * c3))
        if abs(f) < 1e-12:
            break
        if (f > 0.0) == (a0 > 0.0):
            lo = s
        else:
            hi = s
        df = c1 + s * (2.0 * c2 + 3.0 * s * c3)
        s_new = s - f / df if df != 0.0 else 0.5 * (lo + hi)
        if not (lo < s_new < hi):
            s_new = 0.5 * (lo + hi)
        if abs(s_new - s) < 1e-13:
            s = s_new
            break
        s = s_new
    return s


def prediction_model(ball: BallParams | None = None, impacts: ImpactConfig | None = None,
                     scene: SceneConfig | None = None, max_step: float = 0.05) -> PredictionModel:
    """The predictor's model: the world's constants without spin, a coarse RK4 step."""
    return PredictionModel(ball, impacts, scene, max_step)


def predict_hit(model: PredictionModel, state: BallState, plane: HittingPlaneConfig,
                config: PredictorConfig | None = None) -> HitPrediction:
    """Rolls `state` forward with `model` to the plane y = plane.y (module docstring). Pure."""
    config = config or PredictorConfig()
    y = plane.y
    if state.p[1] > y:
        return _refused(PredictionStatus.ALREADY_PAST)
    if state.v[1] < config.min_approach_speed:
        return _refused(PredictionStatus.NOT_APPROACHING)
    event, crossing, bounce = model.rollout(state, y, config.horizon)
    if event != "plane":
        return _refused(PredictionStatus.NEVER_REACHES)
    scene = model.scene
    if bounce is not None and scene.on_robot_half(bounce.p):
        p_b, t_b = bounce.p.copy(), bounce.t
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

    def __init__(self, config: PredictorConfig | dict | None = None, *,
                 plane: HittingPlaneConfig | None = None, ball: BallParams | None = None,
                 impacts: ImpactConfig | None = None, scene: SceneConfig | None = None,
                 offset: float = 0.0):
        super().__init__()
        self.config = config = config if isinstance(config, PredictorConfig) else from_dict(
            PredictorConfig, config)
        self.plane = plane or HittingPlaneConfig()
        self.model = prediction_model(ball, impacts, scene, config.max_step)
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
