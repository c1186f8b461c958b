"""TrueBallState: the world's true ball state on the BallEstimator's port contract (no camera, no filter).

The thesis reports its player's returns both with the vision system and "with the true ball state"
(section 2.4.1: 96 % on court). This system stands in for the camera and the filter: at every camera
frame (the same period and offset as VisionConfig, the filter's delay after it) it samples the world's
`ball_state`, stamped with the instant the world's readout shows (vision.capture_time), and holds it
until the next frame. A ball counts as tracked while it moves (faster than `min_speed`) inside the
camera's view box; each new flight (a launch after the ball was parked or laid to rest) is a new track.

Input port:
    ball_state   (9)  [p_WBall, v_WBall, w_WBall], the world's true state
Output ports (the BallEstimator's names):
    x_hat        (6)  [p_WBall, v_WBall] at t_estimate
    has_track    (1)  1.0 while the ball is in flight in view
    t_estimate   (1)  the instant x_hat shows [s]
    track_id     (1)  0 before the first flight, then 1, 2, ...
"""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.systems.framework import BasicVector, Context, DiscreteValues, LeafSystem

from tabletennis.config import require_positive
from tabletennis.perception.config import EstimatorConfig, VisionConfig
from tabletennis.perception.vision import capture_time, check_off_grid, in_view

# State layout: x (6), has_track, t_estimate, track_id.
_X, _HAS, _T, _ID = slice(0, 6), 6, 7, 8


class TrueBallState(LeafSystem):
    """The true ball state at the camera's frames (module docstring)."""

    def __init__(self, vision: VisionConfig, estimator: EstimatorConfig, *, source_step: float,
                 min_speed: float = 0.1):
        super().__init__()
        require_positive("TrueBallState", min_speed=min_speed)
        # It samples the world when the filter would run (the frame's time plus the filter's delay).
        check_off_grid(dataclasses.replace(vision, offset=vision.offset + estimator.delay),
                       source_step)
        self.vision = vision
        self.source_step = float(source_step)
        self.min_speed = float(min_speed)
        x0 = np.zeros(9)
        x0[_T] = -np.inf
        self._state = self.DeclareDiscreteState(x0)
        self._ball_state = self.DeclareVectorInputPort("ball_state", 9)
        self.DeclarePeriodicDiscreteUpdateEvent(period_sec=vision.period,
                                                offset_sec=vision.offset + estimator.delay,
                                                update=self._update)
        self.DeclareForcedDiscreteUpdateEvent(self._update)
        only = {self.xd_ticket()}
        for name, sl in (("x_hat", _X), ("has_track", slice(_HAS, _HAS + 1)),
                         ("t_estimate", slice(_T, _T + 1)), ("track_id", slice(_ID, _ID + 1))):
            self.DeclareVectorOutputPort(name, sl.stop - sl.start, self._make_calc(sl),
                                         prerequisites_of_calc=only)

    def _make_calc(self, sl: slice):
        def calc(context: Context, out: BasicVector) -> None:
            out.SetFromVector(context.get_discrete_state(self._state).get_value()[sl])
        return calc

    def _update(self, context: Context, discrete_state: DiscreteValues) -> None:
        old = context.get_discrete_state(self._state).get_value()
        s = old.copy()
        ball = np.asarray(self._ball_state.Eval(context), dtype=float)
        p, v = ball[:3], ball[3:6]
        flying = float(np.linalg.norm(v)) > self.min_speed and in_view(p, self.vision)
        if flying and old[_HAS] < 0.5:
            s[_ID] = old[_ID] + 1.0
        s[_HAS] = 1.0 if flying else 0.0
        s[_X] = ball[:6]
        s[_T] = capture_time(context.get_time(), self.source_step)
        discrete_state.get_mutable_vector(self._state).set_value(s)
