"""A batch of episodes on K worker processes, written as they finish and resumable.

    rows = run_batch(scenario, balls=1000, workers=2, out=Path("out/eval"))

Each worker process builds one `episode.Session` from the scenario and runs the episodes it is handed;
serve `index`'s outcome depends only on (the scenario, index) (`episode.episode_seed`), so the rows do
not depend on the number of workers or on which worker ran which serve. Rows are appended to
`OUT/serves.jsonl` (one JSON object per line, in the order they finish) as soon as each finishes;
`OUT/scenario.yaml` holds the scenario the rows belong to. Run again with the same OUT, the batch
resumes: the serves already in serves.jsonl are kept (a line cut short by an interruption is dropped
and its serve run again), the rest are run, and no serve is lost or repeated. A resumed batch must
have the same scenario and player: a different one is an error naming the file, never a mixed result.

An episode that raises becomes an error row (result "error", with the traceback) and the batch goes
on. With `save_trajectories` each worker writes `OUT/trajectories/serve_NNNN.npz` (episode.py's
`trajectory_arrays`: t, q, v, tau, ball_p, ball_v, stage).
"""

from __future__ import annotations

import json
import multiprocessing
import os
import traceback
from collections.abc import Callable, Iterable
from pathlib import Path

import numpy as np

from tabletennis.errors import ConfigError, DataFormatError
from tabletennis.scenario import Scenario, dump_scenario, load_scenario

ROWS = "serves.jsonl"
SCENARIO = "scenario.yaml"
RUN = "run.json"
TRAJECTORIES = "trajectories"

# The worker process's session (built once by _init_worker).
_WORKER: dict = {}


def read_rows(path: Path) -> list[dict]:
    """The complete rows of a serves.jsonl (a last line cut short by an interruption is left out)."""
    if not path.is_file():
        return []
    rows = []
    lines = path.read_text().splitlines()
    for k, line in enumerate(lines):
        if not line.strip():
            continue
        try:
            row = json.loads(line)
        except json.JSONDecodeError:
            if k == len(lines) - 1:
                break   # the interrupted last write
            raise DataFormatError(f"{path}: line {k + 1} is not a JSON row: {line[:80]!r}") from None
        if not isinstance(row, dict) or not isinstance(row.get("index"), int):
            raise DataFormatError(f"{path}: line {k + 1} has no integer 'index': {line[:80]!r}")
        rows.append(row)
    return rows


def _rewrite(path: Path, rows: list[dict]) -> None:
    """Writes the complete rows again (drops a cut line before new rows are appended)."""
    tmp = path.with_suffix(".tmp")
    tmp.write_text("".join(json.dumps(r) + "\n" for r in rows))
    os.replace(tmp, path)


def _check_resume(out: Path, scenario: Scenario, run: dict) -> None:
    path = out / SCENARIO
    if path.is_file():
        previous = load_scenario(path)
        if previous != scenario:
            raise ConfigError(f"{path}: the batch in {out} was run with another scenario; use a new "
                              "output folder (its rows cannot be mixed with this run's)")
    prev_run = out / RUN
    if prev_run.is_file():
        old = json.loads(prev_run.read_text())
        for key in ("player",):
            if old.get(key) != run.get(key):
                raise ConfigError(f"{prev_run}: the batch in {out} was run with {key} "
                                  f"{old.get(key)!r}, not {run.get(key)!r}; use a new output folder")


def _init_worker(scenario_text: str, player: str, out: str | None, save: bool) -> None:
    import yaml

    from tabletennis.evaluation.episode import Session
    from tabletennis.scenario import scenario_from_dict

    scenario = scenario_from_dict(yaml.safe_load(scenario_text))
    _WORKER.update(session=Session(scenario, player=player), out=out, save=save)


def _run_one(index: int) -> dict:
    session = _WORKER["session"]
    try:
        if _WORKER["save"]:
            row, arrays = session.run(index, trajectories=True)
            folder = Path(_WORKER["out"]) / TRAJECTORIES
            folder.mkdir(parents=True, exist_ok=True)
            np.savez(folder / f"serve_{index:04d}.npz", **arrays)
        else:
            row = session.run(index)
    except Exception:   # an episode's failure is a row of the batch, not the batch's end
        row = {"index": int(index), "result": "error", "error": traceback.format_exc()}
    return row


def run_batch(scenario: Scenario, *, balls: int, workers: int = 1, out: Path | None = None,
              player: str = "biomimetic", save_trajectories: bool = False,
              progress: Callable[[dict, list[dict]], None] | None = None,
              indices: Iterable[int] | None = None) -> list[dict]:
    """Runs serves 0 .. balls - 1 (or `indices`) and returns all rows sorted by index (module
    docstring). progress(row, rows_so_far) is called in the main process after each serve."""
    if isinstance(balls, bool) or not isinstance(balls, int) or balls < 0:
        raise ConfigError(f"balls must be a non-negative integer, got {balls!r}")
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ConfigError(f"workers must be a positive integer, got {workers!r}")
    if save_trajectories and out is None:
        raise ConfigError("save_trajectories needs an output folder")
    wanted = list(range(balls)) if indices is None else sorted(set(int(i) for i in indices))
    done: list[dict] = []
    rows_path = None
    if out is not None:
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        run = {"player": player}
        _check_resume(out, scenario, run)
        dump_scenario(scenario, out / SCENARIO)
        (out / RUN).write_text(json.dumps(run) + "\n")
        rows_path = out / ROWS
        done = [r for r in read_rows(rows_path)]
        _rewrite(rows_path, done)
    have = {r["index"] for r in done}
    todo = [i for i in wanted if i not in have]
    rows = list(done)
    scenario_text = dump_scenario(scenario)
    init_args = (scenario_text, player, None if out is None else str(out), save_trajectories)

    def record(row: dict) -> None:
        rows.append(row)
        if rows_path is not None:
            with rows_path.open("a") as f:
                f.write(json.dumps(row) + "\n")
                f.flush()
        if progress is not None:
            progress(row, rows)

    if todo:
        if workers == 1:
            _init_worker(*init_args)
            try:
                for i in todo:
                    record(_run_one(i))
            finally:
                _WORKER.clear()
        else:
            ctx = multiprocessing.get_context("spawn")
            with ctx.Pool(workers, initializer=_init_worker, initargs=init_args) as pool:
                for row in pool.imap_unordered(_run_one, todo):
                    record(row)
    wanted_set = set(wanted)
    return sorted((r for r in rows if r["index"] in wanted_set), key=lambda r: r["index"])
