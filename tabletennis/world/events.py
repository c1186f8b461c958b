"""Event-mode stepping: impacts located inside the discrete plant's steps and applied at that instant.

The ball has no contact in the plant; the plant integrates its flight (drag from `BallAero`, half-step
staggered, so second order). Between plant steps this engine:
  1. skips ahead over steps in which no impact can happen: no surface can be reached sooner than its
     gap over the ball's speed, nor the racket before it has closed (distance - blade radius - ball
     radius) at its present speed and bounded acceleration (both checked);
  2. on every other step, records the ball and racket states at the step's start, lets the plant take
     the step, then re-flies the ball over the step with the reference model against the static
     surfaces and against the racket moving between its start and end poses (`RacketMotion`); the
     earliest impact is located to 2^-40 of the step, its law applied at that instant, the rest of the
     step flown, and the result written into the plant (with the stagger).
Because the racket check runs on the swept motion, not on end-of-step overlaps, no hit is missed at any
racket speed up to `max_racket_speed`, which is checked on every step that looks.
"""

from __future__ import annotations

import math

import numpy as np

from tabletennis.ball.flight import hermite, rk4_step
from tabletennis.ball.impact import surface_impact
from tabletennis.ball.model import SURFACES, BallModel, BallState, FlightResult, Impact
from tabletennis.errors import RacketSpeedError, TableTennisError
from tabletennis.world.aero import to_plant_velocity, true_velocity
from tabletennis.world.racket import BladeGeometry, RacketMotion

_CONTACT_MARGIN = 0.002     # m of slack in the reachability bounds
_SWEEP_DEPTH = 6            # racket sweep resolved to 2^-6 of a step (31 us at 2 ms) before bisection
_PREDICT_BELOW = 4          # steps: below this gap bound, predict the next static impact instead
_PREDICTION_HORIZON = 0.2   # s of flight predicted ahead
_PREDICTION_STEP = 0.01     # s; RK4 at 10 ms places an impact to ~1e-8 s, plenty to skip by


class EventEngine:
    """Advances the world's simulator in event mode. Owned by `World`; not used directly."""

    def __init__(self, world) -> None:
        self._world = world
        cfg = world.config
        self._h = cfg.event.time_step
        self._model: BallModel = world.ball_model
        self._blade: BladeGeometry = world.blade
        self._r = cfg.ball.radius
        self._vmax = cfg.event.max_racket_speed
        self._amax = cfg.event.max_racket_acceleration
        self._last_racket: tuple[float, float] | None = None   # (t, reach speed) at the last skip
        self._impulse_on_arm = cfg.event.racket_impulse_on_arm
        self._hold_steps = cfg.event.drag_hold_steps
        self._drag_valid_until = -1                # step index at which the held drag expires
        self._safe_until = -1                      # step index up to which no impact can happen
        self._predictor = self._model.variant(max_step=_PREDICTION_STEP)
        self._next_static: float | None = None     # predicted time before the next static impact
        self._static_possible = True               # for the next step, from _safe_steps
        self._racket_possible = True

    def invalidate(self) -> None:
        """The ball's state was changed (serve, park, impact): forget the prediction and the drag."""
        self._drag_valid_until = -1
        self._safe_until = -1
        self._next_static = None

    def _drag_steps(self, k: int, n: int, x: np.ndarray) -> int:
        """Refreshes the held drag if it expired at step k; the steps (<= n) it stays valid for.

        x: the ball's plant state now (13).
        """
        if self._world.ball_held:
            if self._drag_valid_until < 0:
                self._world.refresh_aero(x, 1)          # the gravity-compensating hold force
                self._drag_valid_until = 1 << 62
            return n
        if k >= self._drag_valid_until:
            steps = min(self._hold_steps, n)
            self._world.refresh_aero(x, steps)
            self._drag_valid_until = k + steps
        return min(n, self._drag_valid_until - k)

    # Stepping -------------------------------------------------------------------------------------
    def advance_to(self, t: float) -> None:
        h = self._h
        sim = self._world.simulator
        k = round(sim.get_context().get_time() / h)
        k_target = math.ceil(t / h - 1e-9)
        while k < k_target:
            x = self._world.ball_plant_state()
            if self._world.ball_held:
                self._drag_steps(k, k_target - k, x)
                sim.AdvanceTo(k_target * h)
                k = k_target
                break
            if k >= self._safe_until:
                self._safe_until = k + self._safe_steps(k * h, x)
            n = min(self._safe_until - k, k_target - k)
            if n >= 1:
                n = self._drag_steps(k, n, x)
                k += n
                sim.AdvanceTo(k * h)
                continue
            self._drag_steps(k, 1, x)
            self._checked_step(k)
            k += 1

    def _safe_steps(self, t: float, x: np.ndarray) -> int:
        """Steps from t guaranteed to contain no impact.

        Every gap (table, net, floor, racket) is 1-Lipschitz in the ball's position, so no impact can
        happen before the ball has closed the smallest gap at its greatest closing speed. Skips shrink
        geometrically as a contact nears, then the steps are checked one by one.
        """
        h = self._h
        p = x[4:7]
        # The ball may speed up under gravity while we skip: allow 1 m/s more than its (staggered)
        # plant velocity, which is within h |a| / 2 of the true one, and never skip longer than
        # gravity needs to add that 1 m/s.
        n_max = int(1.0 / (self._world.config.ball.gravity * h))
        ball_speed = math.sqrt(float(x[10:13] @ x[10:13])) + 1.0
        static_gap = min(self._model.gap_value(s, p) for s in SURFACES)
        n_static = int((static_gap - _CONTACT_MARGIN) / (ball_speed * h)) if static_gap > 0 else 0
        if n_static < _PREDICT_BELOW:
            # Close to a surface but maybe moving along it (a low bounce, a lob over the net): the
            # reference model's prediction of the next impact, once per ball-state change.
            if self._next_static is None or self._next_static <= t:
                state = self._world.ball_state_at_now()
                res = self._predictor.simulate(state, t + _PREDICTION_HORIZON, max_impacts=1)
                self._next_static = (res.impacts[0].t - h if res.impacts
                                     else t + _PREDICTION_HORIZON)
            n_static = max(n_static, int((self._next_static - t) / h))
        d_WR = p - self._world.racket_pose_now().translation()
        d = math.sqrt(float(d_WR @ d_WR))
        free = d - self._blade.radius - self._r - _CONTACT_MARGIN
        n_racket = self._racket_free_steps(t, free, ball_speed) if free > 0 else 0
        # Which of the two can happen in the very next step (read by _checked_step).
        self._static_possible = n_static < 1
        self._racket_possible = n_racket < 1
        return max(0, min(n_static, n_racket, n_max))

    def _racket_free_steps(self, t: float, free: float, ball_speed: float) -> int:
        """Steps before the racket can close the distance `free` to the ball.

        The blade's fastest point moves at most at u(t) = |v_centre| + |w| (R + r) now and
        u(t) + a_max s a time s later (and never faster than max_racket_speed), so it cannot close
        more than (ball_speed + u) s + a_max s^2 / 2 in s seconds.
        """
        V = self._world.racket_velocity_now()
        u = (float(np.linalg.norm(V.translational()))
             + float(np.linalg.norm(V.rotational())) * (self._blade.radius + self._r))
        if self._last_racket is not None and t > self._last_racket[0]:
            t_prev, u_prev = self._last_racket
            if u > min(self._vmax, u_prev + self._amax * (t - t_prev)) + 1e-9:
                bound = ("EventConfig.max_racket_speed = {:g} m/s".format(self._vmax)
                         if u > self._vmax else
                         "EventConfig.max_racket_acceleration = {:g} m/s^2".format(self._amax))
                raise RacketSpeedError(
                    f"the racket's reach speed rose from {u_prev:.2f} to {u:.2f} m/s in "
                    f"{t - t_prev:.4f} s (t = {t:.4f} s), beyond {bound}: the bound the hit "
                    "detection assumes")
        self._last_racket = (t, u)
        h = self._h
        b = ball_speed + u
        s_accel = (math.sqrt(b * b + 2.0 * self._amax * free) - b) / self._amax
        s_speed = free / (ball_speed + self._vmax)
        return int(max(s_accel, s_speed) / h)

    def _checked_step(self, k: int) -> None:
        h = self._h
        world = self._world
        t0, t1 = k * h, (k + 1) * h
        s0 = world.ball_state_at_now()
        if not self._racket_possible:
            world.simulator.AdvanceTo(t1)
            state, changed = self._resolve_step(s0, t1, None)
        else:
            X0, V0 = world.racket_pose_now(), world.racket_velocity_now()
            world.simulator.AdvanceTo(t1)
            X1, V1 = world.racket_pose_now(), world.racket_velocity_now()
            for V in (V0, V1):
                if np.linalg.norm(V.translational()) > self._vmax:
                    raise RacketSpeedError(
                        f"racket speed {np.linalg.norm(V.translational()):.2f} m/s at "
                        f"t = {world.time:.4f} s exceeds EventConfig.max_racket_speed = "
                        f"{self._vmax} m/s, the bound the hit detection assumes; a racket this "
                        "fast is beyond what the arm can swing")
            motion = RacketMotion(t0, t1, X0.rotation().matrix(), X0.translation(),
                                  X1.rotation().matrix(), X1.translation(),
                                  V0.translational(), V0.rotational(),
                                  V1.translational(), V1.rotational())
            state, changed = self._resolve_step(s0, t1, motion)
        if changed:
            world.write_ball_state(state)
            self.invalidate()
            world.settle()

    def _resolve_step(self, s0: BallState, t1: float, motion: RacketMotion | None):
        """Flies the ball over [s0.t, t1] through every impact; returns (state at t1, any impact).

        motion is None when the racket cannot be reached in this step; the static surfaces are only
        searched when one of them can be (both from _safe_steps).
        """
        state = s0
        changed = False
        racket_armed = motion is not None
        if not self._static_possible and not racket_armed:
            return s0, False   # nothing reachable: the plant's own step stands
        for _ in range(8):   # a handful of impacts per step at most
            if self._static_possible or changed:
                res = self._model.simulate(state, t1, max_impacts=1)
            else:
                p1, v1 = rk4_step(state.p, state.v, state.w, t1 - state.t, self._world.config.ball)
                res = FlightResult(BallState(t1, p1, v1, state.w), [], [])
            t_static = res.impacts[0].t if res.impacts else t1
            hit = self._racket_contact(state, t_static, motion) if racket_armed else None
            if hit is not None:
                state = self._apply_racket_hit(state, hit, motion)
                changed = True
                racket_armed = False
                continue
            if res.impacts:
                self._world.record_impact(res.impacts[0])
                state = BallState(res.final.t, res.final.p, res.final.v, res.final.w)
                changed = True
                continue
            return res.final, changed
        raise TableTennisError(f"more than 8 impacts inside one step at t = {s0.t:.4f} s")

    # Racket ---------------------------------------------------------------------------------------
    def _racket_contact(self, state: BallState, t_end: float, motion: RacketMotion):
        """(t_hit, p_ball, v_ball, n_W) of the first ball-blade contact in [state.t, t_end], or None."""
        ta = state.t
        dt = t_end - ta
        if dt <= 0.0:
            return None
        p0, v0, wb = state.p, state.v, state.w
        p1, v1 = rk4_step(p0, v0, wb, dt, self._world.config.ball)
        g0, _ = motion.gap(ta, p0, self._blade, self._r)
        if g0 < 0.0:
            return None   # starts in contact: resolved already, separating
        g1, _ = motion.gap(t_end, p1, self._blade, self._r)

        def gap(t):
            s = (t - ta) / dt
            return motion.gap(t, hermite(p0, v0, p1, v1, dt, s), self._blade, self._r)[0]

        # The gap changes no faster than the relative path length per time (Lipschitz), bounded by
        # the ball's travel plus the blade's translation and rotation sweep over the interval.
        frac = dt / (motion.t1 - motion.t0)
        sweep = (float(np.linalg.norm(p1 - p0))
                 + frac * float(np.linalg.norm(motion.p_WR1 - motion.p_WR0))
                 + frac * motion.rotation_angle * (self._blade.radius + self._r))
        rate = 1.05 * sweep / dt + 1e-9
        bracket = _first_crossing(gap, ta, g0, t_end, g1, rate, _SWEEP_DEPTH)
        if bracket is None:
            return None
        lo, hi = bracket
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            if gap(mid) > 0.0:
                lo = mid
            else:
                hi = mid
        t_hit = hi
        ph, vh = rk4_step(p0, v0, wb, t_hit - ta, self._world.config.ball)
        _, n = motion.gap(t_hit, ph, self._blade, self._r)
        p_contact = ph - self._r * n
        v_rel = vh - motion.velocity_at(t_hit, p_contact)
        if float(v_rel @ n) >= 0.0:
            return None   # grazing while separating
        return t_hit, ph, vh, n

    def _apply_racket_hit(self, state: BallState, hit, motion: RacketMotion) -> BallState:
        t_hit, ph, vh, n = hit
        world = self._world
        cfg = world.config
        p_contact = ph - self._r * n
        v_surface = motion.velocity_at(t_hit, p_contact)
        mass_ratio = 0.0
        if self._impulse_on_arm:
            J, Minv = world.racket_point_jacobian(p_contact)
            m_eff = 1.0 / float(n @ J @ Minv @ J.T @ n)
            mass_ratio = cfg.ball.mass / m_eff
        v_after, w_after = surface_impact(vh, state.w, n, cfg.impacts.racket, cfg.impacts.law,
                                          cfg.ball, v_surface=v_surface, mass_ratio=mass_ratio)
        if self._impulse_on_arm:
            P_ball = cfg.ball.mass * (v_after - vh)      # impulse on the ball; -P_ball on the racket
            world.apply_arm_velocity_change(Minv @ J.T @ (-P_ball))
        world.record_impact(Impact(t_hit, "racket", ph.copy(), n, vh.copy(), v_after,
                                   state.w.copy(), w_after, v_surface=v_surface,
                                   p_WRacket=motion.pose(t_hit)[1].copy()))
        return BallState(t_hit, ph, v_after, w_after)


def _first_crossing(gap, a: float, ga: float, b: float, gb: float, rate: float, depth: int):
    """Earliest bracket (lo, hi) with gap(lo) > 0 >= gap(hi) in [a, b], or None.

    ga > 0. An interval is pruned when its end gaps are too large for the gap to reach zero between
    them at `rate` (gap(a) + gap(b) > rate (b - a)); otherwise it is halved, left half first, down to
    2^-depth of the step. A dip shallower and shorter than that resolution can be missed.
    """
    if gb > 0.0 and ga + gb > rate * (b - a):
        return None
    if depth == 0:
        return (a, b) if gb <= 0.0 else None
    m = 0.5 * (a + b)
    gm = gap(m)
    if gm <= 0.0:
        left = _first_crossing(gap, a, ga, m, gm, rate, depth - 1)
        return left if left is not None else (a, m)
    left = _first_crossing(gap, a, ga, m, gm, rate, depth - 1)
    if left is not None:
        return left
    return _first_crossing(gap, m, gm, b, gb, rate, depth - 1)


def read_ball_state(plant, context, instance, ball, half_step: float, held: bool,
                    t: float) -> BallState:
    """The ball's true state from its (possibly staggered) plant state."""
    q = plant.GetPositions(context, instance)
    v = plant.GetVelocities(context, instance)
    w = v[0:3]
    return BallState(t, q[4:7].copy(), true_velocity(v[3:6], w, ball, half_step, held), w.copy())


def write_ball_state(plant, context, instance, ball, half_step: float, state: BallState) -> None:
    q = plant.GetPositions(context, instance).copy()
    q[4:7] = state.p
    if np.linalg.norm(q[0:4]) < 0.5:
        q[0:4] = [1.0, 0.0, 0.0, 0.0]
    v = np.concatenate([state.w, to_plant_velocity(state.v, state.w, ball, half_step)])
    plant.SetPositionsAndVelocities(context, instance, np.concatenate([q, v]))

