"""BallEstimator: the thesis's extended Kalman filter of the ball (section 2.3.1) as a LeafSystem.

A thin adapter around `filterpy.kalman.ExtendedKalmanFilter` and the spin-free process model of
`ekf_model.FilterDynamics` (Eq. 2.1 + the table bounce, analytic Jacobians). Once per camera period,
`EstimatorConfig.delay` after the frame, the update reads the camera's latest frame and:

  * with a track: predicts the filter to the frame's capture time t_measured (applying a table
    bounce inside the interval, with extra velocity uncertainty); if the frame holds a measurement,
    gates it by its Mahalanobis distance d^2 = y^T S^-1 y (chi-square, 3 dof) and updates on it if it
    passes; a measurement that fails is an outlier. Several consecutive gated-out measurements that
    agree with each other (a straight-line extrapolation within init_tolerance) are a new ball (a jump):
    the track restarts from them. No accepted measurement for max_coast seconds drops the track;
  * without a track: three consecutive measurements that agree start one (`initial_state`).
The estimate refers to the time of the last frame (t_estimate), not to the update's own time: the
predictor rolls it forward from there.

State (one discrete group, at the camera rate; nothing mutable lives in `self` -- the filterpy object
is a workspace loaded from and stored back to the Context at every update):
    x (6), P (36, row-major), t_estimate, has_track, track_id, t_last_update, updates (accepted
    measurements in this track), t_frame (last frame seen), rejections (consecutive gated-out
    measurements), candidates (count, then 2 x [p (3), t]).

Input ports (the VisionSystem's outputs):
    p_WBall_measured   (3)
    t_measured         (1)
    measurement_valid  (1)
Output ports:
    x_hat       (6)   [p_WBall, v_WBall] estimate at t_estimate [m, m/s]
    P           (36)  its covariance, row-major 6 x 6
    has_track   (1)   1.0 while a track is held, else 0.0 (x_hat then holds the last track's estimate)
    t_estimate  (1)   the time [s] x_hat refers to (the last frame's capture time)
    track_id    (1)   0 before the first track, then 1, 2, ... counting the tracks started
    updates     (1)   measurements accepted by the current track
"""

from __future__ import annotations

import math

import numpy as np
from filterpy.kalman import ExtendedKalmanFilter
from pydrake.systems.framework import BasicVector, Context, DiscreteValues, LeafSystem
from scipy.stats import chi2

from tabletennis.ball.model import BallModel
from tabletennis.config import from_dict
from tabletennis.errors import ConfigError
from tabletennis.perception.config import EstimatorConfig
from tabletennis.perception.ekf_model import (H_POSITION, FilterDynamics, initial_state,
                                              mahalanobis_sq, process_noise)

# State layout.
_X, _P = slice(0, 6), slice(6, 42)
_T_EST, _HAS, _ID, _T_UPD, _N_UPD, _T_FRAME, _REJ, _N_CAND = range(42, 50)
_CAND = 50                      # 2 candidates x [p (3), t]
_SIZE = _CAND + 8


class _BallEkf(ExtendedKalmanFilter):
    """filterpy's EKF with the nonlinear prediction of FilterDynamics over `dt`."""

    def __init__(self, dynamics: FilterDynamics):
        super().__init__(dim_x=6, dim_z=3)
        self.dynamics = dynamics
        self.dt = 0.0
        self.transition = None

    def predict_x(self, u=0):
        self.transition = self.dynamics.transition(self.x, self.dt)
        self.F = self.transition.F
        self.x = self.transition.x


def _h_jacobian(x):
    return H_POSITION


def _h(x):
    return x[:3]


def empty_state() -> np.ndarray:
    """The state vector of a filter that has seen nothing yet."""
    x0 = np.zeros(_SIZE)
    x0[_P] = np.eye(6).ravel()
    x0[_T_EST] = x0[_T_UPD] = x0[_T_FRAME] = -math.inf
    return x0


def estimate_of(s: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool, float, int]:
    """(x_hat (6), P (6, 6), has_track, t_estimate, track_id) of a state vector."""
    return (s[_X].copy(), s[_P].reshape(6, 6).copy(), bool(s[_HAS] > 0.5), float(s[_T_EST]),
            int(s[_ID]))


class BallFilter:
    """The filter's track logic (module docstring) on the state vector, with no Drake in it.

    filterpy's ExtendedKalmanFilter is a workspace here: every call loads it from the state vector and
    stores the result back, so the Context's state is all there is.
    """

    def __init__(self, config: EstimatorConfig, dynamics: FilterDynamics):
        self.config = config
        self.dynamics = dynamics
        self.R = np.diag(np.square(config.measurement_std))
        self.gate = float(chi2.ppf(config.gate_probability, df=3))
        self._ekf = _BallEkf(dynamics)

    def step(self, s: np.ndarray, t_m: float, z: np.ndarray | None) -> None:
        """One frame of the track logic on the state vector s (in place); z None: no measurement."""
        c = self.config
        s[_T_FRAME] = t_m
        if s[_HAS] > 0.5:
            self._predict(s, t_m)
            if z is not None:
                y = z - s[_X][:3]
                S = s[_P].reshape(6, 6)[:3, :3] + self.R
                if mahalanobis_sq(y, S) <= self.gate:
                    self._correct(s, z)
                    s[_T_UPD] = t_m
                    s[_N_UPD] += 1
                    s[_REJ] = 0
                    s[_N_CAND] = 0
                else:
                    s[_REJ] += 1
                    if self._candidate(s, z, t_m) and s[_REJ] >= c.reinit_rejections:
                        return
            self._cover_bounce_ambiguity(s)
            if t_m - s[_T_UPD] > c.max_coast + 1e-9:
                s[_HAS] = 0.0
            return
        if z is not None:
            self._candidate(s, z, t_m)

    def _predict(self, s: np.ndarray, t: float) -> None:
        dt = t - s[_T_EST]
        if dt <= 0.0:
            return
        ekf = self._ekf
        ekf.x = s[_X].copy()
        ekf.P = s[_P].reshape(6, 6).copy()
        ekf.Q = process_noise(dt, self.config.acceleration_psd)
        ekf.dt = dt
        ekf.predict()
        P = ekf.P
        if ekf.transition.bounced:
            P = P.copy()
            P[3:, 3:] += self.config.bounce_velocity_std ** 2 * np.eye(3)
        s[_X] = ekf.x
        s[_P] = (0.5 * (P + P.T)).ravel()
        s[_T_EST] = t

    def _cover_bounce_ambiguity(self, s: np.ndarray) -> None:
        """Near a table bounce, widens the velocity covariance to cover the other side of it.

        The estimate takes the likelier side (FilterDynamics.bounce_ambiguity): an update that leaves a
        falling ball inside the table bounces it now, one that leaves a rising ball below the table's
        height un-bounces it (the velocity and its covariance mapped through the bounce law). The
        covariance then adds p dv dv^T, dv the other side's velocity minus the estimate's, p that
        side's probability, so that the error stays inside the covariance whichever side the ball
        is on."""
        x, P = s[_X].copy(), s[_P].reshape(6, 6).copy()
        p_other, v_other = self.dynamics.bounce_ambiguity(x, P)
        if p_other < 1e-6:
            return
        if p_other > 0.5:
            J = np.eye(6)
            J[3:, 3:] = self.dynamics.bounce_map(float(x[5]))
            x[3:] = v_other
            P = J @ P @ J.T
            p_other, v_other = 1.0 - p_other, s[_X][3:].copy()
        dv = v_other - x[3:]
        P[3:, 3:] += p_other * np.outer(dv, dv)
        s[_X] = x
        s[_P] = (0.5 * (P + P.T)).ravel()

    def _correct(self, s: np.ndarray, z: np.ndarray) -> None:
        ekf = self._ekf
        ekf.x = s[_X].copy()
        ekf.P = s[_P].reshape(6, 6).copy()
        ekf.update(z, _h_jacobian, _h, R=self.R)
        s[_X] = ekf.x
        s[_P] = (0.5 * (ekf.P + ekf.P.T)).ravel()

    def _candidate(self, s: np.ndarray, z: np.ndarray, t: float) -> bool:
        """Adds an unexplained measurement to the candidates; starts a track (returns True) when it
        agrees with the two before it (the module docstring's rule)."""
        c = self.config
        n = int(s[_N_CAND])
        cands = [(s[_CAND + 4 * k:_CAND + 4 * k + 3].copy(), s[_CAND + 4 * k + 3]) for k in range(n)]
        cands = [(p, tc) for p, tc in cands if t - tc <= c.max_coast + 1e-9]
        if len(cands) == 2:
            (pa, ta), (pb, tb) = cands
            v = (pb - pa) / (tb - ta)
            predicted = pb + v * (t - tb)
            if (float(np.linalg.norm(v)) <= c.max_speed
                    and float(np.linalg.norm(z - predicted)) <= c.init_tolerance
                    and (s[_HAS] < 0.5 or s[_REJ] >= c.reinit_rejections)):
                x, P = initial_state(np.array([pa, pb, z]), np.array([ta, tb, t]),
                                     self.dynamics.ball, self.R, c.init_velocity_std)
                s[_X] = x
                s[_P] = P.ravel()
                s[_T_EST] = s[_T_UPD] = t
                s[_HAS] = 1.0
                s[_ID] += 1
                s[_N_UPD] = 3
                s[_REJ] = 0
                s[_N_CAND] = 0
                return True
            cands = cands[1:]
        cands.append((z.copy(), t))
        s[_N_CAND] = len(cands)
        for k, (p, tc) in enumerate(cands):
            s[_CAND + 4 * k:_CAND + 4 * k + 3] = p
            s[_CAND + 4 * k + 3] = tc
        return False


class BallEstimator(LeafSystem):
    """EKF of the ball's position and velocity (see the module docstring for ports and state)."""

    def __init__(self, config: EstimatorConfig | dict, *, model: BallModel, offset: float = 0.0):
        super().__init__()
        self.config = config = config if isinstance(config, EstimatorConfig) else from_dict(
            EstimatorConfig, config)
        if not isinstance(model, BallModel):
            raise ConfigError(f"BallEstimator needs the scenario's BallModel, got {model!r}")
        self.filter = BallFilter(config, FilterDynamics(model.ball, model.impacts.table,
                                                        model.scene, config.max_step))

        self._state = self.DeclareDiscreteState(empty_state())
        self._p_meas = self.DeclareVectorInputPort("p_WBall_measured", 3)
        self._t_meas = self.DeclareVectorInputPort("t_measured", 1)
        self._valid = self.DeclareVectorInputPort("measurement_valid", 1)
        self.DeclarePeriodicDiscreteUpdateEvent(period_sec=config.period,
                                                offset_sec=offset + config.delay,
                                                update=self._update)
        # The same update on demand (CalcForcedDiscreteVariableUpdate): tests and benchmarks.
        self.DeclareForcedDiscreteUpdateEvent(self._update)
        only = {self.xd_ticket()}
        for name, size, sl in (("x_hat", 6, _X), ("P", 36, _P),
                               ("has_track", 1, slice(_HAS, _HAS + 1)),
                               ("t_estimate", 1, slice(_T_EST, _T_EST + 1)),
                               ("track_id", 1, slice(_ID, _ID + 1)),
                               ("updates", 1, slice(_N_UPD, _N_UPD + 1))):
            self.DeclareVectorOutputPort(name, size, self._make_calc(sl),
                                         prerequisites_of_calc=only)

    def _make_calc(self, sl: slice):
        def calc(context: Context, out: BasicVector) -> None:
            out.SetFromVector(context.get_discrete_state(self._state).get_value()[sl])
        return calc

    # The update ---------------------------------------------------------------------------------
    def _update(self, context: Context, discrete_state: DiscreteValues) -> None:
        s = context.get_discrete_state(self._state).get_value().copy()
        t_m = float(self._t_meas.Eval(context)[0])
        if not math.isfinite(t_m) or t_m <= s[_T_FRAME] + 1e-9:
            return                       # no new frame
        valid = self._valid.Eval(context)[0] > 0.5
        z = np.asarray(self._p_meas.Eval(context), dtype=float)
        if valid and not np.all(np.isfinite(z)):
            valid = False
        self.filter.step(s, t_m, z if valid else None)
        discrete_state.get_mutable_vector(self._state).set_value(s)

    # Helpers for tests and logs -----------------------------------------------------------------
    def estimate(self, context: Context) -> tuple[np.ndarray, np.ndarray, bool, float]:
        """(x_hat, P (6, 6), has_track, t_estimate) held in `context`."""
        return estimate_of(context.get_discrete_state(self._state).get_value())[:4]
