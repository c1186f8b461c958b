"""Online learning of the learned player (thesis Algorithm 2): trials, their rewards, the gating
network's (and CrKR's) updates, saved after every trial and resumed, and the figures of the run.

    summary = learn(scenario, trials=1000, out=Path("out/learn"), eval_balls=200)

One `Session` (episode.py) with the momp player plays every serve. Trial k is the launcher's serve k:
the player starts from the learned state, the episode runs, and its outcome gives the reward (thesis
Section 3.3.3) r = exp(-d), d the distance [m] from the return's first bounce on the table to its
target, d = GatingConfig.miss_distance (5 m) when the return missed the table or the ball was not
returned. Success: the return landed on the opponent's court. If the mixture was formed for the ball
(the stage machine's `trial` output holds its responsibilities), every lambda_i is updated by the
responsibility-weighted linear Bayesian regression of gating.py (a ball refused before any mixture was
formed, e.g. no hit planned at all, teaches the gating nothing); with CrKR the trial's state,
meta-parameters and reward join its data. A ball tried again along its path, after its mixture's
stroke was refused (MompConfig.retry_stroke) or ran and missed, teaches one update per mixture formed
(the stage machine's `trials`): its last stroke that ran with the outcome, every other with a miss's
reward (it returned nothing).

Files in `out` (every one rewritten whole or appended, so that an interrupted run resumes where it
stopped and, the trials being deterministic in (scenario, index, state), ends as an uninterrupted one):

    learned_state.npz     the learned state after the last completed trial (learned_state.py)
    trials.jsonl          one row per trial: trial, index, success, reward, distance_m, result,
                          updated (gating), updates (one per mixture formed), primitives_alive,
                          running_success_rate; rows beyond the saved state's trial count are
                          dropped on resume
    learning_curve.csv    trial, success, reward, running_success_rate, primitives_alive
    learning_curve.png    the running success rate and the primitives alive over the trials
    eval_before.jsonl,    the evaluation serves (rows of episode.py) with the state before learning
    eval_after.jsonl      and after it (serves `eval_offset` + j, never trained on)
    summary.json          success_before, success_after, pruned_fraction, pruned_mean_success,
                          trials, and more (`summarise`)

The running success rate is the success rate over the last `window` trials (all so far before that).
"""

from __future__ import annotations

import csv
import json
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tabletennis.config import require_positive
from tabletennis.errors import ConfigError
from tabletennis.evaluation.batch import read_rows
from tabletennis.evaluation.episode import Session
from tabletennis.players.momp import momp_learned_state
from tabletennis.primitives.gating import GatingConfig, reward_of, update
from tabletennis.primitives.learned_state import (LearnedState, load_learned_state,
                                                  save_learned_state)
from tabletennis.scenario import Scenario, dump_scenario, load_scenario

STATE = "learned_state.npz"
TRIALS = "trials.jsonl"
CURVE = "learning_curve.csv"
BEFORE, AFTER = "eval_before.jsonl", "eval_after.jsonl"
CURVE_FIELDS = ("trial", "success", "reward", "running_success_rate", "primitives_alive")


@dataclass(frozen=True)
class LearnConfig:
    """trials: learning trials; eval_balls: evaluation serves before and after; window: trials of
    the running success rate; eval_offset: the first evaluation serve's index (far from the
    trials' 0 .. trials - 1)."""

    trials: int = 1000
    eval_balls: int = 200
    window: int = 100
    eval_offset: int = 1_000_000

    def __post_init__(self) -> None:
        for name in ("trials", "eval_balls", "window", "eval_offset"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise ConfigError(f"LearnConfig.{name} must be a non-negative integer, got {v!r}")
        require_positive("LearnConfig", window=self.window)
        if self.eval_offset < self.trials:
            raise ConfigError(f"LearnConfig.eval_offset ({self.eval_offset}) must exceed the trials "
                              f"({self.trials}): evaluation serves are never trained on")


def trial_reward(row: dict, config: GatingConfig) -> tuple[float, float, bool]:
    """(reward, distance [m], success) of one episode's row (module docstring)."""
    on_table = row.get("landing") in ("opponent_court", "own_court")
    d = row.get("target_error_m") if on_table else None
    distance = min(float(d), config.miss_distance) if d is not None else config.miss_distance
    return reward_of(distance, config), distance, bool(row.get("on_court"))


def attempt_rewards(records, reward: float, success: bool, config: GatingConfig) -> list:
    """(record, reward, success) for each of a ball's records (the stage machine's `trials`): the
    outcome's (reward, success) to its last stroke that ran (to its last record if none ran), a
    miss's to every other (module docstring)."""
    ran = [j for j, record in enumerate(records) if record.executed]
    scored = ran[-1] if ran else len(records) - 1
    miss = reward_of(config.miss_distance, config)
    return [(record, *((reward, success) if j == scored else (miss, False)))
            for j, record in enumerate(records)]


def _append(path: Path, row: dict) -> None:
    with path.open("a") as f:
        f.write(json.dumps(row) + "\n")
        f.flush()


def _rewrite(path: Path, rows: list[dict]) -> None:
    tmp = path.with_name(path.name + ".partial")
    tmp.write_text("".join(json.dumps(r) + "\n" for r in rows))
    os.replace(tmp, path)


class Learner:
    """One learning run in `out` (module docstring)."""

    def __init__(self, scenario: Scenario, out: Path, config: LearnConfig | None = None,
                 session: Session | None = None):
        self.scenario, self.out, self.config = scenario, Path(out), config or LearnConfig()
        self.out.mkdir(parents=True, exist_ok=True)
        saved = self.out / "scenario.yaml"
        if saved.is_file() and load_scenario(saved) != scenario:
            raise ConfigError(f"{saved}: the run in {self.out} was made with another scenario; use a "
                              f"new output folder")
        dump_scenario(scenario, saved)
        self.session = session or Session(scenario, player="momp")
        self.player = self.session.player
        # The state the scenario starts from (the prior, or scenario.momp.state), never what a
        # shared session's player last played with.
        self.initial = momp_learned_state(scenario, self.player.library)
        path = self.out / STATE
        self.state = (load_learned_state(path, self.player.library, scenario.momp.crkr)
                      if path.is_file() else self.initial)
        rows = [r for r in read_rows(self.out / TRIALS) if r["trial"] < self.state.trials]
        _rewrite(self.out / TRIALS, rows)
        self.rows = rows

    # Evaluation --------------------------------------------------------------------------------
    def evaluate(self, name: str, state: LearnedState, progress=None) -> list[dict]:
        """The evaluation serves with `state` (frozen), resumed from `name` in out."""
        path = self.out / name
        done = read_rows(path)
        _rewrite(path, done)
        have = {r["index"] for r in done}
        c = self.config
        self.player.learned = state
        for j in range(c.eval_balls):
            index = c.eval_offset + j
            if index in have:
                continue
            row = self.session.run(index)
            _append(path, row)
            done.append(row)
            if progress is not None:
                progress(name, len(done), c.eval_balls)
        return sorted(done, key=lambda r: r["index"])[:c.eval_balls]

    # Learning ------------------------------------------------------------------------------------
    def trial(self, k: int) -> dict:
        """Runs trial k from the current state, updates and saves it; returns the trial's row."""
        cfg = self.scenario.momp.gating
        self.player.learned = self.state
        row = self.session.run(k)
        sm = self.player.stage_machine
        records = sm.trials_output.Eval(sm.GetMyContextFromRoot(self.session.world.simulator
                                                                .get_context()))
        reward, distance, success = trial_reward(row, cfg)
        gating, crkr, updates = self.state.gating, self.state.crkr, 0
        lib = self.player.library
        for record, r, ok in attempt_rewards(records, reward, success, cfg):
            if record.weights is not None:
                gating = update(gating, record.augmented, record.weights, r, ok, lib.states,
                                lib.spread, cfg)
                updates += 1
            if crkr is not None and record.delta.size:
                crkr = crkr.add(record.augmented, record.delta, r)
        self.state = LearnedState(gating, crkr, trials=k + 1)
        recent = [r["success"] for r in self.rows[-(self.config.window - 1):]] + [success]
        out = {"trial": k, "index": k, "success": success, "reward": round(reward, 6),
               "distance_m": round(distance, 6), "result": row["result"], "updated": updates > 0,
               "updates": updates,
               "primitives_alive": int(np.count_nonzero(gating.alive())),
               "running_success_rate": round(float(np.mean(recent)), 6)}
        _append(self.out / TRIALS, out)   # before the state: a cut here reruns trial k
        save_learned_state(self.out / STATE, self.state)
        self.rows.append(out)
        return out

    def run(self, progress=None) -> dict:
        """Evaluation before, the trials, evaluation after; writes every file; returns the summary."""
        before = self.evaluate(BEFORE, self.initial, progress)
        for k in range(self.state.trials, self.config.trials):
            row = self.trial(k)
            if progress is not None:
                progress("trial", k + 1, self.config.trials, row)
        write_curve(self.rows, self.out)
        after = self.evaluate(AFTER, self.state, progress)
        s = summarise(self.rows, before, after, self.state, self.player.library.size,
                      self.config.window)
        (self.out / "summary.json").write_text(json.dumps(s, indent=2) + "\n")
        return s


def write_curve(rows: list[dict], out: Path) -> list[Path]:
    """learning_curve.csv and its PNG."""
    path = Path(out) / CURVE
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(CURVE_FIELDS)
        for r in rows:
            w.writerow([r["trial"], int(r["success"]), r["reward"], r["running_success_rate"],
                        r["primitives_alive"]])
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7, 4))
    t = [r["trial"] + 1 for r in rows]
    ax.plot(t, [100 * r["running_success_rate"] for r in rows], color="tab:blue",
            label="running success rate")
    ax.set_xlabel("trial")
    ax.set_ylabel("success (returned to the opponent's court) [%]")
    ax.set_ylim(0, 100)
    ax2 = ax.twinx()
    ax2.plot(t, [r["primitives_alive"] for r in rows], color="tab:green", label="primitives alive")
    ax2.set_ylabel("primitives alive")
    ax2.set_ylim(0, max([r["primitives_alive"] for r in rows] + [1]) * 1.05)
    fig.legend(loc="lower right")
    fig.tight_layout()
    png = path.with_suffix(".png")
    fig.savefig(png, dpi=120)
    plt.close(fig)
    return [path, png]


def first_trial_reaching(rates: list[float], level: float, window: int) -> int | None:
    """The first trial (1-based, from the window's length on) whose running rate is >= level."""
    return next((k + 1 for k, r in enumerate(rates) if k + 1 >= window and r >= level), None)


def first_trial_holding(rates: list[float], level: float, window: int) -> int | None:
    """The first trial (1-based, from the window's length on) from which the running rate stays
    >= level to the end."""
    held = None
    for k, r in enumerate(rates):
        if k + 1 < window:
            continue
        if r >= level:
            if held is None:
                held = k + 1
        else:
            held = None
    return held


def summarise(rows, before, after, state: LearnedState, library_size: int, window: int) -> dict:
    g = state.gating
    pruned = np.asarray(g.pruned, dtype=bool)
    success = g.mean_success()
    rates = [r["running_success_rate"] for r in rows]
    mean = lambda a: None if len(a) == 0 or not np.any(np.isfinite(a)) else float(np.nanmean(a))  # noqa
    return {
        "trials": len(rows), "library_size": library_size,
        "success_before": mean([float(bool(r.get("on_court"))) for r in before]),
        "success_after": mean([float(bool(r.get("on_court"))) for r in after]),
        "eval_balls": len(after),
        "pruned": int(pruned.sum()), "pruned_fraction": float(pruned.mean()),
        "pruned_mean_success": mean(success[pruned]) if pruned.any() else None,
        "alive_mean_success": mean(success[~pruned]),
        "trial_success_rate": mean([float(r["success"]) for r in rows]),
        "final_running_success_rate": rates[-1] if rates else None,
        "window": window,
        "first_trial_running_rate_reaches_0.94": first_trial_reaching(rates, 0.94, window),
        "first_trial_running_rate_holds_0.94": first_trial_holding(rates, 0.94, window),
        "mean_reward_first_100": mean([r["reward"] for r in rows[:100]]),
        "mean_reward_last_100": mean([r["reward"] for r in rows[-100:]]),
    }


def learn(scenario: Scenario, *, trials: int, out: Path, eval_balls: int = 200, window: int = 100,
          progress=None) -> dict:
    """A learning run (module docstring); returns the summary."""
    cfg = LearnConfig(trials=trials, eval_balls=eval_balls, window=window,
                      eval_offset=max(1_000_000, trials))
    return Learner(scenario, out, cfg).run(progress)
