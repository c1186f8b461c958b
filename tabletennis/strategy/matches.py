"""The match simulator: two simulated players on the project's ball model, rallies scored by the rules,
and the subject's strokes recorded as rally data (thesis section 4.3.1's design, in simulation).

A stroke: the striker meets the ball at his hitting point, looks at the state (the ball's bounce on his
court, his and the opponent's racket hands, the opponent's velocity), scores every feasible candidate
(a bounce point of a grid on the far court x a launch elevation of the FlightTable, features of
features.py) by his reward and draws one by a softmax; the launch velocity gets noise that grows
with how stretched he was (and on his backhand, for the opponent); `ballistics.fly_stroke` flies it
through table, net and floor with the reference ball model. The verdict (scoring.judge_return) and
the receiver's reach (Skill.return_chance on the time he needs to get his racket there) decide the
rally. Every decision is seeded: same config and seed, same data.

The subject plays from the near end (the world frame is his frame); the opponent's strokes are chosen
in his own frame, the world turned by 180 degrees about the vertical through the table's centre.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from tabletennis.config import require_positive
from tabletennis.errors import ConfigError
from tabletennis.strategy import data as rd
from tabletennis.strategy.ballistics import BallisticsConfig, FlightTable, Geometry, fly_stroke
from tabletennis.strategy.features import FeatureConfig, bounce_angles, stroke_features
from tabletennis.strategy.players import PlayerConfig, Roster, softmax_choice
from tabletennis.strategy.scoring import (OPPONENT, PLAYER, Scoreboard, ScoringConfig, Verdict,
                                          judge_return)

CONDITIONS = rd.CONDITIONS


@dataclass(frozen=True)
class MatchConfig:
    """The simulated study. Units: metres, seconds.

    targets_x: lateral bounce points a striker considers; targets_depth: depths beyond the net
    (court l). elevation_stride: use every n-th elevation row of the FlightTable as candidates;
    min_net_clearance, max_net_clearance: a candidate's centre crosses the net's plane between these
    heights above a ball resting on the net's top (a safety margin; no lobs).
    hit_behind: the hitting plane's distance behind the striker's end line. serve_point: (x, height
    above the table, distance behind the end line) of a serve's hit, in the server's frame.
    cooperative_rallies: rallies of a cooperative session (condition 1, not scored); max_strokes: a
    rally longer than this is replayed (scored games) or ends undecided (cooperative); max_lets:
    lets in a row after which the rally counts as undecided (and is replayed in a scored game).
    """

    seed: int = 0
    scoring: ScoringConfig = field(default_factory=ScoringConfig)
    ballistics: BallisticsConfig = field(default_factory=BallisticsConfig)
    features: FeatureConfig = field(default_factory=FeatureConfig)
    targets_x: tuple[float, ...] = (-0.55, -0.275, 0.0, 0.275, 0.55)
    targets_depth: tuple[float, ...] = (0.3, 0.6, 0.9, 1.15)
    min_net_clearance: float = 0.03
    max_net_clearance: float = 0.3
    elevation_stride: int = 1
    hit_behind: float = 0.2
    serve_point: tuple[float, float, float] = (-0.25, 0.2, 0.1)
    cooperative_rallies: int = 20
    max_strokes: int = 30
    max_lets: int = 3

    def __post_init__(self) -> None:
        require_positive("MatchConfig", elevation_stride=self.elevation_stride,
                         max_net_clearance=self.max_net_clearance,
                         min_net_clearance=self.min_net_clearance,
                         hit_behind=self.hit_behind, cooperative_rallies=self.cooperative_rallies,
                         max_strokes=self.max_strokes, max_lets=self.max_lets)
        if not self.targets_x or not self.targets_depth:
            raise ConfigError("MatchConfig.targets_x and targets_depth need at least one value")


def to_near(p: np.ndarray, y_net: float) -> np.ndarray:
    """A far player's frame <-> the world: the half turn (x, y) -> (-x, 2 y_net - y) about the
    table's centre; an involution. p (..., 2) or (..., 3) positions."""
    q = np.array(p, dtype=float)
    q[..., 0] = -q[..., 0]
    q[..., 1] = 2.0 * y_net - q[..., 1]
    return q


def turn_vector(v: np.ndarray) -> np.ndarray:
    """The half turn on velocities: (vx, vy) -> (-vx, -vy)."""
    q = np.array(v, dtype=float)
    q[..., 0] = -q[..., 0]
    q[..., 1] = -q[..., 1]
    return q


@dataclass
class _Side:
    """One player in the rally, in the world frame: near (the subject) or far (the opponent)."""

    player: PlayerConfig
    near: bool
    home: np.ndarray                 # (2,) world
    t_hit: float = -1e9
    p_hit: np.ndarray | None = None  # (2,) world; None: at home
    stretch: float = 0.0

    def hand(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """The racket hand's (x, y) and velocity at t (first-order return to home after a hit)."""
        if self.p_hit is None:
            return self.home.copy(), np.zeros(2)
        tau = self.player.skill.recovery
        e = math.exp(-max(0.0, t - self.t_hit) / tau)
        d = self.p_hit - self.home
        return self.home + d * e, -d * e / tau


@dataclass(frozen=True)
class RallyResult:
    server: int
    winner: int | None       # PLAYER, OPPONENT, or None (undecided)
    strokes: int             # by both players
    lets: int


@dataclass
class GameRecord:
    player: str
    condition: str
    game: int
    rallies: list[RallyResult] = field(default_factory=list)
    board: Scoreboard | None = None       # None for the cooperative session

    @property
    def score(self) -> tuple[int, int]:
        """Points won (subject, opponent) over the game (the thesis's "5:33")."""
        if self.board is not None:
            return tuple(self.board.totals)
        won = sum(r.winner == PLAYER for r in self.rallies)
        return won, sum(r.winner == OPPONENT for r in self.rallies)


@dataclass
class Study:
    """The simulated study: every game and the subjects' strokes."""

    data: rd.RallyData
    games: list[GameRecord]

    def game(self, player: str, condition: str) -> GameRecord:
        for g in self.games:
            if g.player == player and g.condition == condition:
                return g
        raise ConfigError(f"no game of {player!r} under {condition!r}")


class MatchSimulator:
    """Plays games between a subject and the fixed opponent (see the module docstring)."""

    def __init__(self, config: MatchConfig | None = None):
        self.config = config or MatchConfig()
        self.table = FlightTable.build(self.config.ballistics)
        self.geo = Geometry.make()
        g = self.geo
        self.targets = np.array([(x, g.y_net - d) for d in self.config.targets_depth
                                 for x in self.config.targets_x])
        self.rows_k = np.arange(0, len(self.table.elevations), self.config.elevation_stride)

    # One stroke -------------------------------------------------------------------------------
    def choose(self, player: PlayerConfig, cooperative: bool, p_hit: np.ndarray,
               p_opp: np.ndarray, v_opp: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """The striker's launch velocity (3,) in his own (near) frame: a softmax draw over the
        feasible candidates by his reward, before execution noise."""
        lo, hi = self.table.drops[0], self.table.drops[-1]
        p_plan = np.array(p_hit, dtype=float)       # a ball met outside the lookup's heights is
        p_plan[2] = np.clip(p_plan[2], self.geo.z_land + lo + 1e-9, self.geo.z_land + hi - 1e-9)
        c = self.table.solve(p_plan, self.targets)  # planned as if from the nearest height in it
        clear = c.z_net - (self.geo.net_top_z + self.geo.ball_radius)
        feas = (c.feasible & (clear >= self.config.min_net_clearance)
                & (clear <= self.config.max_net_clearance))[:, self.rows_k]
        ci, kj = np.nonzero(feas)
        if len(ci) == 0:      # nothing lands from here: a high ball towards the far court's centre
            d = np.array([0.0, self.geo.y_net - 0.7]) - p_hit[:2]
            u = d / np.linalg.norm(d)
            return 6.0 * np.array([0.8 * u[0], 0.8 * u[1], 0.6])
        k = self.rows_k[kj]
        p_b = self.targets[ci]
        d = p_b - p_hit[None, :2]
        alpha_y = np.arctan2(d[:, 0], -d[:, 1])
        F = stroke_features(p_b, c.speed_land[ci, k], alpha_y, c.alpha_z_land[ci, k], p_opp,
                            v_opp, None, self.config.features)
        r = F @ player.reward(cooperative)
        i = softmax_choice(r, player.skill.rationality, rng)
        return c.v_launch[ci[i], k[i]]

    @staticmethod
    def execute(v: np.ndarray, scale: float, player: PlayerConfig,
                rng: np.random.Generator) -> np.ndarray:
        """The launch velocity with execution noise (speed relative, elevation and azimuth absolute,
        every std multiplied by `scale`)."""
        s = player.skill
        speed = float(np.linalg.norm(v))
        h = math.hypot(v[0], v[1])
        el = math.atan2(v[2], h) + rng.normal(0.0, s.elevation_noise * scale)
        az = math.atan2(v[0], v[1]) + rng.normal(0.0, s.direction_noise * scale)
        speed *= max(0.2, 1.0 + rng.normal(0.0, s.speed_noise * scale))
        return speed * np.array([math.cos(el) * math.sin(az), math.cos(el) * math.cos(az),
                                 math.sin(el)])

    # One rally ----------------------------------------------------------------------------------
    def rally(self, subject: PlayerConfig, opponent: PlayerConfig, condition: str, server: int,
              rng: np.random.Generator) -> tuple[RallyResult, list[dict]]:
        """Plays one rally (replaying lets); returns its result and the subject's stroke rows."""
        lets = 0
        while True:
            result, rows, let = self._rally_once(subject, opponent, condition, server, rng)
            if not let:
                return RallyResult(server, result[0], result[1], lets), rows
            lets += 1
            if lets >= self.config.max_lets:   # undecided: the game plays the rally again
                return RallyResult(server, None, result[1], lets), []

    def _rally_once(self, subject, opponent, condition, server, rng):
        cfg, g = self.config, self.geo
        sides = [_Side(subject, True, np.array(subject.home, float)),
                 _Side(opponent, False, to_near(np.array(opponent.home, float), g.y_net))]
        coop = {PLAYER: condition == "cooperative", OPPONENT: condition != "competitive"}
        sx, sh, sb = cfg.serve_point
        hitter = server
        p_hit_n = np.array([sx, g.y_near_end + sb, g.table_top_z + sh])  # hitter's frame
        t = 0.0
        incoming = None           # (p_bounce (3,), v_before (3,)) in the hitter's frame
        rows: list[dict] = []
        for n in range(cfg.max_strokes):
            me, other = sides[hitter], sides[1 - hitter]
            p_opp, v_opp = other.hand(t)
            if not me.near:
                p_opp, v_opp = to_near(p_opp, g.y_net), turn_vector(v_opp)
            v = self.choose(me.player, coop[hitter], p_hit_n, p_opp, v_opp, rng)
            scale = 1.0 + me.player.skill.pressure * me.stretch
            if p_hit_n[0] > me.player.home[0]:      # the near player's left: his backhand
                scale += me.player.skill.backhand_noise
            v = self.execute(v, scale, me.player, rng)
            p_w = p_hit_n if me.near else to_near(p_hit_n, g.y_net)
            v_w = v if me.near else turn_vector(v)
            y_recv = (g.y_far_end - cfg.hit_behind) if me.near else (g.y_near_end + cfg.hit_behind)
            fl = fly_stroke(t, p_w, v_w, y_recv, cfg.ballistics)
            verdict = judge_return([b.surface for b in fl.bounces], [b.p[1] for b in fl.bounces],
                                   y_net=g.y_net, striker_near=me.near, serve=(n == 0))
            if hitter == PLAYER:
                rows.append(self._row(n == 0, server, p_hit_n, incoming, p_opp, v_opp, fl))
            if verdict is Verdict.LET:
                return (None, n + 1), rows, True
            if verdict is Verdict.FAULT or fl.reach_t is None:
                return self._end(rows, 1 - hitter, n + 1)
            me.t_hit, me.p_hit = t, p_hit_n[:2].copy() if me.near else to_near(p_hit_n[:2], g.y_net)
            # The receiver: can he get his racket to the ball in time?
            sk = other.player.skill
            p_r, _ = other.hand(t + sk.reaction)
            dist = float(np.linalg.norm(fl.reach_p[:2] - p_r))
            need = sk.reaction + max(0.0, dist - sk.reach) / sk.move_speed
            stretch = need / max(1e-3, fl.reach_t - t)
            if rng.random() >= sk.return_chance(stretch, float(np.linalg.norm(fl.reach_v))):
                return self._end(rows, hitter, n + 1)
            good = next(b for b in fl.bounces if b.surface == "table")
            other.stretch = stretch
            hitter, t = 1 - hitter, fl.reach_t
            p_reach = fl.reach_p.copy()
            p_reach[2] = max(p_reach[2], g.z_land + 0.02)
            if sides[hitter].near:
                p_hit_n, incoming = p_reach, (good.p, good.v)
            else:
                p_hit_n = to_near(p_reach, g.y_net)
                incoming = (to_near(good.p, g.y_net), turn_vector(good.v))
        return (None, cfg.max_strokes), rows, False

    @staticmethod
    def _end(rows, winner, strokes):
        if rows:
            rows[-1]["outcome"] = "win" if winner == PLAYER else "loss"
        return (winner, strokes), rows, False

    def _row(self, serve, server, p_hit, incoming, p_opp, v_opp, fl) -> dict:
        """The subject's stroke as a data row (world frame = the subject's frame)."""
        if serve or incoming is None:
            ball, ball_speed, apy, apz = p_hit[:2], 0.0, 0.0, 0.0
        else:
            pb, vb = incoming
            ay, az = bounce_angles(turn_vector(vb)[None, :])
            ball, ball_speed, apy, apz = pb[:2], float(np.linalg.norm(vb)), ay[0], az[0]
        first = [b for b in fl.bounces if b.surface == "table"] or list(fl.bounces)
        if first:
            p_obs, v_obs = first[0].p, first[0].v
        elif fl.reach_p is not None:
            p_obs, v_obs = fl.reach_p, fl.reach_v
        else:
            p_obs, v_obs = p_hit, np.zeros(3)
        oy, oz = bounce_angles(v_obs[None, :])
        return {"server": "player" if server == PLAYER else "opponent",
                "ball_x": float(ball[0]), "ball_y": float(ball[1]), "ball_speed": ball_speed,
                "alpha_py": float(apy), "alpha_pz": float(apz),
                "player_x": float(p_hit[0]), "player_y": float(p_hit[1]),
                "opponent_x": float(p_opp[0]), "opponent_y": float(p_opp[1]),
                "opponent_vx": float(v_opp[0]), "opponent_vy": float(v_opp[1]),
                "target_x": float(p_obs[0]), "target_y": float(p_obs[1]),
                "speed": float(np.linalg.norm(v_obs)), "alpha_oy": float(oy[0]),
                "alpha_oz": float(oz[0]), "outcome": ""}

    # Games --------------------------------------------------------------------------------------
    def game(self, subject: PlayerConfig, opponent: PlayerConfig, condition: str,
             game_index: int = 0, seed: int | None = None) -> tuple[GameRecord, list[dict]]:
        """One game under `condition` (competitive / nice: scored, best of five; cooperative: a
        session of cooperative_rallies rallies, service changing every two)."""
        if condition not in CONDITIONS:
            raise ConfigError(f"condition must be one of {CONDITIONS}, got {condition!r}")
        seed = self.config.seed if seed is None else seed
        rng = np.random.default_rng([seed, game_index, CONDITIONS.index(condition)]
                                    + [ord(ch) for ch in subject.name])
        record = GameRecord(subject.name, condition, game_index)
        rows: list[dict] = []
        board = Scoreboard(self.config.scoring) if condition != "cooperative" else None
        record.board = board
        r = 0
        while (board is not None and not board.over) or (
                board is None and r < self.config.cooperative_rallies):
            server = board.server() if board is not None else (r // 2) % 2
            res, rally_rows = self.rally(subject, opponent, condition, server, rng)
            if board is not None and res.winner is None:
                continue           # an endless rally in a scored game: played again
            record.rallies.append(res)
            for k, row in enumerate(rally_rows):
                row.update(player=subject.name, condition=condition, game=game_index, rally=r,
                           stroke=k)
            rows.extend(rally_rows)
            if board is not None:
                board.award(res.winner)
            r += 1
        return record, rows

    def study(self, roster: Roster, conditions: tuple[str, ...] = CONDITIONS) -> Study:
        """Every subject of the roster plays one game under each condition against the opponent."""
        games, rows = [], []
        for gi, (name, subject) in enumerate(roster.subjects.items()):
            for cond in conditions:
                rec, rr = self.game(subject, roster.opponent, cond, game_index=gi)
                games.append(rec)
                rows.extend(rr)
        cols = {c: np.array([row[c] for row in rows],
                            dtype=object if k.kind == "str" else None)
                for c, k in zip(rd.COLUMNS, rd.SCHEMA)}
        if not rows:
            return Study(rd.RallyData.empty(), games)
        return Study(rd.RallyData(cols), games)


def study_config(*, quick: bool = False, seed: int = 0) -> MatchConfig:
    """The study of benchmarks/irl_recovery.py: best-of-five games and 20 cooperative rallies, or
    with quick one set per game and 8 cooperative rallies."""
    return MatchConfig(seed=seed, scoring=ScoringConfig(sets=1) if quick else ScoringConfig(),
                       cooperative_rallies=8 if quick else 20)
