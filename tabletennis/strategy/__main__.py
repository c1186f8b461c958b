"""Command line of the strategy package.

    python -m tabletennis.strategy simulate --out rallies.parquet [--quick] [--seed 0] [--control]
    python -m tabletennis.strategy learn --out reward.json [--data rallies.parquet] [--method MMS]
                                         [--horizon 3] [--quick] [--seed 0]

`simulate` plays the thesis 4.3.1 study (5 naive, 1 skilled, 1 expert against the fixed opponent, in
the three conditions) on the reference ball model and writes the subjects' strokes (.csv or
.parquet). `learn` learns a reward from such a file (or from a freshly simulated study) and writes
the reward file that `IrlStrategy` (and `tabletennis evaluate --strategy irl --reward FILE`) reads.
"""

from __future__ import annotations

import argparse
import sys

from tabletennis.errors import TableTennisError
from tabletennis.strategy import data as rd
from tabletennis.strategy.learned import learn_reward, save_reward
from tabletennis.strategy.matches import MatchSimulator, study_config
from tabletennis.strategy.players import CONTROL_EXPERT, THESIS_EXPERT, default_roster


def _simulate(quick: bool, seed: int, control: bool) -> rd.RallyData:
    sim = MatchSimulator(study_config(quick=quick, seed=seed))
    return sim.study(default_roster(CONTROL_EXPERT if control else THESIS_EXPERT, seed=seed)).data


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m tabletennis.strategy",
                                 description="Simulated table tennis studies and IRL rewards.")
    sub = ap.add_subparsers(dest="command", required=True)
    s = sub.add_parser("simulate", help="simulate the study and write its rally data")
    s.add_argument("--out", required=True, help="rally file to write (.csv or .parquet)")
    l_ = sub.add_parser("learn", help="learn a reward and write the reward file (JSON)")
    l_.add_argument("--out", required=True, help="reward file to write (.json)")
    l_.add_argument("--data", help="rally file to learn from (default: simulate a study)")
    l_.add_argument("--method", default="MMS", choices=("MMG", "MMS", "RE"))
    l_.add_argument("--horizon", type=int, default=3, help="MMS horizon H")
    for p in (s, l_):
        p.add_argument("--quick", action="store_true", help="one set per game")
        p.add_argument("--seed", type=int, default=0)
        p.add_argument("--control", action="store_true",
                       help="simulate with the control expert (no thesis key elements)")
    args = ap.parse_args(argv)
    try:
        if args.command == "simulate":
            data = _simulate(args.quick, args.seed, args.control)
            rd.write(data, args.out)
            print(f"wrote {len(data)} strokes to {args.out}")
            return 0
        data = rd.read(args.data) if args.data else _simulate(args.quick, args.seed, args.control)
        reward = learn_reward(data, args.method, args.horizon)
        save_reward(reward, args.out)
        print(f"wrote the {args.method} reward learned from {len(data)} strokes to {args.out}")
        return 0
    except TableTennisError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
