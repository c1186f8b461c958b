"""Two versions of the closed loop side by side, serve by serve: the CPU time each serve takes in
each, and whether their rows differ.

    .venv/bin/python benchmarks/ab_serves.py [--quick] [--player biomimetic|adaptive|momp]
                                             [--library FILE.npz] [--first K] [--serves N]
                                             [--scenario-a FILE.yaml] [--scenario-b FILE.yaml]
                                             [--switch MODULE:NAME]

This machine's speed drifts by up to 1.5x within an hour (benchmarks/README.md), so two runs one
after the other cannot show a change of a few per cent. Here both versions live in one process as
two sessions, A and B (each its own world and player, built from scenario A and scenario B), and
each serve is played on both in alternating order (A then B for even positions, B then A for odd
ones), so that the drift falls on both alike; an even number of serves also balances the order
(the second of a pair tends to run faster: 3 serves of one version against itself gave 0.92).
--switch MODULE:NAME names a module-level flag that is False while A plays and True while B plays:
how a compiled path is compared with the code it replaces (e.g.
tabletennis.ball.model:_FREE_FLIGHT, tabletennis.quintic:_COMPILED). Rows are compared with their
wall times left out: an exact change leaves every row as it was.

Last line, JSON: `serves`, `first`, `cpu_s_per_serve_a`, `cpu_s_per_serve_b`, `cpu_ratio` (B over
A), `rows_differing` and `differing` (their serve indices). --quick: 4 serves with A and B the
same, which shows the method's own noise (a ratio near 1, no row differing).
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib
import json
import time
from pathlib import Path

from tabletennis.errors import ConfigError
from tabletennis.evaluation.episode import PLAYERS, Session
from tabletennis.scenario import Scenario, scenario_or_default


def _flag(spec: str):
    """(module, name) of a boolean module-level flag 'MODULE:NAME'; ValueError saying why not."""
    module_name, sep, name = spec.partition(":")
    if not sep or not module_name or not name:
        raise ValueError(f"{spec!r} is not MODULE:NAME")
    try:
        module = importlib.import_module(module_name)
    except ImportError as e:
        raise ValueError(f"no module {module_name!r} ({e})") from None
    if not isinstance(getattr(module, name, None), bool):
        raise ValueError(f"{module_name}.{name} is not a boolean flag")
    return module, name


def run(*, scenario_a=None, scenario_b=None, player: str = "biomimetic", first: int = 1,
        serves: int = 20, switch=None, verbose: bool = True) -> dict:
    """Plays serves first .. first + serves - 1 on both sessions (module docstring). switch:
    (module, name) or None."""
    sessions = {"a": Session(scenario_a or Scenario(), player=player),
                "b": Session(scenario_b or Scenario(), player=player)}
    saved = getattr(*switch) if switch is not None else None

    def play(which: str, index: int):
        if switch is not None:
            setattr(*switch, which == "b")
        t0 = time.process_time()
        row = sessions[which].run(index)
        return time.process_time() - t0, {k: v for k, v in row.items() if k != "wall_s"}

    try:
        play("a", 0)   # warm up both (first solves, compiled code, caches)
        play("b", 0)
        cpu = {"a": 0.0, "b": 0.0}
        differing = []
        for j, index in enumerate(range(first, first + serves)):
            rows = {}
            for which in (("a", "b") if j % 2 == 0 else ("b", "a")):
                dt, rows[which] = play(which, index)
                cpu[which] += dt
            if rows["a"] != rows["b"]:
                differing.append(index)
            if verbose:
                print(f"serve {index}: {rows['a']['result']} / {rows['b']['result']}"
                      f"{'' if rows['a'] == rows['b'] else '  (rows differ)'}", flush=True)
    finally:
        if switch is not None:
            setattr(*switch, saved)
    out = {"serves": serves, "first": first, "cpu_s_per_serve_a": cpu["a"] / serves,
           "cpu_s_per_serve_b": cpu["b"] / serves, "cpu_ratio": cpu["b"] / cpu["a"],
           "rows_differing": len(differing), "differing": differing}
    if verbose:
        print(f"CPU a serve: A {out['cpu_s_per_serve_a']:.4f} s, B {out['cpu_s_per_serve_b']:.4f} "
              f"s, ratio {out['cpu_ratio']:.3f}; rows differing: {len(differing)} of {serves}")
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="4 serves, A and B the same")
    parser.add_argument("--player", default="biomimetic", choices=sorted(PLAYERS))
    parser.add_argument("--library", type=Path, default=None,
                        help="the momp player's movement library (tabletennis record-demos)")
    parser.add_argument("--first", type=int, default=1, help="the first serve's index")
    parser.add_argument("--serves", type=int, default=None, help="how many serves (default 20)")
    parser.add_argument("--scenario-a", type=Path, default=None, metavar="FILE.yaml")
    parser.add_argument("--scenario-b", type=Path, default=None, metavar="FILE.yaml")
    parser.add_argument("--switch", default=None, metavar="MODULE:NAME",
                        help="a module's boolean flag: False for A, True for B")
    args = parser.parse_args()
    serves = args.serves if args.serves is not None else (4 if args.quick else 20)
    if serves < 1:
        parser.error(f"argument --serves: must be at least 1, got {serves}")
    if args.first < 0:
        parser.error(f"argument --first: must be a serve index >= 0, got {args.first}")
    switch = None
    if args.switch is not None:
        try:
            switch = _flag(args.switch)
        except ValueError as e:
            parser.error(f"argument --switch: {e}")
    scenarios = []
    for name, path in (("--scenario-a", args.scenario_a), ("--scenario-b", args.scenario_b)):
        try:
            scenario = scenario_or_default(path)
        except ConfigError as e:
            parser.error(f"argument {name}: {e}")
        if args.library is not None:
            scenario = dataclasses.replace(scenario, momp=dataclasses.replace(
                scenario.momp, library=str(args.library.resolve())))
        if args.player == "momp" and scenario.momp.library is None:
            parser.error("argument --library: the momp player needs a movement library")
        scenarios.append(scenario)
    print(json.dumps(run(scenario_a=scenarios[0], scenario_b=scenarios[1], player=args.player,
                         first=args.first, serves=serves, switch=switch)))


if __name__ == "__main__":
    main()
