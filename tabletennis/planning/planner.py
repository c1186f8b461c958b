"""One hit plan from a predicted hitting point: target (strategy) -> outgoing velocity, racket normal
and speed (hitting_point) -> stroke by region (strokes) -> comfort-posture IK and joint velocities (ik).

The IK puts the blade centre at x_hp - d n_rd, d = ball radius + half the blade's thickness, so that
the ball's surface touches the blade's face when its centre reaches x_hp, at t_hit.

If the strategy's target cannot be played (no return, or the IK refuses: typically a joint speed
limit), up to `target_attempts - 1` fresh draws of the strategy for the same ball are tried before the
ball is refused: a player aims elsewhere rather than let a reachable ball go.

`HitPlanner.plan` returns a `PlannedHit`, or a `Refusal` saying why the ball is let go (the point is off
the hitting plane, no return exists, IK infeasible, a joint would exceed its speed limit, a link would
meet the table). The IK starts from the previous solution (a re-plan) and, if SNOPT fails from there,
from the stroke's comfort posture and the other strokes' ones. The stage machine calls it when the hitting stage starts and at each re-plan; the
planner latency benchmark times it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tabletennis.ball.model import BallModel
from tabletennis.errors import ConfigError
from tabletennis.frames import HittingPlaneConfig
from tabletennis.planning.hitting_point import HitConfig, NoHitSolution, solve_hit
from tabletennis.planning.ik import HittingIK
from tabletennis.planning.strategy import Target, UniformStrategy
from tabletennis.planning.strokes import STROKES, StrokeKind, stroke_for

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

#: Thickness of the racket's blade, rubbers included [m]: models/racket.sdf's blade_collision
#: (tests/planning/test_closed_loop.py checks it against the world's blade).
BLADE_THICKNESS = 0.010


@dataclass(frozen=True)
class PlannedHit:
    t_hit: float
    p_WHit: np.ndarray
    v_WIn: np.ndarray
    q_hit: np.ndarray
    qd_hit: np.ndarray
    v_WRacket: np.ndarray
    n_WRacket: np.ndarray
    v_WOut: np.ndarray
    target: Target
    stroke: StrokeKind
    ball_index: int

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


def restart_guesses(kind: StrokeKind) -> list[np.ndarray]:
    """IK starts for a stroke: its comfort posture, then the other strokes' comfort postures."""
    return [STROKES[kind].comfort] + [s.comfort for k, s in STROKES.items() if k is not kind]


@dataclass(frozen=True)
class Refusal:
    reason: str


class HitPlanner:
    """Holds the solvers (built once); `plan` itself keeps no state between calls."""

    def __init__(self, *, model: BallModel | None = None, ik: HittingIK | None = None,
                 strategy: UniformStrategy | None = None, plane: HittingPlaneConfig | None = None,
                 hit_config: HitConfig | None = None, contact_distance: float | None = None,
                 target_attempts: int = 3):
        self.model = model or BallModel()
        self.ik = ik or HittingIK(scene=self.model.scene)
        self.strategy = strategy or UniformStrategy(scene=self.model.scene)
        self.plane = plane or HittingPlaneConfig()
        self.hit_config = hit_config or HitConfig()
        if target_attempts < 1:
            raise ConfigError(f"HitPlanner.target_attempts must be at least 1, got {target_attempts}")
        self.target_attempts = int(target_attempts)
        # Ball radius + half the blade's thickness.
        self.contact_distance = (self.model.ball.radius + 0.5 * BLADE_THICKNESS
                                 if contact_distance is None else float(contact_distance))

    def plan(self, t_hit: float, p_WHit, v_WIn, ball_index: int,
             q_guess=None, accept=None) -> PlannedHit | Refusal:
        """The hit for the ball's prediction, or why not.

        accept: optional callable PlannedHit -> str, '' to accept the plan, else the reason to try the
        next target (the stage machine checks its hitting trajectory's joint speeds with it)."""
        p = np.asarray(p_WHit, dtype=float)
        i = np.asarray(v_WIn, dtype=float)
        if not (np.all(np.isfinite(p)) and np.all(np.isfinite(i)) and np.isfinite(t_hit)):
            return Refusal(f"non-finite prediction p={p}, v={i}, t_hit={t_hit}")
        if not self.plane.contains(p):
            return Refusal(f"hitting point {np.round(p, 3)} is outside the hitting plane's "
                           f"x {self.plane.x_range}, z {self.plane.z_range}")
        reasons = []
        for attempt in range(self.target_attempts):
            planned = self._plan_for(self.strategy.choose(ball_index, attempt), t_hit, p, i,
                                     ball_index, q_guess)
            if isinstance(planned, PlannedHit):
                why = accept(planned) if accept is not None else ""
                if not why:
                    return planned
                planned = Refusal(why)
            reasons.append(planned.reason)
        return Refusal(" / ".join(reasons) if len(set(reasons)) > 1 else reasons[0])

    def _plan_for(self, target: Target, t_hit: float, p: np.ndarray, i: np.ndarray,
                  ball_index: int, q_guess) -> PlannedHit | Refusal:
        try:
            sol = solve_hit(p, i, target, self.model, self.hit_config)
        except NoHitSolution as e:
            return Refusal(f"no return: {e}")
        stroke = stroke_for(p)
        # The blade centre sits behind the ball's centre by the contact distance, so that the ball
        # touches the blade's face as its centre reaches x_hp (at t_hit).
        p_WRacket = p - self.contact_distance * sol.n_WRacket
        guesses = ([] if q_guess is None else [q_guess]) + restart_guesses(stroke.kind)
        r = self.ik.solve_from(p_WRacket, sol.n_WRacket, stroke.comfort, guesses,
                               v_WRacket=sol.v_WRacket)
        if not r.success:
            return Refusal(f"IK refused: {r.reason}")
        return PlannedHit(float(t_hit), p.copy(), i.copy(), r.q.copy(), r.qd.copy(),
                          sol.v_WRacket.copy(), sol.n_WRacket.copy(), sol.v_WOut.copy(), target,
                          stroke.kind, int(ball_index))
