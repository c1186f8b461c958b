"""Inverse reinforcement learning of table tennis strategy (thesis chapter 4) on simulated matches, and
how well MMG, MMS and RE recover the reward we planted in the simulated expert.

Simulates the thesis 4.3.1 study twice: once with the expert playing by the thesis's strategy
(players.THESIS_EXPERT: cross to the backhand, far from the opponent sideways, flat) and once with a
control reward without those elements (players.CONTROL_EXPERT). For each it prints the games' scores,
our Table 4.1 (leave-one-subject-out average reward differences, expert minus each other player, for
MMG, MMS with H = 3 and RE) and Table 4.2 (MMS with H = 1, 2, 3, over the whole game and over the last
H - 1 strokes before a terminal state) beside the thesis's, and for each method the recovery of the
planted weights (from all the data): sign agreement and Spearman rank correlation on the dominant
planted weights, the expert's rank in the leave-one-out comparison, and which key elements come out.

The last line is one JSON object: per method {"sign_agreement", "rank_correlation", "expert_rank",
"key_elements", "control_key_elements", ...}, plus the tables and timings.

    .venv/bin/python benchmarks/irl_recovery.py [--quick] [--seed 0] [--save-reward FILE]
"""

from __future__ import annotations

import argparse
import json
import time
from typing import Callable

import numpy as np

from tabletennis.strategy import players as P
from tabletennis.strategy.evaluation import (COOP, KEY_ELEMENTS, METHODS, EvaluationConfig,
                                             Experiment, compare_weights, expert_rank,
                                             key_elements)
from tabletennis.strategy.learned import LearnedReward, save_reward
from tabletennis.strategy.matches import MatchConfig, MatchSimulator, study_config

COLUMNS = ("Naive 1", "Naive 2", "Naive 3", "Naive 4", "Naive 5", "Skilled 1", COOP)
# Thesis Table 4.1 (average reward differences) and its score rows; Table 4.2 (MMS, horizons).
THESIS_4_1 = {"MMG": (1.01, 0.28, 0.90, 1.16, 0.69, 0.49, 0.55),
              "MMS": (1.16, 0.07, 1.24, 0.86, 0.71, 0.33, 0.50),
              "RE": (0.70, 0.11, 0.60, 0.80, 0.42, 0.31, 0.55)}
THESIS_SCORES = {"nice": ("5:33", "12:33", "2:33", "5:33", "2:33", "21:34"),
                 "competitive": ("13:33", "17:33", "10:33", "5:33", "17:33", "20:33")}
THESIS_EXPERT_RALLIES = "41 of 75 rallies won"
THESIS_4_2 = {1: (1.30, 0.04, 1.17, 0.91, 0.74, 0.30, 0.43),
              2: (1.20, 0.07, 1.22, 0.87, 0.72, 0.33, 0.47),
              3: (1.16, 0.07, 1.24, 0.86, 0.71, 0.33, 0.50)}
THESIS_4_2_TERMINAL = {2: (0.91, -0.21, 0.92, 0.57, 0.38, -0.12, 0.23),
                       3: (1.12, 0.04, 1.23, 0.89, 0.76, 0.24, 0.53)}
MMS_HORIZON = 3      # Table 4.1's MMS (thesis caption: "with an horizon of three")


def _row(label: str, values, fmt: str = "{:6.2f}") -> str:
    return f"{label:28s}" + " ".join(fmt.format(v) if isinstance(v, float) else f"{v:>6s}"
                                     for v in values)


def _study(label: str, planted, *, config: MatchConfig, seed: int, log) -> Experiment:
    t = time.perf_counter()
    study = MatchSimulator(config).study(P.default_roster(planted, seed=seed))
    log(f"\n== {label}: {len(study.data)} subject strokes simulated in "
        f"{time.perf_counter() - t:.1f} s ==")
    expert = study.game("Expert", "competitive")
    log(_row("scores", COLUMNS[:-1], "{:>6s}") + "  Expert")
    for cond in ("nice", "competitive"):
        ours = [":".join(map(str, study.game(c, cond).score)) for c in COLUMNS[:-1]]
        log(_row(f"  condition {2 if cond == 'nice' else 3} ours", ours)
            + f"  {':'.join(map(str, study.game('Expert', cond).score))}")
        log(_row("  thesis", THESIS_SCORES[cond]) + (f"  {THESIS_EXPERT_RALLIES}"
                                                     if cond == "competitive" else ""))
    won = sum(r.winner == 0 for r in expert.rallies)
    log(f"  expert, condition 3: won {won} of {len(expert.rallies)} rallies")
    return Experiment(study.data, config=EvaluationConfig(seed=seed))


def run_recovery(*, quick: bool = False, seed: int = 0, save_reward_to: str | None = None,
                 log: Callable[[str], None] = print) -> dict:
    """Simulates both studies, learns, evaluates; returns the figures (the JSON of main)."""
    started = time.perf_counter()
    config = study_config(quick=quick, seed=seed)
    out: dict = {m: {} for m in METHODS}
    tables: dict = {}
    for label, planted in (("planted", P.THESIS_EXPERT), ("control", P.CONTROL_EXPERT)):
        ex = _study(label, planted, config=config, seed=seed, log=log)
        w_planted = P.reward_vector(planted)
        t = time.perf_counter()
        diffs = {m: ex.loso(m, MMS_HORIZON if m == "MMS" else None) for m in METHODS}
        learned = {m: ex.learn_all(m, MMS_HORIZON if m == "MMS" else None) for m in METHODS}
        if label == "planted":
            log("\nTable 4.1: average reward difference, expert minus each player (leave one "
                "subject out; win/loss left out)")
            log(_row("", COLUMNS, "{:>6s}"))
            for m in METHODS:
                log(_row(f"  {m} ours", [diffs[m][c]["all"] for c in COLUMNS]))
                log(_row(f"  {m} thesis", THESIS_4_1[m]))
            tables["table_4_1"] = {m: {c: diffs[m][c]["all"] for c in COLUMNS} for m in METHODS}
            t42 = {h: ex.loso("MMS", h) for h in (1, 2, 3)}
            log("\nTable 4.2: MMS by horizon H, average reward difference over the whole game")
            log(_row("", COLUMNS, "{:>6s}"))
            for h in (1, 2, 3):
                log(_row(f"  H={h} ours", [t42[h][c]["all"] for c in COLUMNS]))
                log(_row(f"  H={h} thesis", THESIS_4_2[h]))
            log("  ... and over the last H - 1 strokes before the terminal state")
            for h in (2, 3):
                log(_row(f"  H={h} ours", [t42[h][c]["before_terminal"] for c in COLUMNS]))
                log(_row(f"  H={h} thesis", THESIS_4_2_TERMINAL[h]))
            tables["table_4_2"] = {f"H{h}": {c: t42[h][c]["all"] for c in COLUMNS}
                                   for h in (1, 2, 3)}
            tables["table_4_2_before_terminal"] = {
                f"H{h}": {c: t42[h][c]["before_terminal"] for c in COLUMNS} for h in (2, 3)}
            if save_reward_to:
                save_reward(LearnedReward(learned["MMS"], ex.config.features, "MMS"),
                            save_reward_to)
                log(f"\nsaved the MMS reward (all planted-study data) to {save_reward_to}")
        log(f"\nRecovery of the {label} reward (weights learned from all the data; key element "
            f"scores are fractions of the largest weight, found at >= "
            f"{ex.config.key_threshold})")
        for m in METHODS:
            cmp = compare_weights(learned[m], w_planted, ex.config.dominant)
            keys = key_elements(learned[m], ex.config.key_threshold)
            rank = expert_rank(diffs[m])
            found = ", ".join(f"{k} {v['score']:+.2f}{'*' if v['found'] else ''}"
                              for k, v in keys.items())
            log(f"  {m}: sign agreement {cmp['sign_agreement']:.2f}, rank correlation "
                f"{cmp['rank_correlation']:+.2f} on {len(cmp['dominant'])} dominant weights; "
                f"expert rank {rank}; key elements: {found}")
            if label == "planted":
                out[m].update(sign_agreement=cmp["sign_agreement"],
                              rank_correlation=cmp["rank_correlation"], expert_rank=rank,
                              key_elements={k: v["found"] for k, v in keys.items()},
                              weights=dict(zip(_names(), map(float, learned[m]))))
            else:
                out[m].update(control_sign_agreement=cmp["sign_agreement"],
                              control_rank_correlation=cmp["rank_correlation"],
                              control_expert_rank=rank,
                              control_key_elements={k: v["found"] for k, v in keys.items()})
        log(f"  ({time.perf_counter() - t:.1f} s of learning)")
    for m in METHODS:
        out[m]["planted_elements_found"] = all(out[m]["key_elements"][k] for k in KEY_ELEMENTS)
        out[m]["control_elements_absent"] = not any(out[m]["control_key_elements"][k]
                                                    for k in KEY_ELEMENTS)
    out.update(tables)
    out["seconds"] = time.perf_counter() - started
    out["quick"] = quick
    out["seed"] = seed
    return out


def _names():
    from tabletennis.strategy.features import FEATURE_NAMES
    return FEATURE_NAMES


def _json_safe(x):
    if isinstance(x, dict):
        return {k: _json_safe(v) for k, v in x.items()}
    if isinstance(x, float) and not np.isfinite(x):
        return None
    return x


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="one set per game (a run under a minute)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--save-reward", default=None, help="write the MMS reward file (JSON) here")
    args = ap.parse_args(argv)
    res = run_recovery(quick=args.quick, seed=args.seed, save_reward_to=args.save_reward)
    for m in METHODS:
        res[m].pop("weights")
    print(json.dumps(_json_safe(res), sort_keys=True))


if __name__ == "__main__":
    main()
