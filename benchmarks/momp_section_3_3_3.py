"""Thesis section 3.3.3 in simulation: the Mixture of Motor Primitives learned from the analytical
player's strokes, its single primitives, the untrained mixture, and the mixture after online learning.

    .venv/bin/python benchmarks/momp_section_3_3_3.py [--quick] [--out DIR] [--library FILE]
                                                      [--demos-player adaptive|biomimetic]
                                                      [--trials N] [--seed S]

The setup is the thesis's (section 3.3.3, scenarios/thesis_chapter3.yaml): serves spread evenly over
the 1.1 m x 0.3 m area, no air drag, the player given the ball's true state, the target the centre
of the opponent's court. Steps (each resumable in DIR, default out/momp_3_3_3):

  1. the movement library: `primitives` (300) hitting primitives from the strokes with which the
     analytical player (`--demos-player`) returned serves within the arm's limits: by default the
     thesis's, which sampled "successful strokes of the analytical robot table tennis player"
     of its chapter 2 (our biomimetic player: it returns ~75 % of these serves, at ~1 s a serve);
     `--demos-player adaptive` for ours that chooses its hitting point (~99 %, 0.5 s)
     (evaluation/demos.py; the serves drawn with the scenario's seed + 1000, so that no
     demonstrated serve is played again below), or the library `--library` names;
  2. single primitives: `singles` primitives drawn at random, each playing `single_balls`
     evaluation serves alone;
  3. the mixture before learning, `trials` learning trials (Algorithm 2), the mixture after learning
     (evaluation/learning.py), `eval_balls` evaluation serves each, never trained on.

Success is the thesis's: the return lands on the opponent's court. Printed: ours beside the thesis's
(single primitives 23-89 %, untrained mixture 67 %, after 1000 trials 94 %, 27 % of the primitives
pruned with a 30 % mean success) and the trial from which the running success rate (over the last
100 trials) holds 94 %. The last line is one JSON object.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import tempfile
import time
from pathlib import Path

import numpy as np

from tabletennis.evaluation.batch import read_rows
from tabletennis.evaluation.demos import record_demonstrations
from tabletennis.evaluation.learning import LearnConfig, Learner
from tabletennis.perception.config import PerceptionSource
from tabletennis.primitives.demonstrations import library_from_demonstrations
from tabletennis.primitives.library import save_library
from tabletennis.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
#: About the share of serves each demonstrator returns within the limits here, a little under what
#: was measured (biomimetic 373 of 500 serves of seed 1000): the first batch's size.
RETURN_RATE = {"adaptive": 0.9, "biomimetic": 0.6}
THESIS = {"single_min": 0.23, "single_max": 0.89, "success_before": 0.67, "success_after": 0.94,
          "pruned_fraction": 0.27, "pruned_mean_success": 0.30, "trials": 1000}


def chapter3_scenario(seed: int):
    s = load_scenario(ROOT / "scenarios" / "thesis_chapter3.yaml").with_seed(seed)
    return dataclasses.replace(s, perception=dataclasses.replace(s.perception,
                                                                 source=PerceptionSource.TRUE))


def build_library(scenario, out: Path, *, primitives: int, player: str, progress) -> Path:
    """Records returns until `primitives` demonstrations exist (or 6x as many serves); the library."""
    path = out / "library.npz"
    if path.is_file():
        return path
    balls = max(10, math.ceil(primitives / RETURN_RATE[player]))
    demos_scenario = scenario.with_seed(scenario.seed + 1000)
    while True:
        demos, rows = record_demonstrations(demos_scenario, balls=balls, work=out / "demos_serves",
                                            player=player, limit=primitives)
        progress(f"{len(demos)} demonstrations from {len(rows)} {player} serves")
        if len(demos) >= primitives or balls >= 6 * primitives:
            break
        balls = math.ceil(1.5 * balls)
    if not demos:
        raise RuntimeError(f"the {player} player returned none of {balls} serves")
    save_library(path, library_from_demonstrations(demos))
    return path


def singles(learner: Learner, *, count: int, balls: int, seed: int, out: Path) -> list[dict]:
    """`count` random primitives, each alone on `balls` evaluation serves (rows in singles.jsonl)."""
    path = out / "singles.jsonl"
    done = read_rows(path)
    have = {(r["primitive"], r["index"]) for r in done}
    player = learner.player
    picks = np.random.default_rng(seed).choice(player.library.size,
                                               size=min(count, player.library.size),
                                               replace=False)
    player.learned = learner.initial
    for i in picks:
        player.only = int(i)
        for j in range(balls):
            index = learner.config.eval_offset + j
            if (int(i), index) in have:
                continue
            row = learner.session.run(index)
            done.append({"primitive": int(i), "index": index, "on_court": bool(row["on_court"]),
                         "result": row["result"]})
            with path.open("a") as f:
                f.write(json.dumps(done[-1]) + "\n")
    player.only = None
    rates = {}
    for r in done:
        rates.setdefault(r["primitive"], []).append(float(r["on_court"]))
    return [{"primitive": i, "success": float(np.mean(v)), "serves": len(v)}
            for i, v in sorted(rates.items())]


def run(*, quick: bool = False, out: Path | None = None, library: Path | None = None,
        demos_player: str = "biomimetic", trials: int | None = None, seed: int = 0,
        verbose: bool = True) -> dict:
    t0 = time.perf_counter()
    # A quick run starts afresh (a temporary folder unless --out): resuming one left by another
    # version of the code would report that version's figures.
    out = Path(out or (tempfile.mkdtemp(prefix="momp_3_3_3_quick_") if quick
                       else ROOT / "out" / "momp_3_3_3"))
    out.mkdir(parents=True, exist_ok=True)
    say = (lambda m: print(m, flush=True)) if verbose else (lambda m: None)
    n_prim, n_single, single_balls, eval_balls, window = ((8, 2, 3, 4, 4) if quick
                                                         else (300, 10, 50, 200, 100))
    trials = trials or (8 if quick else 1000)
    scenario = chapter3_scenario(seed)
    lib_path = library or build_library(scenario, out, primitives=n_prim, player=demos_player,
                                        progress=say)
    scenario = dataclasses.replace(scenario, momp=dataclasses.replace(
        scenario.momp, library=str(Path(lib_path).resolve())))
    config = LearnConfig(trials=trials, eval_balls=eval_balls, window=window)
    learner = Learner(scenario, out / "learn", config)
    size = learner.player.library.size
    say(f"library: {size} primitives ({lib_path})")
    single = singles(learner, count=n_single, balls=single_balls, seed=seed, out=out)
    say("single primitives alone: " + ", ".join(f"#{s['primitive']} {s['success']:.0%}"
                                                for s in single))

    def progress(name, k, n, row=None):
        if row is not None and (k % max(1, n // 10) == 0 or k == n):
            say(f"trial {k}/{n}: running success {row['running_success_rate']:.0%}, "
                f"{row['primitives_alive']} primitives alive")

    summary = learner.run(progress)
    rates = [s["success"] for s in single]
    ours = {"library_size": size, "single_min": min(rates), "single_max": max(rates),
            "single_mean": float(np.mean(rates)), "singles": len(rates),
            "single_serves": single_balls, **summary, "seconds": round(time.perf_counter() - t0)}
    if verbose:
        print(table(ours))
    (out / "benchmark.json").write_text(json.dumps(ours, indent=2) + "\n")
    return ours


def table(ours: dict) -> str:
    pct = lambda v: "-" if v is None else f"{100 * v:.0f} %"  # noqa: E731
    rows = [("single primitives alone", f"{pct(ours['single_min'])} - {pct(ours['single_max'])}",
             "23 % - 89 %"),
            ("untrained mixture", pct(ours["success_before"]), "67 %"),
            (f"after {ours['trials']} trials", pct(ours["success_after"]), "94 % (1000 trials)"),
            ("primitives pruned", pct(ours["pruned_fraction"]), "27 %"),
            ("their mean success", pct(ours["pruned_mean_success"]), "30 %"),
            ("running rate holds 94 % from trial",
             str(ours["first_trial_running_rate_holds_0.94"] or "never"), "-")]
    width = max(len(r[0]) for r in rows) + 2
    lines = [f"{'':{width}}{'ours':>16}{'thesis':>22}"]
    lines += [f"{a:{width}}{b:>16}{c:>22}" for a, b, c in rows]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a small library, few trials (< 1 min)")
    parser.add_argument("--out", type=Path, default=None)
    parser.add_argument("--library", type=Path, default=None,
                        help="a movement library (or demonstrations file) instead of recording one")
    parser.add_argument("--demos-player", choices=("adaptive", "biomimetic"), default="biomimetic",
                        help="whose returns make the library (module docstring)")
    parser.add_argument("--trials", type=int, default=None)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    result = run(quick=args.quick, out=args.out, library=args.library,
                 demos_player=args.demos_player, trials=args.trials, seed=args.seed)
    print(json.dumps(result))


if __name__ == "__main__":
    main()
