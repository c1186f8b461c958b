"""Whether a planned joint trajectory is one the WAM can run, and the shortest rest-ending one that is.

A trajectory (any object with `t0`, `t1` and `at(t) -> (q, qd, qdd)`, the stage machine's quintic
`Segment`) is *feasible* when, sampled over its span,

  * every joint stays inside its position limits (the planner's, already shrunk by a margin),
  * every joint speed stays below `speed_fraction` of its limit, and
  * the torque that runs it, tau = M(q) qdd + C(q, qd) qd - tau_g(q) by the arm's inverse dynamics,
    stays inside `torque_fraction` of what the motors give at that speed (world/actuators.py:
    the torque-speed envelope), leaving the rest for the controller's feedback.

`Feasibility.check` says why not (the first violation, naming the joint, the time and the ratio), or
''. `Feasibility.fit_rest_segment` returns the quintic from a start state to a posture at rest of the
shortest duration, at least the nominal one, that is feasible (doubling, then bisection to
`time_resolution`): a segment that ends at rest can always wait, so it is time-scaled instead of run
too fast. Positions, speeds and torques: rad, rad/s, N m.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import MultibodyForces

from tabletennis.config import require_in_range, require_integer, require_positive
from tabletennis.frames import SceneConfig
from tabletennis.world.actuators import available_torque
from tabletennis.world.models import ArmLimits, add_arm_only


@dataclass(frozen=True)
class FeasibilityConfig:
    """samples: points checked along a trajectory; speed_fraction, torque_fraction: the shares of the
    speed limit and of the motors' available torque a plan may use; time_resolution [s]: how finely
    a rest-ending segment's duration is fitted; max_duration [s]: the longest it may take."""

    samples: int = 41
    speed_fraction: float = 0.95
    torque_fraction: float = 0.85
    time_resolution: float = 0.01
    max_duration: float = 4.0

    def __post_init__(self) -> None:
        require_integer("FeasibilityConfig", "samples", self.samples, 3)
        require_in_range("FeasibilityConfig", "speed_fraction", self.speed_fraction, 0.1, 1.0)
        require_in_range("FeasibilityConfig", "torque_fraction", self.torque_fraction, 0.1, 1.0)
        require_positive("FeasibilityConfig", time_resolution=self.time_resolution,
                         max_duration=self.max_duration)


class Feasibility:
    """The checks of the module docstring for one arm (its own arm-only plant)."""

    def __init__(self, config: FeasibilityConfig, limits: ArmLimits, *, scene: SceneConfig):
        self.config = config
        self.limits = limits
        plant = MultibodyPlant(time_step=0.0)
        add_arm_only(plant, scene)
        plant.Finalize()
        self.plant = plant
        self._context = plant.CreateDefaultContext()
        self._forces = MultibodyForces(plant)

    # Dynamics --------------------------------------------------------------------------------------
    def torques(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        """Inverse dynamics (N, 7) along samples q, qd, qdd (N, 7), gravity included."""
        plant, ctx, forces = self.plant, self._context, self._forces
        out = np.empty_like(q)
        x = np.hstack([q, qd])
        for k in range(q.shape[0]):
            plant.SetPositionsAndVelocities(ctx, x[k])
            plant.CalcForceElementsContribution(ctx, forces)
            out[k] = plant.CalcInverseDynamics(ctx, qdd[k], forces)
        return out

    # Checks ----------------------------------------------------------------------------------------
    def check(self, trajectory) -> str:
        """'' if the trajectory is feasible over [t0, t1] (module docstring), else the first reason."""
        ratio, why = self.usage(trajectory)
        return why if ratio > 1.0 else ""

    def usage(self, trajectory) -> tuple[float, str]:
        """(the largest share of a limit the trajectory uses, what it is): > 1 is infeasible. Shares:
        speed / (speed_fraction x limit), torque / (torque_fraction x what the motor gives at that
        speed), and 1 + the distance past a position limit [rad] when it passes one."""
        c, lim = self.config, self.limits
        ts = np.linspace(trajectory.t0, trajectory.t1, c.samples)
        if hasattr(trajectory, "sample"):
            q, qd, qdd = trajectory.sample(ts)
        else:
            states = [trajectory.at(float(t)) for t in ts]
            q, qd, qdd = (np.array([s[i] for s in states]) for i in range(3))
        out = np.maximum(q - lim.q_hi, lim.q_lo - q)
        if np.any(out > 1e-9):
            k, j = np.unravel_index(int(np.argmax(out)), out.shape)
            return 1.0 + float(out[k, j]), (f"joint {j + 1} passes its position limit by "
                                            f"{out[k, j]:.3f} rad at t = {ts[k]:.3f} s")
        speed = np.abs(qd) / (c.speed_fraction * lim.v_max)
        ks, js = np.unravel_index(int(np.argmax(speed)), speed.shape)
        if speed[ks, js] > 1.0:
            return self._speed_usage(speed, ts, ks, js)
        tau = self.torques(q, qd, qdd)
        lo, hi = available_torque(qd, lim.tau_max, lim.v_max)
        with np.errstate(divide="ignore", invalid="ignore"):
            room = np.where(tau > 0, tau / (c.torque_fraction * hi),
                            np.where(tau < 0, tau / (c.torque_fraction * lo), 0.0))
        room = np.where(np.isnan(room) | (room < 0), np.inf, room)   # no torque that way at all
        kt, jt = np.unravel_index(int(np.argmax(room)), room.shape)
        if speed[ks, js] >= room[kt, jt]:   # speed first: it is the cause
            return self._speed_usage(speed, ts, ks, js)
        avail = hi[kt, jt] if tau[kt, jt] > 0 else lo[kt, jt]
        if not np.isfinite(room[kt, jt]):
            return float(room[kt, jt]), (
                f"joint {jt + 1} needs {tau[kt, jt]:+.1f} N m at t = {ts[kt]:.3f} s, which its motor "
                f"cannot give at {qd[kt, jt]:+.2f} rad/s")
        return float(room[kt, jt]), (
            f"joint {jt + 1} needs {tau[kt, jt]:+.1f} N m at t = {ts[kt]:.3f} s, beyond "
            f"{c.torque_fraction:.0%} of the {avail:+.1f} N m its motor gives at "
            f"{qd[kt, jt]:+.2f} rad/s")

    def _speed_usage(self, speed, ts, ks, js) -> tuple[float, str]:
        return float(speed[ks, js]), (
            f"joint {js + 1} needs {speed[ks, js] * self.config.speed_fraction:.2f}x its speed "
            f"limit {self.limits.v_max[js]:.2f} rad/s at t = {ts[ks]:.3f} s")

    def fit_rest_segment(self, make, t0: float, nominal: float):
        """The feasible segment make(t0, t0 + T) ending at rest with the shortest T >= nominal.

        make(t0, t1) builds the segment for a duration (the caller fixes the boundary states).
        Returns (segment, reason): reason '' when feasible, else why even max_duration is not."""
        c = self.config
        T = max(nominal, c.time_resolution)
        seg = make(t0, t0 + T)
        why = self.check(seg)
        if not why:
            return seg, ""
        lo = T
        while why and T < c.max_duration:
            lo, T = T, min(2.0 * T, c.max_duration)
            seg = make(t0, t0 + T)
            why = self.check(seg)
        if why:
            return seg, why
        best = seg
        hi = T
        while hi - lo > c.time_resolution:
            mid = 0.5 * (lo + hi)
            cand = make(t0, t0 + mid)
            if self.check(cand):
                lo = mid
            else:
                hi, best = mid, cand
        return best, ""
