"""The main job: serves land where the launcher predicted, and the recording is one HTML file."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "serve_balls.py"


def _load():
    spec = importlib.util.spec_from_file_location("serve_balls", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("mode", ["event", "compliant"])
def test_serves_bounce_where_predicted_and_a_recording_is_written(tmp_path, mode):
    out = tmp_path / "session.html"
    summary = _load().run(serves=2, mode=mode, seed=3, out=out, verbose=False)
    assert summary["serves"] == 2
    assert summary["bounced_on_robot_half"] == 2
    # Event mode flies and bounces with the launcher's own model: sub-millimetre. Compliant contact
    # reaches the same first bounce through Drake's integrator: within a centimetre.
    assert summary["max_bounce_error_mm"] < (1.0 if mode == "event" else 10.0)
    html = out.read_text()
    assert html.lstrip().lower().startswith("<!doctype html") or "<html" in html[:2000].lower()
    assert len(html) > 100_000   # the viewer and the animation are inlined: works offline


def test_same_seed_same_session():
    run = _load().run
    a = run(serves=2, seed=5, out=None, verbose=False)
    b = run(serves=2, seed=5, out=None, verbose=False)
    assert a["rows"] == b["rows"]
