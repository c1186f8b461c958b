"""Renders the assembled closed loops to diagrams/*.svg and *.png (needs Graphviz's `dot`).

    python diagrams/render.py
"""

from __future__ import annotations

import importlib.util
import shutil
import subprocess
from pathlib import Path

from tabletennis.world.config import ImpactMode, WorldConfig

HERE = Path(__file__).resolve().parent


def _example(name: str):
    spec = importlib.util.spec_from_file_location(name, HERE.parent / "examples" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def render() -> list[Path]:
    if shutil.which("dot") is None:
        raise SystemExit("Graphviz's `dot` is needed: apt-get install graphviz")
    written = []
    for mode in ImpactMode:
        world = _example("serve_balls").build(WorldConfig(mode=mode))
        dot = world.diagram.GetGraphvizString(max_depth=1)
        for fmt in ("svg", "png"):
            path = HERE / f"serve_balls_{mode.value}.{fmt}"
            subprocess.run(["dot", f"-T{fmt}", "-Gdpi=80", "-o", str(path)], input=dot.encode(),
                           check=True)
            written.append(path)
    return written


if __name__ == "__main__":
    for p in render():
        print(p)
