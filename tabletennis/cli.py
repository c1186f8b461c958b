"""The `tabletennis` command (also `python -m tabletennis`).

    tabletennis evaluate --player biomimetic --balls N --seed S --workers K --out DIR
                         [--scenario FILE.yaml] [--launcher random|fixed|oscillating|replay]
                         [--states FILE.json] [--area WxH] [--spin none|top|back|side]
                         [--spin-rate R] [--perception noisy|true] [--impacts event|compliant]
                         [--strategy uniform|irl] [--reward FILE.json]
                         [--record FILE.html] [--record-serves LIST] [--save-trajectories]
                         [--plots | --no-plots]
    tabletennis play [--player biomimetic|adaptive] [--balls N] [--seed S] [--scenario FILE.yaml]
                     [--host HOST] [--port PORT] [--rate R]
    tabletennis render-diagrams [--out DIR]
    tabletennis record-demos ..., tabletennis learn ... (the learned player: cli_momp.py)

`evaluate` runs a batch (evaluation/batch.py: resumable, K worker processes, DIR/serves.jsonl as serves
finish), prints our figures beside the thesis's and writes DIR/summary.json, the plots (DIR/*.png) and,
with --record, a self-contained Meshcat HTML replay of the chosen serves (default: the first three).
The flags override the scenario's values; --seed replaces the scenario's seed (and the component seeds
derived from it). --strategy picks where the returns are aimed: uniform (the thesis's draws, the
default) or irl, the target of highest learned reward against an opponent drawn per ball, from the
reward file --reward (python -m tabletennis.strategy learn writes one); every command that takes the
scenario flags takes these. Bad arguments exit with status 2 and a message naming the argument.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time
from pathlib import Path

from tabletennis.ball.spin import SpinKind
from tabletennis.cli_momp import (add_momp_commands, apply_momp_flags, learn, momp_flags,
                                  record_demos)
from tabletennis.errors import ConfigError, DataFormatError, TableTennisError
from tabletennis.perception.config import PerceptionSource
from tabletennis.planning.strategy import StrategyKind
from tabletennis.scenario import Scenario, load_scenario
from tabletennis.world.config import ImpactMode
from tabletennis.world.launcher import ServeMode
from tabletennis.world.replay import ReplayConfig

PLAYERS = ("biomimetic", "adaptive", "momp")
DEFAULT_RECORDED = 3


# Argument types: each raises argparse.ArgumentTypeError naming what was expected ----------------

def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return value


def _seed(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {text!r}")
    return value


def _nonnegative_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number >= 0, got {text!r}") from None
    if not (math.isfinite(value) and value >= 0.0):
        raise argparse.ArgumentTypeError(f"expected a number >= 0, got {text!r}")
    return value


def _area(text: str) -> tuple[float, float]:
    parts = text.lower().split("x")
    try:
        w, h = (float(p) for p in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected WIDTHxHEIGHT in metres (e.g. 2x0.75), got {text!r}") from None
    if not (w >= 0 and h > 0):
        raise argparse.ArgumentTypeError(f"expected a width >= 0 and a height > 0, got {text!r}")
    return w, h


def _rate(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a spin rate in rad/s, got {text!r}") from None


def _serve_list(text: str) -> list[int]:
    try:
        values = [int(p) for p in text.split(",") if p.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected serve indices separated by commas (e.g. 0,3,7), got {text!r}") from None
    if not values or any(v < 0 for v in values):
        raise argparse.ArgumentTypeError(f"expected non-negative serve indices, got {text!r}")
    return values


def _existing_file(text: str) -> Path:
    path = Path(text)
    if not path.is_file():
        raise argparse.ArgumentTypeError(f"no such file: {text!r}")
    return path


def _values(enum_cls) -> list[str]:
    return [m.value for m in enum_cls]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="tabletennis", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    ev = sub.add_parser("evaluate", help="run a batch of serves and report the figures")
    ev.add_argument("--player", choices=PLAYERS, default="biomimetic")
    ev.add_argument("--balls", type=_positive_int, default=20, help="serves to play (20)")
    ev.add_argument("--seed", type=_seed, default=None, help="the scenario's seed (its own if not "
                    "given)")
    ev.add_argument("--workers", type=_positive_int, default=1, help="worker processes (1)")
    ev.add_argument("--out", type=Path, required=True, help="output folder (resumed if it holds "
                    "a run of the same scenario)")
    _scenario_flags(ev)
    ev.add_argument("--record", type=Path, default=None, metavar="FILE.html",
                    help="write a Meshcat HTML replay of the recorded serves")
    ev.add_argument("--record-serves", type=_serve_list, default=None, metavar="LIST",
                    help=f"serves to record, e.g. 0,3,7 (default: the first {DEFAULT_RECORDED})")
    ev.add_argument("--save-trajectories", action="store_true",
                    help="write DIR/trajectories/serve_NNNN.npz per serve")
    ev.add_argument("--plots", action=argparse.BooleanOptionalAction, default=True,
                    help="write the PNG plots into DIR (default: on)")
    momp_flags(ev, _existing_file)

    pl = sub.add_parser("play", help="a few serves in the live Meshcat viewer, at real time")
    pl.add_argument("--player", choices=[p for p in PLAYERS if p != "momp"], default="adaptive")
    pl.add_argument("--balls", type=_positive_int, default=5)
    pl.add_argument("--seed", type=_seed, default=None)
    _scenario_flags(pl)
    pl.add_argument("--host", default="127.0.0.1",
                    help="the address the viewer listens on (default: loopback only)")
    pl.add_argument("--port", type=_positive_int, default=None)
    pl.add_argument("--rate", type=_nonnegative_float, default=1.0,
                    help="target real-time rate (1; 0: as fast as it runs)")

    add_momp_commands(sub, scenario_flags=_scenario_flags, positive_int=_positive_int, seed=_seed,
                      existing_file=_existing_file)

    rd = sub.add_parser("render-diagrams", help="draw the assembled closed loops into diagrams/")
    rd.add_argument("--out", type=Path, default=None, help="the folder (default: diagrams/)")
    return parser


def _scenario_flags(p: argparse.ArgumentParser) -> None:
    p.add_argument("--scenario", type=_existing_file, default=None, metavar="FILE.yaml")
    p.add_argument("--launcher", choices=_values(ServeMode), default=None)
    p.add_argument("--states", type=_existing_file, default=None, metavar="FILE.json",
                   help="measured ball states to replay (with --launcher replay)")
    p.add_argument("--area", type=_area, default=None, metavar="WxH",
                   help="the served area at the robot's end, e.g. 2x0.75 [m]")
    p.add_argument("--spin", choices=_values(SpinKind), default=None)
    p.add_argument("--spin-rate", type=_rate, default=None, metavar="R", help="rad/s")
    p.add_argument("--perception", choices=_values(PerceptionSource), default=None)
    p.add_argument("--impacts", choices=_values(ImpactMode), default=None)
    p.add_argument("--strategy", choices=_values(StrategyKind), default=None,
                   help="where the returns are aimed: uniform (thesis 2.3.3, the default) or irl "
                        "(the learned reward of --reward)")
    p.add_argument("--reward", type=Path, default=None, metavar="FILE.json",
                   help="the reward file the irl strategy maximises (python -m "
                        "tabletennis.strategy learn)")


def scenario_from_args(args, parser: argparse.ArgumentParser) -> Scenario:
    """The scenario the flags ask for; a bad combination exits 2 naming the flag."""
    try:
        scenario = load_scenario(args.scenario) if args.scenario else Scenario()
    except ConfigError as e:
        parser.error(f"argument --scenario: {e}")
    launcher = scenario.launcher
    changes = {}
    if args.launcher is not None:
        changes["mode"] = ServeMode(args.launcher)
    if args.states is not None:
        changes["replay"] = ReplayConfig(path=str(args.states))
        changes.setdefault("mode", ServeMode.REPLAY)
    elif (changes.get("mode") is ServeMode.REPLAY and launcher.replay is None):
        parser.error("argument --launcher: replay needs --states FILE.json (measured ball states)")
    if args.area is not None:
        changes["target_size"] = args.area
    if args.spin is not None:
        changes["spin"] = SpinKind(args.spin)
        if args.spin_rate is None and changes["spin"] is not SpinKind.NONE:
            changes["spin_rate"] = 314.0   # about 3000 rpm
        elif changes["spin"] is SpinKind.NONE:
            changes["spin_rate"] = 0.0
    if args.spin_rate is not None:
        if (changes.get("spin", launcher.spin)) is SpinKind.NONE:
            parser.error("argument --spin-rate: needs --spin top, back or side")
        changes["spin_rate"] = args.spin_rate
    try:
        if changes:
            launcher = dataclasses.replace(launcher, **changes)
        world = scenario.world
        if args.impacts is not None:
            world = dataclasses.replace(world, mode=ImpactMode(args.impacts))
        if launcher.spin is not SpinKind.NONE and not world.ball.magnus:
            # A spinning serve curves in the world: Magnus lift on (the filter stays spin-free).
            world = dataclasses.replace(world, ball=dataclasses.replace(world.ball, magnus=True))
        perception = scenario.perception
        if args.perception is not None:
            perception = dataclasses.replace(perception, source=PerceptionSource(args.perception))
        scenario = dataclasses.replace(scenario, launcher=launcher, world=world,
                                       perception=perception)
        if args.seed is not None:
            scenario = scenario.with_seed(args.seed)
        scenario = _apply_strategy(args, scenario, parser)
        scenario = apply_momp_flags(args, scenario, parser)
    except ConfigError as e:
        flag = next((f for f in ("--area", "--spin-rate", "--spin", "--states")
                     if f.lstrip("-").replace("-", "_") in str(e)), "the flags")
        parser.error(f"argument {flag}: {e}")
    return scenario


def _apply_strategy(args, scenario: Scenario, parser) -> Scenario:
    """The scenario with --strategy / --reward applied; exits 2 naming --reward (or --scenario, when
    the file named the reward) if the irl strategy has no readable reward file."""
    from tabletennis.strategy.learned import load_reward

    cfg = scenario.planner.strategy
    kind = StrategyKind(args.strategy) if args.strategy is not None else cfg.kind
    reward = cfg.reward
    if kind is StrategyKind.UNIFORM:
        if args.reward is not None:
            parser.error("argument --reward: only the irl strategy reads a reward file "
                         "(add --strategy irl)")
        reward = None
    elif args.reward is not None:
        reward = str(args.reward.resolve())
    elif reward is None:
        parser.error("argument --reward: --strategy irl needs the reward file it maximises "
                     "(--reward FILE.json, e.g. from python -m tabletennis.strategy learn)")
    if kind is StrategyKind.IRL:
        try:
            load_reward(reward)
        except DataFormatError as e:
            parser.error(f"argument {'--reward' if args.reward is not None else '--scenario'}: {e}")
    if kind is cfg.kind and reward == cfg.reward:
        return scenario
    strategy = dataclasses.replace(cfg, kind=kind, reward=reward)
    return dataclasses.replace(scenario, planner=dataclasses.replace(scenario.planner,
                                                                     strategy=strategy))


# Commands ------------------------------------------------------------------------------------------

def _progress(total: int):
    from tqdm import tqdm

    bar = tqdm(total=total, unit="serve", dynamic_ncols=True)

    def update(row, rows):
        n = len(rows)
        bar.update(1)
        hits = sum(r["result"] == "hit" for r in rows)
        court = sum(bool(r.get("on_court")) for r in rows)
        bar.set_postfix(hit=f"{hits / n:.0%}", on_court=f"{court / n:.0%}")

    return bar, update


def evaluate(args, parser) -> int:
    from tabletennis.evaluation.batch import read_rows, run_batch, ROWS
    from tabletennis.evaluation.report import summary, table

    scenario = scenario_from_args(args, parser)
    out: Path = args.out
    already = len({r["index"] for r in read_rows(out / ROWS)
                   if r["index"] < args.balls}) if (out / ROWS).is_file() else 0
    bar, update = _progress(args.balls)
    bar.update(already)
    wall0 = time.perf_counter()
    try:
        rows = run_batch(scenario, balls=args.balls, workers=args.workers, out=out,
                         player=args.player, save_trajectories=args.save_trajectories,
                         progress=update)
    except ConfigError as e:
        bar.close()
        parser.error(f"argument --out: {e}")
    finally:
        bar.close()
    wall = time.perf_counter() - wall0
    ran = args.balls - already
    s = summary(rows, workers=args.workers)
    if ran > 0:
        s["wall_s_per_serve"] = wall / ran
    s["workers"] = args.workers
    s["player"] = args.player
    s["perception"] = scenario.perception.source.value
    (out / "summary.json").write_text(json.dumps(s, indent=2) + "\n")
    print(table(s, true_state=scenario.perception.source is PerceptionSource.TRUE))
    if args.plots:
        from tabletennis.evaluation.plots import write_plots
        for path in write_plots(rows, scenario, out):
            print(f"plot: {path}")
    if args.record is not None:
        from tabletennis.evaluation.recording import record
        serves = args.record_serves or list(range(min(DEFAULT_RECORDED, args.balls)))
        path = record(scenario, serves, args.record, player=args.player)
        print(f"recording: {path} (serves {', '.join(map(str, serves))}; open it in a browser)")
    print(f"summary: {out / 'summary.json'}")
    return 0


def play(args, parser) -> int:
    from pydrake.geometry import Meshcat, MeshcatParams

    from tabletennis.evaluation.episode import Session

    scenario = scenario_from_args(args, parser)
    params = MeshcatParams()
    params.host = args.host
    if args.port is not None:
        params.port = args.port
    meshcat = Meshcat(params)
    print(f"viewer: {meshcat.web_url()}", flush=True)
    session = Session(scenario, player=args.player, meshcat=meshcat)
    session.world.simulator.set_target_realtime_rate(args.rate)
    for k in range(args.balls):
        row = session.run(k)
        print(f"serve {k}: {row['result']}"
              + (f", landed {row['landing']}" if row["result"] == "hit" else "")
              + (f", aimed at {row['p_WTarget'][:2]} against the opponent at "
                 f"{row['p_WOpponent']}" if row.get("p_WOpponent") else "")
              + (f" ({row['reason']})" if row.get("reason") else ""), flush=True)
    return 0


def render_diagrams(args, parser) -> int:
    from tabletennis.evaluation.diagrams import render

    for path in render(args.out):
        print(path)
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    command = {"evaluate": evaluate, "play": play, "render-diagrams": render_diagrams,
               "record-demos": lambda a, p: record_demos(a, p, scenario_from_args(a, p)),
               "learn": lambda a, p: learn(a, p, scenario_from_args(a, p))}
    try:
        return command[args.command](args, parser)
    except TableTennisError as e:
        print(f"tabletennis {args.command}: {e}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
