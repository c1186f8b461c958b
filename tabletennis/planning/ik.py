"""The comfort-posture inverse kinematics of the hitting point (thesis sections 2.3.3-2.3.4) as one
pydrake InverseKinematics program, built once and updated per solve.

    min_q (q - q_com)^T W (q - q_com)                       (Eq. 2.4's comfort cost, W diagonal)
    s.t.  |p_WR(q) - x_hp|_inf <= position_tolerance         (racket centre at the hitting point)
          angle(z_R(q), n_rd) <= normal_tolerance            (blade normal along n_rd, Eq. 2.2)
          q_lo + margin <= q <= q_hi - margin                (joint limits)

The rotation of the blade about n_rd is left free and settled by the cost, as in the thesis. Solved by
SNOPT, warm-started from the previous solution (or the comfort posture); from a warm start near the
new hit (a re-plan) first by the thesis's own iteration, Eq. 2.7 (`HittingIK.iterate`). The position constraint's
bounds and the cost's coefficients are updated in place; the normal constraint (whose direction is a
constructor argument in Drake) is removed and added again, which costs a few microseconds.

Joint velocities at the hit: qd = W_v^-1 J^T (J W_v^-1 J^T)^-1 v_WRacket, the weighted pseudo-inverse
of the racket centre's translational Jacobian (Eq. 2.7's weighting, with each joint's speed measured in
units of its limit: W_v = W diag(1 / v_max^2)): the racket velocity with the smallest weighted joint
speed. If that exceeds a joint's speed limit, the same least-weighted-speed problem is solved as a QP
with the limits as bounds (the 4-D null space of the 3 x 7 Jacobian often has room). A solution is
refused (IKResult.success False, with the reason) when the hitting point lies beyond the arm's reach
(`HittingIK.beyond_reach`, before any solve), SNOPT fails, a constraint is violated beyond its
tolerance, a joint speed exceeds its limit, or a link's or the blade's shape comes within its margin
of the table, or the blade within its margin of a link (planning/clearance.py): the planner never
executes it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.solvers import MathematicalProgram, SnoptSolver, Solve, SolverOptions

from tabletennis.config import require_integer, require_nonnegative, require_positive
from tabletennis.errors import ConfigError, TableTennisError
from tabletennis.frames import SceneConfig
from tabletennis.planning.clearance import BLADE_RADIUS, ClearanceConfig, TableClearance
from tabletennis.world.models import ArmLimits, add_arm_only, arm_joints, arm_limits



@dataclass(frozen=True)
class IKConfig:
    """Settings of the hitting IK. Units: m, rad, rad/s.

    weights: Eq. 2.4's W, one weight per joint, also the weighting of the joint-velocity
        pseudo-inverse (Eq. 2.7), there divided by each joint's squared speed limit. The WAM's wrist (J5-J7) has 1-4 N m of torque against 30-125 N m
        for J1-J4 (models/), so the wrist is weighted 4x: the IK keeps it near the comfort posture
        and the hit's speed comes from the strong joints. (A first choice that weighted the wrist
        least, as a human would, had the wrist saturate and miss balls in the closed loop.)
    position_tolerance: 1 mm (the IK prototype, docs/reference-data.md D3).
    normal_tolerance: 0.002 rad. The comfort cost pulls the solution to the edge of this cone, and
        the blade's tilt turns the return by about twice the tilt: with the prototype's 0.02 rad
        the closed loop's returns landed a median 8.6 cm from their targets, with 0.005 rad 1.9 cm,
        with 0.002 rad 0.9 cm (benchmarks/planner_latency.py, 30 serves), at about 0.3 ms more per
        solve.
    limit_margin: joint limits shrunk by this much (the controller tracks with some error).
    velocity_fraction: the hit's joint speeds must stay below this fraction of the WAM's limits.
    runway_time: a joint must have room behind its hitting angle to gather its hitting speed: at
        least 0.5 runway_time |qd| between the angle and the limit it moves away from (what a
        constant acceleration from rest over runway_time covers). A hit with less is solved again
        with that joint's bound moved in by the room it needs. (Without it the IK put the wrist's
        J6 at its bound for a low ball's blade tilt while the hit swung it away at 4-6 rad/s: no
        motion reaches that state from inside the limits; 28 such candidates in one refused
        serve.) 0 turns the check off.
    solver: 'eq_2_7' (default): a solve from a warm start near the new hit (the previous hit of a
        re-plan) first runs the thesis's own iteration (Eq. 2.7, `HittingIK.iterate`), and SNOPT
        only when that does not converge inside the joint bounds; 'snopt': SNOPT every time.
    iterations: at most this many Eq. 2.7 steps before SNOPT takes over.
    near_position, near_angle: a warm start counts as near when its blade centre is within this of
        the new hit on every axis [m] and its normal within this angle [rad]. From 12 cm and 0.2 rad
        away (the adaptive player's neighbouring hitting times) 136 of 160 solves settled within 8
        steps, at the same comfort cost as SNOPT's (median 0.02 above, its tolerances' slack).
    """

    weights: tuple[float, ...] = (1.0, 1.0, 1.0, 1.0, 4.0, 4.0, 4.0)
    position_tolerance: float = 0.001
    normal_tolerance: float = 0.002
    limit_margin: float = 0.1
    velocity_fraction: float = 0.9
    runway_time: float = 0.15
    solver: str = "eq_2_7"
    iterations: int = 8
    near_position: float = 0.15
    near_angle: float = 0.35

    def __post_init__(self) -> None:
        if self.solver not in ("eq_2_7", "snopt"):
            raise ConfigError(f"IKConfig.solver must be 'eq_2_7' or 'snopt', got {self.solver!r}")
        require_integer("IKConfig", "iterations", self.iterations, 1)
        if len(self.weights) != 7:
            raise ConfigError(f"IKConfig.weights needs 7 values, got {len(self.weights)}")
        for i, w in enumerate(self.weights):
            require_positive("IKConfig", **{f"weights[{i}]": w})
        require_positive("IKConfig", near_position=self.near_position,
                         near_angle=self.near_angle)
        require_positive("IKConfig", position_tolerance=self.position_tolerance,
                         normal_tolerance=self.normal_tolerance,
                         velocity_fraction=self.velocity_fraction)
        require_nonnegative("IKConfig", limit_margin=self.limit_margin,
                            runway_time=self.runway_time)


#: How many solves a _Program remembers (`_Program.solve`).
_MEMO = 256


class _Program:
    """One comfort-posture IK program (module docstring) on a plant, built once: the position
    constraint's bounds and the cost's coefficients updated in place per solve, the normal
    constraint replaced. (A variant with Drake's minimum-distance constraint against the table, for
    the hits whose comfort posture meets it, took 150-380 ms a solve and mostly failed: the table
    is checked after the solve instead, planning/clearance.py.)"""

    def __init__(self, plant, racket_frame, owner: "HittingIK"):
        self.plant, self.frame, self.owner = plant, racket_frame, owner
        self.ik = InverseKinematics(plant, with_joint_limits=False)
        self.q = self.ik.q()
        self.prog = self.ik.get_mutable_prog()
        self.box = self.prog.AddBoundingBoxConstraint(owner.q_lo, owner.q_hi, self.q)
        tol = owner.config.position_tolerance
        self.position = self.ik.AddPositionConstraint(
            racket_frame, np.zeros(3), plant.world_frame(), -tol * np.ones(3), tol * np.ones(3))
        self.normal = None
        self.cost = self.prog.AddQuadraticErrorCost(owner.W, np.zeros(7), self.q)
        self._memo: dict[bytes, tuple[np.ndarray, str]] = {}   # `solve`

    def solve(self, p, n, W, q_com, guess, lo=None, hi=None) -> tuple[np.ndarray, str]:
        """(q, '' or why SNOPT failed). lo, hi: joint bounds for this solve (the IK's if None).
        The same inputs give the same answer (the iteration and SNOPT are deterministic, the
        program the same): the last _MEMO answers are kept by their inputs' bytes (a serve's
        searches ask about 8 % of their programs again: the audit, a search repeated)."""
        lo = self.owner.q_lo if lo is None else lo
        hi = self.owner.q_hi if hi is None else hi
        key = b"".join(np.asarray(x, dtype=float).tobytes() for x in (p, n, W, q_com, guess, lo, hi))
        known = self._memo.get(key)
        if known is None:
            known = self._solve(p, n, W, q_com, guess, lo, hi)
            if len(self._memo) >= _MEMO:
                del self._memo[next(iter(self._memo))]   # the oldest
            self._memo[key] = known
        return known[0].copy(), known[1]

    def _solve(self, p, n, W, q_com, guess, lo, hi) -> tuple[np.ndarray, str]:
        tol = self.owner.config.position_tolerance
        if self.owner.config.solver == "eq_2_7":
            q = self.owner.iterate(p, n, W, q_com, guess, lo, hi)
            if q is not None:
                return q, ""
        self.box.evaluator().set_bounds(lo, hi)
        self.position.evaluator().UpdateLowerBound(p - tol)
        self.position.evaluator().UpdateUpperBound(p + tol)
        if self.normal is not None:
            self.prog.RemoveConstraint(self.normal)
        self.normal = self.ik.AddAngleBetweenVectorsConstraint(
            self.frame, np.array([0.0, 0.0, 1.0]), self.plant.world_frame(), n, 0.0,
            self.owner.config.normal_tolerance)
        self.cost.evaluator().UpdateCoefficients(2 * W, -2 * W @ q_com, float(q_com @ W @ q_com))
        result = self.owner._solver.Solve(self.prog, guess, self.owner._options)
        q = result.GetSolution(self.q)
        if not result.is_success():
            return q, f"SNOPT failed: {result.get_solution_result()}"
        return q, ""


@dataclass(frozen=True)
class IKResult:
    """One solve. q: joint angles (7); success False means refused, `reason` says why."""

    success: bool
    q: np.ndarray
    reason: str = ""
    position_error: float = float("nan")
    normal_error: float = float("nan")
    qd: np.ndarray = field(default_factory=lambda: np.zeros(7))


class HittingIK:
    """The IK program of the module docstring on its own arm-only plant."""

    def __init__(self, config: IKConfig, *, scene: SceneConfig,
                 clearance: ClearanceConfig | None = None):
        """clearance: how far above the table a hit's posture keeps the arm and the blade
        (ClearanceConfig's defaults if None)."""
        if not isinstance(config, IKConfig) or not isinstance(scene, SceneConfig):
            raise ConfigError(f"HittingIK needs an IKConfig and the scenario's SceneConfig, got "
                              f"{config!r}, {scene!r}")
        self.config = config
        self.scene = scene
        plant = MultibodyPlant(time_step=0.0)
        arm = add_arm_only(plant, self.scene)
        plant.Finalize()
        self.plant, self.arm = plant, arm
        self.context = plant.CreateDefaultContext()   # for Jacobians and checks (not the IK's)
        #: The limits the IK plans with: the model's, positions shrunk by limit_margin.
        self.limits: ArmLimits = arm_limits(plant, arm.wam).shrunk(self.config.limit_margin)
        self.q_lo, self.q_hi = self.limits.q_lo, self.limits.q_hi
        self.v_max = self.limits.v_max * self.config.velocity_fraction
        self.W = np.diag(self.config.weights)
        # Joint-velocity weighting: W with each joint's speed measured in units of its limit, so
        # the slow joints (J1 2.39 rad/s against the wrist's 19.8) take a small share of the hit's
        # speed and keep room for the way there.
        self.W_v = np.diag(np.array(self.config.weights) / self.limits.v_max**2)
        self._Winv = np.linalg.inv(self.W_v)

        self._solver = SnoptSolver()
        if not self._solver.available():
            raise TableTennisError("SNOPT is not available in this drake build")
        #: SNOPT's print levels at 0: it formats no iteration log (no print file is written
        #: either way). The iterates do not depend on them: 400 solves gave the same answers to the
        #: bit, in 0.95 ms a solve against 1.29 ms with the defaults.
        self._options = SolverOptions()
        for option in ("Major print level", "Minor print level"):
            self._options.SetOption(SnoptSolver.id(), option, 0)
        self.clearance = TableClearance(clearance or ClearanceConfig(), scene=scene)
        self._program = _Program(plant, arm.racket_frame, self)
        self.p_WJ1, self.reach = self._reach()

    def _reach(self) -> tuple[np.ndarray, float]:
        """(J1's origin in W, the farthest the blade centre can be from it [m]): the clearance's
        bound on any point of the arm from J1's axis (TableClearance.reach: the rigid distances
        between the joints' origins, then to the blade's rim) less the blade's radius. J1's origin
        is fixed in the world. For the WAM the bound is attained (1.155 m; 20000 random postures
        inside the limits came within 0.2 mm of it)."""
        self.plant.SetPositions(self.context, np.zeros(7))
        j1 = arm_joints(self.plant, self.arm.wam)[0]
        return (j1.frame_on_child().CalcPoseInWorld(self.context).translation().copy(),
                float(self.clearance.reach[0]) - BLADE_RADIUS)

    def beyond_reach(self, p_WR, slack: float = 0.0) -> str:
        """'' if the blade centre can be within `slack` of p_WR (m) for some posture, else why not
        (`_reach`): no solve can succeed, and SNOPT takes 30 ms on average to fail such a hit
        (112 failures of 829 recorded solves, 48 of them beyond this bound)."""
        d = float(np.linalg.norm(np.asarray(p_WR, dtype=float) - self.p_WJ1))
        if d - slack <= self.reach:
            return ""
        return (f"the blade centre would be {d - slack:.3f} m from J1's origin, beyond the arm's "
                f"reach of {self.reach:.3f} m")

    # Kinematics helpers -------------------------------------------------------------------------
    def racket_pose(self, q) -> tuple[np.ndarray, np.ndarray]:
        """(p_WR, z_WR): blade centre and blade normal at posture q."""
        self.plant.SetPositions(self.context, np.asarray(q, dtype=float))
        X = self.arm.racket_frame.CalcPoseInWorld(self.context)
        return X.translation().copy(), X.rotation().matrix()[:, 2].copy()

    def racket_jacobian(self, q) -> np.ndarray:
        """J (3 x 7): the blade centre's translational velocity in W per joint velocity."""
        self.plant.SetPositions(self.context, np.asarray(q, dtype=float))
        return self.plant.CalcJacobianTranslationalVelocity(
            self.context, JacobianWrtVariable.kV, self.arm.racket_frame, np.zeros(3),
            self.plant.world_frame(), self.plant.world_frame())

    def joint_velocities(self, q, v_WRacket) -> np.ndarray:
        """The W-weighted least joint velocity that moves the blade centre at v_WRacket."""
        J = self.racket_jacobian(q)
        A = J @ self._Winv @ J.T
        return self._Winv @ J.T @ np.linalg.solve(A, np.asarray(v_WRacket, dtype=float))

    def bounded_joint_velocities(self, q, v_WRacket) -> np.ndarray | None:
        """The same least weighted joint velocity with |qd| <= the speed limits (a small QP), or
        None when no joint velocity inside the limits gives the racket that velocity. Used when the
        pseudo-inverse's answer exceeds a limit: the null space often has room to spare."""
        J = self.racket_jacobian(q)
        prog = MathematicalProgram()
        qd = prog.NewContinuousVariables(7, "qd")
        prog.AddQuadraticCost(2.0 * self.W_v, np.zeros(7), qd, is_convex=True)
        prog.AddLinearEqualityConstraint(J, np.asarray(v_WRacket, dtype=float), qd)
        prog.AddBoundingBoxConstraint(-self.v_max, self.v_max, qd)
        result = Solve(prog)
        if not result.is_success():
            return None
        x = result.GetSolution(qd)
        if np.max(np.abs(J @ x - v_WRacket)) > 1e-6 or np.any(np.abs(x) > self.v_max + 1e-6):
            return None
        return x

    def table_violation(self, q) -> str:
        """'' if every checked link point and the blade are clear of the table, else which one is
        not (planning/clearance.py)."""
        return self.clearance.violation(q)

    def iterate(self, p, n, W, q_com, q0, lo, hi) -> np.ndarray | None:
        """The thesis's IK (section 2.3.4, Eq. 2.7) from q0: each step moves to the posture of least
        comfort cost (q - q_com)^T W (q - q_com) on the constraints linearised at q (the racket
        centre at p, its normal along n: 5 equations in 7 joints), q += g - W^-1 A^T (A W^-1
        A^T)^-1 (c + A g) with g = q_com - q, c the constraints' error and A their Jacobian, which
        is Eq. 2.7's weighted pseudo-inverse step with the whole error as the task-space step. Its
        fixed point is the program's optimum with the tolerances closed to zero (W (q - q_com) in
        the range of A^T: the Lagrange condition). From a warm start near the answer (a re-plan's
        last hit) most solves settle in 3-6 steps, 0.4 ms against SNOPT's 2.5-5 ms (a hit moved by
        4 mm and 0.01 rad: 148 of 160 within 8 steps). Returns None, for SNOPT to solve, when q0
        is not near (IKConfig.near_position, near_angle), the steps do not settle to within a
        tenth of the tolerances in IKConfig.iterations, or the answer leaves [lo, hi]."""
        tol_p, tol_n = self.config.position_tolerance, self.config.normal_tolerance
        e1 = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
        e1 /= np.linalg.norm(e1)
        E = np.array([e1, np.cross(n, e1)])       # (2, 3): across the wanted normal
        w_inv = 1.0 / np.diag(W)
        q = np.asarray(q0, dtype=float).copy()
        world = self.plant.world_frame()
        for k in range(self.config.iterations + 1):
            self.plant.SetPositions(self.context, q)
            X = self.arm.racket_frame.CalcPoseInWorld(self.context)
            z = X.rotation().matrix()[:, 2]
            e_p = X.translation() - p
            if k == 0 and (np.max(np.abs(e_p)) > self.config.near_position
                           or z @ n < np.cos(self.config.near_angle)):
                return None
            c = np.concatenate([e_p, E @ z])
            if k > 0 and (np.abs(e_p).max() < 0.1 * tol_p and np.abs(c[3:]).max() < 0.1 * tol_n
                          and np.abs(dq).max() < 1e-3):
                break
            if k == self.config.iterations:
                return None
            J = self.plant.CalcJacobianSpatialVelocity(self.context, JacobianWrtVariable.kV,
                                                       self.arm.racket_frame, np.zeros(3), world,
                                                       world)
            # dz/dq = w x z = [z]x^T J_w (np.cross is slow on small arrays)
            Zt = np.array([[0.0, z[2], -z[1]], [-z[2], 0.0, z[0]], [z[1], -z[0], 0.0]])
            A = np.vstack([J[3:], E @ Zt @ J[:3]])
            g = q_com - q
            try:
                dq = g - w_inv * (A.T @ np.linalg.solve((A * w_inv) @ A.T, c + A @ g))
            except np.linalg.LinAlgError:   # a singular posture (Eq. 2.7's caveat): SNOPT's turn
                return None
            q = q + dq
        if z @ n <= 0.0 or np.any(q < lo - 1e-9) or np.any(q > hi + 1e-9):
            return None
        return q

    # The solve ----------------------------------------------------------------------------------
    def solve(self, p_WHit, n_WRacket, q_comfort, q_guess=None,
              v_WRacket=None, weights=None) -> IKResult:
        """Comfort-posture IK for the blade centre at p_WHit with normal n_WRacket.

        q_guess: warm start (the previous solution); the comfort posture when None.
        v_WRacket: when given, the hit's joint velocities are computed and checked too.
        weights: the comfort cost's per-joint weights for this solve (IKConfig.weights if None).
        """
        p = np.asarray(p_WHit, dtype=float)
        n = np.asarray(n_WRacket, dtype=float)
        if p.shape != (3,) or n.shape != (3,) or not np.all(np.isfinite(np.r_[p, n])):
            raise ConfigError(f"HittingIK.solve needs finite 3-vectors, got p={p!r}, n={n!r}")
        n = n / np.linalg.norm(n)
        q_com = np.asarray(q_comfort, dtype=float)
        W = self.W if weights is None else np.diag(np.asarray(weights, dtype=float))
        guess = q_com if q_guess is None else np.asarray(q_guess, dtype=float)
        guess = np.clip(guess, self.q_lo, self.q_hi)
        far = self.beyond_reach(p)
        if far:
            return IKResult(False, guess, far)
        q, failure = self._program.solve(p, n, W, q_com, guess)
        if failure:
            return IKResult(False, q, failure)
        result = self.check(q, p, n, v_WRacket)
        if not result.success or v_WRacket is None or self.config.runway_time <= 0.0:
            return result
        lo, hi = self.runway_bounds(result.q, result.qd)
        if np.all(lo <= result.q + 1e-9) and np.all(result.q <= hi + 1e-9):
            return result
        if np.any(lo > hi):
            k = int(np.argmax(lo - hi))
            return IKResult(False, result.q, f"joint {k + 1} has no room behind it to gather "
                            f"{result.qd[k]:.2f} rad/s", result.position_error,
                            result.normal_error, result.qd)
        q, failure = self._program.solve(p, n, W, q_com, np.clip(result.q, lo, hi), lo, hi)
        if failure:
            return IKResult(False, q, f"{failure} (with room behind the hitting angles)")
        result = self.check(q, p, n, v_WRacket)
        if not result.success:
            return result
        lo, hi = self.runway_bounds(result.q, result.qd)
        short = np.maximum(lo - result.q, result.q - hi)
        if np.any(short > 1e-6):
            k = int(np.argmax(short))
            return IKResult(False, result.q, f"joint {k + 1} lacks {short[k]:.3f} rad of room "
                            f"behind it to gather {result.qd[k]:.2f} rad/s",
                            result.position_error, result.normal_error, result.qd)
        return result

    def runway_bounds(self, q, qd) -> tuple[np.ndarray, np.ndarray]:
        """The joint bounds (lo, hi) that leave each joint 0.5 runway_time |qd| of room behind it
        (IKConfig.runway_time) on the side it moves away from."""
        need = 0.5 * self.config.runway_time * np.abs(qd)
        lo = np.where(qd > 0.0, self.q_lo + need, self.q_lo)
        hi = np.where(qd < 0.0, self.q_hi - need, self.q_hi)
        return lo, hi

    def solve_from(self, p_WHit, n_WRacket, q_comfort, guesses, v_WRacket=None,
                   weights=None) -> IKResult:
        """`solve` from each guess in turn until one succeeds (SNOPT is a local solver: a posture
        that one start misses another often finds). Returns the first success or the last failure."""
        result = None
        for guess in guesses:
            result = self.solve(p_WHit, n_WRacket, q_comfort, guess, v_WRacket, weights)
            if result.success:
                return result
        if result is None:
            raise ConfigError("HittingIK.solve_from needs at least one initial guess")
        return result

    def check(self, q, p_WHit, n_WRacket, v_WRacket=None) -> IKResult:
        """Accepts q only if it meets every constraint (module docstring); else says why."""
        p_WR, z_WR = self.racket_pose(q)
        e_p = float(np.max(np.abs(p_WR - p_WHit)))
        e_n = float(np.arccos(np.clip(z_WR @ n_WRacket, -1.0, 1.0)))
        tol_p, tol_n = self.config.position_tolerance, self.config.normal_tolerance
        if e_p > 1.01 * tol_p or e_n > 1.01 * tol_n:
            return IKResult(False, q, f"constraint violated: position {e_p:.4f} m, "
                            f"normal {e_n:.4f} rad", e_p, e_n)
        if np.any(q < self.q_lo - 1e-6) or np.any(q > self.q_hi + 1e-6):
            return IKResult(False, q, f"joint limits violated: {q}", e_p, e_n)
        clash = self.table_violation(q)
        if clash:
            return IKResult(False, q, clash, e_p, e_n)
        qd = np.zeros(7)
        if v_WRacket is not None:
            qd = self.joint_velocities(q, v_WRacket)
            if np.any(np.abs(qd) > self.v_max):
                bounded = self.bounded_joint_velocities(q, v_WRacket)
                if bounded is not None:
                    qd = bounded
            if np.any(np.abs(qd) > self.v_max):
                k = int(np.argmax(np.abs(qd) / self.v_max))
                return IKResult(False, q, f"joint {k + 1} speed {qd[k]:.2f} rad/s exceeds "
                                f"{self.v_max[k]:.2f}", e_p, e_n, qd)
        return IKResult(True, q, "", e_p, e_n, qd)
