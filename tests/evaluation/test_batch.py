"""Batches: rows do not depend on the number of workers, an interrupted run resumes with every serve
exactly once, and an episode that raises becomes an error row while the batch goes on."""

from __future__ import annotations

import json

import pytest

from tabletennis.errors import ConfigError
from tabletennis.evaluation import batch as batch_module
from tabletennis.evaluation.batch import read_rows, run_batch
from tabletennis.evaluation.episode import Session
from tabletennis.scenario import Scenario

SCENARIO = Scenario(seed=5)
BALLS = 4


def _stable(rows):
    """Rows without wall times, as text (byte comparison)."""
    return [json.dumps({k: v for k, v in r.items() if k != "wall_s"}, sort_keys=True)
            for r in sorted(rows, key=lambda r: r["index"])]


def test_rows_are_byte_identical_with_one_and_two_workers(tmp_path):
    one = run_batch(SCENARIO, balls=BALLS, workers=1, out=tmp_path / "one")
    two = run_batch(SCENARIO, balls=BALLS, workers=2, out=tmp_path / "two")
    assert _stable(one) == _stable(two)
    assert _stable(read_rows(tmp_path / "two" / "serves.jsonl")) == _stable(two)
    assert {r["result"] for r in one} <= {"hit", "missed", "refused"}


def test_an_interrupted_batch_resumes_with_every_serve_exactly_once(tmp_path):
    out = tmp_path / "run"

    def stop_after_two(row, rows):
        if len(rows) == 2:
            raise KeyboardInterrupt   # as if the run were killed here

    with pytest.raises(KeyboardInterrupt):
        run_batch(SCENARIO, balls=BALLS, out=out, progress=stop_after_two)
    assert len(read_rows(out / "serves.jsonl")) == 2
    # A kill can also cut the last line short: it is dropped and its serve run again.
    with (out / "serves.jsonl").open("a") as f:
        f.write('{"index": 2, "result": "hi')
    rows = run_batch(SCENARIO, balls=BALLS, out=out)
    lines = read_rows(out / "serves.jsonl")
    assert sorted(r["index"] for r in lines) == list(range(BALLS))
    assert [r["index"] for r in rows] == list(range(BALLS))
    # A resumed batch with another scenario is refused, never mixed in.
    with pytest.raises(ConfigError, match="another scenario"):
        run_batch(Scenario(seed=6), balls=BALLS, out=out)


def test_an_episode_that_raises_is_an_error_row_and_the_batch_goes_on(tmp_path, monkeypatch):
    real_run = Session.run

    def flaky(self, index, **kwargs):
        if index == 1:
            raise RuntimeError("injected failure in serve 1")
        return real_run(self, index, **kwargs)

    monkeypatch.setattr(Session, "run", flaky)
    rows = run_batch(SCENARIO, balls=3, out=tmp_path / "run")
    assert [r["result"] == "error" for r in rows] == [False, True, False]
    assert "injected failure in serve 1" in rows[1]["error"]
    assert "Traceback" in rows[1]["error"]
    assert batch_module.read_rows(tmp_path / "run" / "serves.jsonl")[1]["index"] in (1, 2)
