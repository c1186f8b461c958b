"""One hit plan from a predicted hitting point: target (strategy) -> outgoing velocity, racket normal
and speed (hitting_point) -> stroke by region (strokes) -> comfort-posture IK and joint velocities (ik).

The IK puts the blade centre at x_hp - d n_rd, d = ball radius + half the blade's thickness, so that
the ball's surface touches the blade's face when its centre reaches x_hp, at t_hit.

If the strategy's target cannot be played (no return, or the IK refuses: typically a joint speed
limit), up to `target_attempts - 1` fresh draws of the strategy for the same ball are tried before the
ball is refused: a player aims elsewhere rather than let a reachable ball go. `HitPlanner.candidates`
yields one plan (or refusal) per draw, so that a caller with checks of its own (the stage machine's
hitting trajectory within the joint limits) takes the first it accepts (`first_acceptable`);
`HitPlanner.plan` takes the first that plans at all.

A plan is a `PlannedHit`, or a `Refusal` saying why the ball is let go (the point is off the hitting
plane, no return exists, IK infeasible, a joint would exceed its speed limit, a link would meet the
table). The IK starts from the previous solution (a re-plan) and, if SNOPT fails from there, from the
stroke's comfort posture and the other strokes' ones. The stage machine calls it when the hitting stage
starts and at each re-plan; the planner latency benchmark times it. `HitPlanner.limits` are the
joint limits it plans with, for the trajectories its plans are reached by.

Names: v_WHit is the ball's velocity at the hitting point before the hit (the predictor's output of
that name; the thesis's i), v_WOut the planned velocity after it (the thesis's o).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, replace

import numpy as np

from tabletennis.ball.model import BallModel
from tabletennis.errors import ConfigError, NoHitSolution
from tabletennis.planning.clearance import BLADE_THICKNESS
from tabletennis.planning.config import PlannerConfig
from tabletennis.planning.hitting_point import HitSolution, solve_hit
from tabletennis.planning.ik import HittingIK
from tabletennis.planning.strategy import StrategyKind, Target, UniformStrategy
from tabletennis.planning.strokes import STROKES, StrokeKind, stroke_for
from tabletennis.world.models import ArmLimits

#: Layout of `PlannedHit.as_vector()` (the stage machine's `planned_hit` output port).
PLANNED_HIT_LAYOUT = {
    "valid": slice(0, 1),        # 1.0 when a hit is planned
    "t_hit": slice(1, 2),        # absolute time of the planned impact [s]
    "q_hit": slice(2, 9),        # joint angles at the hit [rad]
    "qd_hit": slice(9, 16),      # joint velocities at the hit [rad/s]
    "p_WHit": slice(16, 19),     # virtual hitting point x_hp [m]
    "v_WRacket": slice(19, 22),  # racket centre velocity at the hit [m/s]
    "n_WRacket": slice(22, 25),  # racket normal n_rd
    "v_WOut": slice(25, 28),     # planned outgoing ball velocity o [m/s]
    "p_WTarget": slice(28, 31),  # target on the opponent's court [m]
    "z_net": slice(31, 32),      # planned net-crossing height [m]
    "stroke": slice(32, 33),     # StrokeKind value
    "ball_index": slice(33, 34), # the strategy's draw index of this ball
}
PLANNED_HIT_SIZE = 34



@dataclass(frozen=True)
class PlannedHit:
    t_hit: float
    p_WHit: np.ndarray
    v_WHit: np.ndarray
    q_hit: np.ndarray
    qd_hit: np.ndarray
    v_WRacket: np.ndarray
    n_WRacket: np.ndarray
    v_WOut: np.ndarray
    target: Target
    stroke: StrokeKind
    ball_index: int
    # How it was planned, for a re-plan to start from: the hitting-point solve's solution (warm
    # start), and the IK's comfort posture and weights (None: the stroke's comfort, IKConfig.weights).
    solution: HitSolution | None = None
    comfort: np.ndarray | None = None
    weights: np.ndarray | None = None

    def __deepcopy__(self, memo) -> "PlannedHit":
        return self   # immutable by convention (see stage_machine.Plan)

    def as_vector(self) -> np.ndarray:
        out = np.zeros(PLANNED_HIT_SIZE)
        L = PLANNED_HIT_LAYOUT
        out[L["valid"]] = 1.0
        out[L["t_hit"]] = self.t_hit
        out[L["q_hit"]] = self.q_hit
        out[L["qd_hit"]] = self.qd_hit
        out[L["p_WHit"]] = self.p_WHit
        out[L["v_WRacket"]] = self.v_WRacket
        out[L["n_WRacket"]] = self.n_WRacket
        out[L["v_WOut"]] = self.v_WOut
        out[L["p_WTarget"]] = self.target.p_WTarget
        out[L["z_net"]] = self.target.z_net
        out[L["stroke"]] = float(self.stroke)
        out[L["ball_index"]] = float(self.ball_index)
        return out


def same_target(a: Target, b: Target) -> bool:
    """Whether two strategy draws aim at the same point over the same net height."""
    return bool(np.array_equal(a.p_WTarget, b.p_WTarget) and a.z_net == b.z_net)


def distinct_targets(strategy, ball_index: int, attempts: int,
                     first: Target | None = None) -> Iterator[Target]:
    """The strategy's first `attempts` draws for a ball, a target already drawn left out (the same
    target plans the same again; with 18 targets x net heights, repeats are common); `first`
    before them all (a stroke's re-plan keeps its target while it can)."""
    drawn: list[Target] = []
    if first is not None:
        drawn.append(first)
        yield first
    for attempt in range(attempts):
        target = strategy.choose(ball_index, attempt)
        if not any(same_target(target, o) for o in drawn):
            drawn.append(target)
            yield target


def restart_guesses(kind: StrokeKind) -> list[np.ndarray]:
    """IK starts for a stroke: its comfort posture, then the other strokes' comfort postures."""
    return [STROKES[kind].comfort] + [s.comfort for k, s in STROKES.items() if k is not kind]


@dataclass(frozen=True)
class Refusal:
    reason: str
    solution: HitSolution | None = None   # the hit's solve, when it was the IK that refused


def first_acceptable(candidates: Iterable["PlannedHit | Refusal"],
                     check: Callable[["PlannedHit"], str] | None = None) -> "PlannedHit | Refusal":
    """The first candidate that planned and passes `check` ('' accepts, else the reason not to), or a
    Refusal joining the distinct reasons of all of them."""
    reasons = []
    for planned in candidates:
        if isinstance(planned, PlannedHit):
            why = check(planned) if check is not None else ""
            if not why:
                return planned
            planned = Refusal(why)
        reasons.append(planned.reason)
    if not reasons:
        raise ConfigError("first_acceptable: no candidates to choose from")
    return Refusal(" / ".join(reasons) if len(set(reasons)) > 1 else reasons[0])


class HitPlanner:
    """Holds the solvers (built once); planning itself keeps no state between calls.

    Parameters
    ----------
    config : PlannerConfig
    model : BallModel
        The scenario's ball model (the world's): the returns are solved with the world's physics.
    strategy : optional
        Anything with `choose(index, attempt) -> Target`; the uniform strategy of config.strategy
        when None (a config whose strategy is the learned one needs it built and passed here:
        players/strategy.py).
    """

    def __init__(self, config: PlannerConfig, *, model: BallModel, strategy=None):
        if not isinstance(config, PlannerConfig):
            raise ConfigError(f"HitPlanner needs a PlannerConfig, got {config!r}")
        if not isinstance(model, BallModel):
            raise ConfigError(f"HitPlanner needs the scenario's BallModel, got {model!r}")
        self.config = config
        self.model = model
        self.ik = HittingIK(config.ik, scene=model.scene, clearance=config.clearance)
        self._runway_ik = None   # built on first use (`runway_plan`)
        if strategy is None and config.strategy.kind is not StrategyKind.UNIFORM:
            raise ConfigError(f"HitPlanner: planner.strategy.kind {config.strategy.kind.value!r} "
                              f"is built outside planning (players.strategy.scenario_strategy) "
                              f"and passed as strategy=")
        self.strategy = (strategy if strategy is not None
                         else UniformStrategy(config.strategy, scene=model.scene))
        self.plane = config.plane
        self.hit_config = config.hit
        self.target_attempts = config.target_attempts
        # Ball radius + half the blade's thickness.
        self.contact_distance = self.model.ball.radius + 0.5 * BLADE_THICKNESS

    @property
    def limits(self) -> ArmLimits:
        """The joint limits the planner plans with (positions shrunk by IKConfig.limit_margin)."""
        return self.ik.limits

    def candidates(self, t_hit: float, p_WHit, v_WHit, ball_index: int,
                   q_guess=None, stroke: StrokeKind | None = None, near=None,
                   window: bool = True, branches: bool = False,
                   target: Target | None = None, attempts: int | None = None,
                   runway: float | None = None, warm: PlannedHit | None = None
                   ) -> Iterator[PlannedHit | Refusal]:
        """One plan or refusal per strategy draw for the ball's prediction (at most
        target_attempts; a single refusal when the prediction itself cannot be played). stroke:
        the stroke already chosen for this ball (kept near its region, strokes.stroke_for). near:
        where the arm is; after each draw's comfort-posture plan, the same hit with the IK pulled
        towards there instead (each joint weighted by its travel time, 1 / v_max^2): the least
        motion to the hit, for a caller whose check the first refused. window: refuse a crossing
        outside the hitting plane's accepted area (HittingPlaneConfig.x_range, z_range); False for
        the re-plan of a stroke under way, which follows its ball wherever the arm can reach it.
        branches: then the same hit with the IK started from each other stroke's comfort posture
        (`branch_plans`). target: tried before the draws (a re-plan's own; in a 200-serve
        biomimetic run with 8 draws a ball, re-plans that walked the draws up to the stroke's
        own on every 60 Hz frame made a serve take up to 11 s). attempts: the number of draws
        after it (PlannerConfig.target_attempts if None; 0: `target` alone). runway: passed to
        `branch_plans`. warm: the plan being re-planned; the draw of its target starts its
        hitting-point solve from warm's (`plan_for`)."""
        p = np.asarray(p_WHit, dtype=float)
        v = np.asarray(v_WHit, dtype=float)
        if not (np.all(np.isfinite(p)) and np.all(np.isfinite(v)) and np.isfinite(t_hit)):
            yield Refusal(f"non-finite prediction p={p}, v={v}, t_hit={t_hit}")
            return
        if window and not self.plane.contains(p):
            yield Refusal(f"hitting point {np.round(p, 3)} is outside the hitting plane's "
                          f"x {self.plane.x_range}, z {self.plane.z_range}")
            return
        for target in distinct_targets(self.strategy, ball_index,
                                       self.target_attempts if attempts is None else attempts,
                                       first=target):
            planned = self.plan_for(target, t_hit, p, v, ball_index, q_guess, stroke=stroke,
                                    warm=warm)
            yield planned
            if near is not None and planned.solution is not None:
                yield self.plan_for(target, t_hit, p, v, ball_index, near, comfort=near,
                                    weights=1.0 / self.limits.v_max ** 2,
                                    solution=planned.solution, starts=1, stroke=stroke)
            if branches and isinstance(planned, PlannedHit):
                yield from self.branch_plans(planned, runway)

    def branch_plans(self, planned: PlannedHit, runway: float | None = None
                     ) -> Iterator[PlannedHit]:
        """The same hit (target, solve, the stroke's comfort cost) with the IK started from each
        other stroke's comfort posture instead: the arm's other branches, the postures a local
        solver from the stroke's own start never finds. Only those that differ from `planned`.
        A far-left ball (x = 0.89 m) met with the forehand's shoulder turn needs J1 to turn 1.1 rad
        from the central waiting posture against the backhand's 1.5 rad: 0.46 s against 0.64 s at
        its speed limit (serve 60 of the biomimetic runs, 0.73 s from the first prediction).
        runway: last, the hit with that much run-up room behind its angles (`runway_plan`)."""
        found = [planned.q_hit]
        for kind, other in STROKES.items():
            if kind is planned.stroke:
                continue
            alt = self.plan_for(planned.target, planned.t_hit, planned.p_WHit, planned.v_WHit,
                                planned.ball_index, other.comfort, solution=planned.solution,
                                starts=1, stroke=planned.stroke)
            if isinstance(alt, PlannedHit) and not any(
                    np.allclose(alt.q_hit, q, atol=0.05) for q in found):
                found.append(alt.q_hit)
                yield alt
        alt = self.runway_plan(planned, runway) if runway else None
        if alt is not None:
            yield alt

    def runway_plan(self, planned: PlannedHit, runway: float) -> PlannedHit | None:
        """The same hit with the IK's runway_time raised to `runway` [s] (room for a run-up from
        rest over that long behind every hitting angle), if that finds a posture other than
        `planned`'s; else None. For a stroke that runs up from a backswing at rest over its whole
        hitting stage: a backswing clipped at a joint limit made the hitting quintic swing past the
        limit to gather its speed (J6, most of the 16 biomimetic serves of a 1000-serve run refused
        for a position limit that the fixed-plane audit found reachable). Tried after the others:
        asked of every hit, the room pulled many postures away from the arm (J1 too slow)."""
        if runway <= self.config.ik.runway_time:
            return None
        if self._runway_ik is None or self._runway_ik.config.runway_time != runway:
            self._runway_ik = HittingIK(replace(self.config.ik, runway_time=runway),
                                        scene=self.model.scene, clearance=self.config.clearance)
        alt = self.plan_for(planned.target, planned.t_hit, planned.p_WHit, planned.v_WHit,
                            planned.ball_index, planned.q_hit, solution=planned.solution,
                            stroke=planned.stroke, ik=self._runway_ik)
        if isinstance(alt, PlannedHit) and not np.allclose(alt.q_hit, planned.q_hit, atol=0.01):
            return alt
        return None

    def plan(self, t_hit: float, p_WHit, v_WHit, ball_index: int,
             q_guess=None, stroke: StrokeKind | None = None) -> PlannedHit | Refusal:
        """The first strategy draw that can be played, or why none can."""
        return first_acceptable(self.candidates(t_hit, p_WHit, v_WHit, ball_index, q_guess,
                                                stroke))

    def plan_for(self, target: Target, t_hit: float, p: np.ndarray, v: np.ndarray,
                 ball_index: int, q_guess=None, comfort=None,
                 weights=None, warm: PlannedHit | None = None,
                 solution: HitSolution | None = None,
                 starts: int | None = None,
                 stroke: StrokeKind | None = None,
                 ik: HittingIK | None = None) -> PlannedHit | Refusal:
        """The hit of one target for the ball at p with velocity v at t_hit (no hitting-plane
        check: a player that chooses its own hitting point calls this). comfort: the posture the
        IK's cost pulls towards (the stroke's comfort posture if None; the adaptive player passes
        where the arm is, for the least motion to the hit); weights: the IK cost's weights then.
        warm: a plan from a nearby hitting point; its hitting-point solve starts this one's when it
        aimed at the same target. solution: this very hit's solve, done already (another comfort
        posture for the same ball and target). starts: at most this many IK starts (q_guess, then
        the strokes' comfort postures; all if None). ik: the IK to solve with (the planner's
        if None)."""
        # The blade centre sits within the contact distance of p whatever the return's normal:
        # a ball beyond that of the arm's reach is refused before its return is solved.
        far = (ik or self.ik).beyond_reach(p, slack=self.contact_distance)
        if far:
            return Refusal(f"IK refused: {far}", solution)
        if solution is not None:
            sol = solution
        else:
            start = (warm.solution if warm is not None and same_target(warm.target, target)
                     else None)
            try:
                sol = solve_hit(p, v, target, self.model, self.hit_config, warm=start)
            except NoHitSolution as e:
                return Refusal(f"no return: {e}")
        stroke = stroke_for(p, prefer=stroke)
        # The blade centre sits behind the ball's centre by the contact distance, so that the ball
        # touches the blade's face as its centre reaches x_hp (at t_hit).
        p_WRacket = p - self.contact_distance * sol.n_WRacket
        guesses = ([] if q_guess is None else [q_guess]) + restart_guesses(stroke.kind)
        guesses = guesses[:starts] if starts else guesses
        comfort = stroke.comfort if comfort is None else np.asarray(comfort, dtype=float)
        r = (ik or self.ik).solve_from(p_WRacket, sol.n_WRacket, comfort, guesses,
                               v_WRacket=sol.v_WRacket, weights=weights)
        if not r.success:
            return Refusal(f"IK refused: {r.reason}", sol)
        return PlannedHit(float(t_hit), p.copy(), v.copy(), r.q.copy(), r.qd.copy(),
                          sol.v_WRacket.copy(), sol.n_WRacket.copy(), sol.v_WOut.copy(), target,
                          stroke.kind, int(ball_index), solution=sol,
                          comfort=None if comfort is stroke.comfort else comfort,
                          weights=None if weights is None else np.asarray(weights, dtype=float))
