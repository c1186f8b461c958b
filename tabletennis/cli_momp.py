"""The learned player's commands and flags of `tabletennis` (cli.py registers them):

    tabletennis record-demos --balls N --out FILE.npz [--player biomimetic|adaptive] [--workers K]
                             [--seed S] [--library LIB.npz] [--limit M] [scenario flags]
    tabletennis learn --player momp --library FILE --trials N --seed S --out DIR
                      [--eval-balls M] [--window W] [momp flags] [scenario flags]
    tabletennis evaluate --player momp --library FILE [--momp-state FILE] ...

`record-demos` plays N serves with an analytical player (evaluation/demos.py; the batch and the
serves' trajectories in FILE's folder, `<stem>_serves/`, resumed if there), keeps the returns made
within the arm's limits as demonstrations (FILE: primitives/demonstrations.py's format) and learns one
hitting primitive per demonstration into a movement library (LIB, default `<stem>_library.npz`).
`learn` trains the momp player online (evaluation/learning.py; resumable in DIR). The momp flags:
--library (a movement library or a demonstrations file), --momp-state (a learned state to start
from), --meta analytic|crkr, --hitting-point plane|path, --start demonstrated|relative,
--duration mixture|feasible.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

from tabletennis.primitives.momp_config import (HittingPoint, MetaParameters, StartPosture,
                                                StrokeDuration)


def momp_flags(p, existing_file) -> None:
    p.add_argument("--library", type=existing_file, default=None, metavar="FILE.npz",
                   help="the momp player's movement library (or demonstrations file)")
    p.add_argument("--momp-state", type=existing_file, default=None, metavar="FILE.npz",
                   help="a learned state for the momp player to start from (learned_state.npz)")
    p.add_argument("--meta", choices=[m.value for m in MetaParameters], default=None,
                   help="the momp player's meta-parameters: analytic (planner + IK) or crkr")
    p.add_argument("--hitting-point", choices=[m.value for m in HittingPoint], default=None,
                   help="where the analytic meta-parameters meet the ball (path: adaptive)")
    p.add_argument("--start", choices=[m.value for m in StartPosture], default=None,
                   help="where the mixture's stroke starts")
    p.add_argument("--duration", choices=[m.value for m in StrokeDuration], default=None,
                   help="how long the mixture's stroke takes: mixture (the demonstrations' "
                        "durations mixed, the thesis) or feasible (shortened until it keeps the "
                        "arm's limits)")


def apply_momp_flags(args, scenario, parser):
    """The scenario with the momp flags applied; exits 2 naming --library when the momp player has
    no library."""
    changes = {}
    if getattr(args, "library", None) is not None:
        changes["library"] = str(Path(args.library).resolve())
    if getattr(args, "momp_state", None) is not None:
        changes["state"] = str(Path(args.momp_state).resolve())
    for flag, field, kind in (("meta", "meta_parameters", MetaParameters),
                              ("hitting_point", "hitting_point", HittingPoint),
                              ("start", "start", StartPosture),
                              ("duration", "duration", StrokeDuration)):
        if getattr(args, flag, None) is not None:
            changes[field] = kind(getattr(args, flag))
    if changes:
        scenario = dataclasses.replace(scenario, momp=dataclasses.replace(scenario.momp, **changes))
    if getattr(args, "player", None) == "momp" and scenario.momp.library is None:
        parser.error("argument --library: the momp player needs a movement library (FILE.npz from "
                     "tabletennis record-demos)")
    return scenario


def add_momp_commands(sub, *, scenario_flags, positive_int, seed, existing_file) -> None:
    rd = sub.add_parser("record-demos", help="record demonstrations from an analytical player's "
                        "returns and learn the movement library")
    rd.add_argument("--balls", type=positive_int, required=True, help="serves to play")
    rd.add_argument("--out", type=Path, required=True, metavar="FILE.npz",
                    help="the demonstrations file to write")
    rd.add_argument("--player", choices=("biomimetic", "adaptive"), default="biomimetic")
    rd.add_argument("--workers", type=positive_int, default=1)
    rd.add_argument("--seed", type=seed, default=None)
    rd.add_argument("--library", type=Path, default=None, metavar="LIB.npz",
                    help="the movement library to write (default: <stem>_library.npz)")
    rd.add_argument("--limit", type=positive_int, default=None,
                    help="keep at most this many demonstrations (the first returns)")
    scenario_flags(rd)

    ln = sub.add_parser("learn", help="train the momp player online (Algorithm 2)")
    ln.add_argument("--player", choices=("momp",), default="momp")
    ln.add_argument("--trials", type=positive_int, required=True)
    ln.add_argument("--seed", type=seed, default=None)
    ln.add_argument("--out", type=Path, required=True, help="output folder (resumed if it holds "
                    "a run of the same scenario)")
    ln.add_argument("--eval-balls", type=positive_int, default=200,
                    help="evaluation serves before and after learning (200)")
    ln.add_argument("--window", type=positive_int, default=100,
                    help="trials of the running success rate (100)")
    momp_flags(ln, existing_file)
    scenario_flags(ln)


def record_demos(args, parser, scenario) -> int:
    from tabletennis.evaluation.demos import record_demonstrations
    from tabletennis.primitives.demonstrations import (library_from_demonstrations,
                                                       save_demonstrations)
    from tabletennis.primitives.library import save_library

    out: Path = args.out
    if out.suffix != ".npz":
        parser.error(f"argument --out: expected a FILE.npz, got {str(out)!r}")
    out.parent.mkdir(parents=True, exist_ok=True)
    work = out.with_name(out.stem + "_serves")
    library = args.library or out.with_name(out.stem + "_library.npz")
    demos, rows = record_demonstrations(scenario, balls=args.balls, work=work, player=args.player,
                                        workers=args.workers, limit=args.limit)
    if not demos:
        print(f"tabletennis record-demos: none of the {len(rows)} serves was returned within the "
              f"arm's limits; no demonstrations to write", flush=True)
        return 1
    save_demonstrations(out, demos)
    save_library(library, library_from_demonstrations(demos))
    returned = sum(bool(r.get("on_court")) for r in rows)
    print(f"{len(rows)} serves, {returned} returned, {len(demos)} demonstrations "
          f"({args.player}): {out}")
    print(f"movement library of {len(demos)} hitting primitives: {library}")
    return 0


def learn(args, parser, scenario) -> int:
    from tabletennis.evaluation.learning import LearnConfig, Learner

    def progress(name, k, n, row=None):
        if name == "trial" and (k % 50 == 0 or k == n):
            print(f"trial {k}/{n}: running success {row['running_success_rate']:.0%}, "
                  f"{row['primitives_alive']} primitives alive", flush=True)

    config = LearnConfig(trials=args.trials, eval_balls=args.eval_balls, window=args.window,
                         eval_offset=max(1_000_000, args.trials))
    summary = Learner(scenario, args.out, config).run(progress)
    print(json.dumps(summary, indent=2))
    print(f"summary: {args.out / 'summary.json'}")
    return 0
