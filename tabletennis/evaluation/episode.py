"""One serve from the waiting posture until its outcome is settled, on a world built once and reset.

    session = Session(scenario)                  # builds the world and the player once
    row = session.run(index)                     # serve `index`, from t = 0 in a reset world

Each episode resets the world (every system's default state, the arm at rest at the player's waiting
posture, the ball parked), sets the episode's seeds (the camera's noise and the strategy's draws, both
derived from the scenario's seed and the serve's index: `episode_seed`), launches the launcher's serve
`index` `EpisodeConfig.lead` after the start (the idle time before a serve is not simulated), and
simulates in chunks of `check_period` until the outcome is settled (outcome.py: a hit's landing is
known, or a ball that was not hit has come to rest on the floor) or `max_duration` has passed.

Everything the row holds comes from the world's impact record and from ports: the stage machine's
`stage`, `planned_hit` and `refusals` outputs, the arm's state and actuation (logged at every plant
step), never from inside the player. Row fields (all SI, world frame):

    index, seed, result ("hit" | "missed" | "refused"), reason (refused), first_touch and landing
    ("opponent_court" | "own_court" | "net" | "out", hits), on_court, p_WLand, p_WTarget, z_net,
    strategy_index (the strategy's draw index of the ball the hit was planned for), p_WOpponent and
    v_WOpponent (the opponent's racket-hand (x, y) and velocity the learned strategy aimed against;
    None with the uniform strategy, which ignores the opponent), target_error_m (landed on the
    table), racket_ball_offset_m, hit_point_correction_m and
    hit_time_correction_s (how far the first plan's hitting point and time moved by the impact),
    t_hit_error_s (impact time minus the plan's), stages (the times [s after the launch] each stage
    began), max_joint_speed_ratio and max_joint_torque_ratio (largest |v| / v_max and |tau| / tau_max
    over the episode, any joint), arm_table_depth_m and racket_link_depth_m (how deep the arm went
    into the table and the blade into the arm's links, on the geometry: contacts.py; 0 when clear),
    safety_stops, audit (serves not hit: whether any motion could have returned it, audit.py;
    audit_plane for the biomimetic player: whether any could have on its fixed hitting plane),
    serve (the launch state, and the reference model's crossings of the robot's end
    plane and of the hitting plane), sim_s, wall_s.

With `trajectories=True` the episode also returns the arrays of `trajectory_arrays` (the layout of
`--save-trajectories`).
"""

from __future__ import annotations

import time
from collections import Counter
from dataclasses import dataclass

import numpy as np
from pydrake.systems.primitives import LogVectorOutput

from tabletennis.ball.model import BallState
from tabletennis.config import require_positive
from tabletennis.errors import ConfigError
from tabletennis.evaluation.audit import audit_serve
from tabletennis.evaluation.contacts import ArmContacts
from tabletennis.evaluation.outcome import Result, classify, racket_ball_offset
from tabletennis.perception.predictor import PredictionStatus
from tabletennis.planning.oracle import predict_crossing
from tabletennis.planning.planner import PLANNED_HIT_LAYOUT
from tabletennis.planning.stage_machine import Stage
from tabletennis.players.adaptive import add_adaptive_player
from tabletennis.players.biomimetic import add_biomimetic_player
from tabletennis.players.momp import add_momp_player
from tabletennis.scenario import Scenario
from tabletennis.world.launcher import Launcher
from tabletennis.world.world import World

#: Players an episode can field, by the name the command line uses.
PLAYERS = {"biomimetic": add_biomimetic_player, "adaptive": add_adaptive_player,
           "momp": add_momp_player}


@dataclass(frozen=True)
class EpisodeConfig:
    """lead: s from the episode's start to the launch (the arm waits at rest); max_duration: s after
    the launch at most; check_period: s simulated between checks of the outcome; audit: bound, for
    each serve not hit, whether any motion could have returned it (audit.py)."""

    lead: float = 0.05
    max_duration: float = 5.0
    check_period: float = 0.02
    audit: bool = True

    def __post_init__(self) -> None:
        require_positive("EpisodeConfig", lead=self.lead, max_duration=self.max_duration,
                         check_period=self.check_period)


def episode_seed(scenario_seed: int, index: int) -> int:
    """The seed of serve `index`'s episode: from (the scenario's seed, index) alone, so that a serve's
    outcome does not depend on which worker runs it or on what ran before."""
    return int(np.random.SeedSequence([scenario_seed, 7, index]).generate_state(1)[0])


class Session:
    """A world and a player built once from a scenario, for many episodes (one per worker)."""

    def __init__(self, scenario: Scenario, *, player: str = "biomimetic",
                 episode: EpisodeConfig | None = None, strategy=None, meshcat=None,
                 publish_period: float = 1.0 / 60.0):
        if player not in PLAYERS:
            raise ConfigError(f"unknown player {player!r}; players are {sorted(PLAYERS)}")
        self.scenario = scenario
        self.episode = episode or EpisodeConfig()
        self.world = world = World(scenario.world, meshcat=meshcat, publish_period=publish_period)
        b = world.builder
        self.player = PLAYERS[player](b, world, scenario, strategy=strategy)
        #: The player meets every ball on the fixed hitting plane: its serves not hit are also
        #: audited on that plane (audit_plane).
        self.fixed_plane = player == "biomimetic"
        sm = self.player.stage_machine
        h = world.ball_readout_step or 2e-3
        self.log_period = h
        self._logs = {
            "arm": LogVectorOutput(world.arm_state_output, b, publish_period=h),
            "tau": LogVectorOutput(world.motors.GetOutputPort("torque"), b, publish_period=h),
            "ball": LogVectorOutput(world.ball_state_output, b, publish_period=h),
            "stage": LogVectorOutput(sm.stage_output, b, publish_period=h),
            "plan": LogVectorOutput(sm.planned_hit_output, b, publish_period=h),
        }
        if self.player.perception.predictor is not None:
            self._logs["status"] = LogVectorOutput(
                self.player.perception.predictor.GetOutputPort("status"), b, publish_period=h)
        world.finalize(self.player.waiting_posture)
        self.launcher = Launcher(scenario.launcher, model=world.ball_model)
        self.limits = world.arm_limits
        self.contacts = ArmContacts(scenario.world.scene)

    # One episode ---------------------------------------------------------------------------------
    def run(self, index: int, *, trajectories: bool = False, before_step=None):
        """Runs serve `index`; returns its row (dict), and the trajectory arrays if asked
        (row, arrays). before_step(world), if given, is called before each simulated chunk (a
        recording's visualiser uses it)."""
        wall0 = time.perf_counter()
        world, sm = self.world, self.player.stage_machine
        seeds = self.scenario.with_seed(episode_seed(self.scenario.seed, index))
        serve = self.launcher.serve(index)
        vision = self.player.perception.vision

        def seed_systems(root):
            if vision is not None:
                vision.set_seed(vision.GetMyMutableContextFromRoot(root),
                                seeds.perception.vision.seed)
            sm.set_first_ball_index(sm.GetMyMutableContextFromRoot(root),
                                    seeds.planner.strategy.seed)
            configure = getattr(self.player, "configure_episode", None)
            if configure is not None:   # a learned player: its learned state and exploration seed
                configure(root, seeds.seed)

        world.reset(self.player.waiting_posture, before_initialize=seed_systems)
        root = world.simulator.get_context()
        for log in self._logs.values():
            log.FindMutableLog(world.simulator.get_mutable_context()).Clear()
        cfg = self.episode
        t_launch = cfg.lead
        world.schedule_launch(BallState.make(t_launch, serve.launch.p, serve.launch.v,
                                             serve.launch.w))
        smc = sm.GetMyContextFromRoot(root)
        outcome = None
        t_end = t_launch + cfg.max_duration
        while world.time < t_end - 1e-9:
            if before_step is not None:
                before_step(world)
            world.advance_to(min(t_end, world.time + cfg.check_period))
            outcome = classify(world.impacts, t_launch, world.config.scene,
                               sm.refusals_output.Eval(smc))
            if outcome.result is Result.HIT and outcome.settled:
                break
            if outcome.result is not Result.HIT and world.ball_held and world.time > t_launch:
                break   # not hit, and the ball lies on the floor (or it was never in play)
        outcome = classify(world.impacts, t_launch, world.config.scene,
                           sm.refusals_output.Eval(smc), self._no_stroke(), self._strokes(t_launch))
        row = self._row(index, seeds.seed, serve, t_launch, outcome)
        if outcome.result is Result.HIT and row["p_WTarget"] is None:
            # The racket met the ball with no stroke planned for it (a refused ball bouncing off
            # the arm at rest): physics, not the player's hit. Where it went stays in the row.
            refused = [r for t, r in sm.refusals_output.Eval(smc) if t >= t_launch - 1e-9]
            why = refused[0] if refused else (self._no_stroke() or "no stroke was planned")
            row["result"] = Result.REFUSED.value
            row["reason"] = f"{why} (then the ball met the racket with no stroke planned)"
            row["on_court"] = False
        row["safety_stops"] = int(sm.plan(smc).safety_stops)
        audit = cfg.audit and row["result"] != Result.HIT.value
        row["audit"] = (audit_serve(serve, self.player.planner, self.player.waiting_posture)
                        if audit else None)
        if self.fixed_plane:
            row["audit_plane"] = (audit_serve(serve, self.player.planner,
                                              self.player.waiting_posture,
                                              plane=self.scenario.planner.plane)
                                  if audit else None)
        crossing = predict_crossing(serve.launch, world.ball_model, self.scenario.planner.plane)
        row["serve"]["p_WHittingPlane"] = None if crossing is None else _list(crossing.p_WHit)
        row["sim_s"] = round(world.time, 6)
        row["wall_s"] = round(time.perf_counter() - wall0, 4)
        if trajectories:
            return row, self.trajectory_arrays()
        return row

    # What the ports and the record say -----------------------------------------------------------
    def _no_stroke(self) -> str | None:
        """Why no stroke started (the stage never reached hitting), from the stage machine's last
        reason after a preparation, else from the predictor's status port: None if one did."""
        _, stage = self._log("stage")
        if stage.size and np.any(stage[0] == float(Stage.HITTING)):
            return None
        if stage.size and np.any(stage[0] != float(Stage.AWAITING)):
            sm = self.player.stage_machine
            why = sm.plan(sm.GetMyContextFromRoot(self.world.simulator.get_context())).last_reason
            return f"prepared, but no hit was planned ({why or 'the ball never became playable'})"
        if "status" not in self._logs:
            return "no stroke started for the ball"
        _, status = self._log("status")
        codes = [PredictionStatus(int(c)) for c in status[0]] if status.size else []
        seen = [c for c in codes if c not in (PredictionStatus.OK, PredictionStatus.NO_TRACK)]
        why = (Counter(seen).most_common(1)[0][0].name.lower().replace("_", " ") if seen
               else "no track" if PredictionStatus.OK not in codes else "too late")
        return f"no prediction of a crossing of the hitting plane that starts a stroke ({why})"

    def _strokes(self, t_launch: float) -> list[tuple[float, float]]:
        """(start, end) [s] of each hitting stage after the launch, from the stage log."""
        t, stage = self._log("stage")
        if not stage.size:
            return []
        hitting = np.concatenate([[False], stage[0] == float(Stage.HITTING), [False]])
        edges = np.flatnonzero(np.diff(hitting.astype(int)))
        return [(float(t[a]), float(t[min(b, len(t) - 1)])) for a, b in zip(edges[::2], edges[1::2])
                if t[min(b, len(t) - 1)] >= t_launch - 1e-9]

    def _log(self, name):
        log = self._logs[name].FindLog(self.world.simulator.get_context())
        return log.sample_times(), log.data()

    def _row(self, index, seed, serve, t_launch, outcome) -> dict:
        t_arm, arm = self._log("arm")
        _, tau = self._log("tau")
        t_stage, stage = self._log("stage")
        t_plan, plan = self._log("plan")
        lim = self.limits
        speed_ratio = float(np.max(np.abs(arm[7:14]) / lim.v_max[:, None])) if arm.size else 0.0
        torque_ratio = float(np.max(np.abs(tau) / lim.tau_max[:, None])) if tau.size else 0.0
        table_depth, link_depth = self.contacts.depths(arm[:7, ::2].T) if arm.size else (0.0, 0.0)
        stages = {}
        if stage.size:
            s = stage[0]
            changes = np.flatnonzero(np.diff(s) != 0) + 1
            for k in changes:
                name = Stage(int(s[k])).name.lower()
                stages.setdefault(name, round(float(t_stage[k]) - t_launch, 4))
        row = {"index": int(index), "seed": int(seed), "result": outcome.result.value,
               "reason": outcome.reason,
               "first_touch": outcome.first_touch.value if outcome.first_touch else None,
               "landing": outcome.landing.value if outcome.landing else None,
               "on_court": bool(outcome.on_court),
               "p_WLand": _list(outcome.p_WLand), "p_WTarget": None, "z_net": None,
               "strategy_index": None, "p_WOpponent": None, "v_WOpponent": None,
               "target_error_m": None, "racket_ball_offset_m": None,
               "hit_point_correction_m": None, "hit_time_correction_s": None,
               "t_hit_error_s": None, "stages": stages,
               "max_joint_speed_ratio": round(speed_ratio, 6),
               "max_joint_torque_ratio": round(torque_ratio, 6),
               "arm_table_depth_m": round(table_depth, 6),
               "racket_link_depth_m": round(link_depth, 6),
               "serve": {"p_WLaunch": _list(serve.launch.p), "v_WLaunch": _list(serve.launch.v),
                         "w_WBall": _list(serve.launch.w), "p_WCross": _list(serve.p_WCross),
                         "t_cross_after_launch": round(serve.t_cross - serve.t_launch, 6)}}
        L = PLANNED_HIT_LAYOUT
        valid = plan[L["valid"].start] > 0.5 if plan.size else np.zeros(0, bool)
        if outcome.result is Result.HIT:
            hit = outcome.hit
            row["racket_ball_offset_m"] = round(racket_ball_offset(hit), 6)
            planned = np.flatnonzero(valid & (t_plan <= hit.t + 1e-9))
            if planned.size:
                first, last = plan[:, planned[0]], plan[:, planned[-1]]
                target = last[L["p_WTarget"]]
                row["p_WTarget"] = _list(target)
                row["z_net"] = round(float(last[L["z_net"]][0]), 6)
                index = int(round(float(last[L["ball_index"]][0])))
                row["strategy_index"] = index
                opponent = getattr(self.player.planner.strategy, "opponent", None)
                if opponent is not None:   # the learned strategy: whom it aimed against
                    p_opp, v_opp = opponent(index)
                    row["p_WOpponent"], row["v_WOpponent"] = _list(p_opp), _list(v_opp)
                row["hit_point_correction_m"] = round(float(np.linalg.norm(
                    last[L["p_WHit"]] - first[L["p_WHit"]])), 6)
                row["hit_time_correction_s"] = round(abs(float(
                    last[L["t_hit"]][0] - first[L["t_hit"]][0])), 6)
                row["t_hit_error_s"] = round(hit.t - float(last[L["t_hit"]][0]), 6)
                if outcome.p_WLand is not None and outcome.landing is not None:
                    row["target_error_m"] = round(float(np.linalg.norm(
                        outcome.p_WLand[:2] - target[:2])), 6)
        return row

    def trajectory_arrays(self) -> dict[str, np.ndarray]:
        """The episode's logs: t (N), q, v (N x 7, the plant's arm state at every plant step), tau
        (N x 7, the actuation the plant received), ball_p, ball_v (N x 3), stage (N)."""
        t, arm = self._log("arm")
        t_tau, tau = self._log("tau")
        _, ball = self._log("ball")
        _, stage = self._log("stage")
        n = min(arm.shape[1], tau.shape[1], ball.shape[1], stage.shape[1])
        return {"t": t[:n].copy(), "q": arm[:7, :n].T.copy(), "v": arm[7:14, :n].T.copy(),
                "tau": tau[:, :n].T.copy(), "ball_p": ball[:3, :n].T.copy(),
                "ball_v": ball[3:6, :n].T.copy(), "stage": stage[0, :n].copy()}


def _list(a) -> list[float] | None:
    if a is None:
        return None
    return [round(float(x), 6) for x in np.asarray(a, dtype=float).ravel()]
