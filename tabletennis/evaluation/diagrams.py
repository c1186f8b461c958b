"""The pictures in diagrams/: the assembled closed loops drawn by Drake's Graphviz export, and their
structure (systems and connections) as text, which a test compares with what would be drawn now.

    tabletennis render-diagrams [--out DIR]

Drawn: `biomimetic_player` (the world, the camera + EKF + predictor, the stage machine, the
controller: what `tabletennis evaluate` runs), `biomimetic_player_true_state` (the true ball state
in place of the camera and the filter) and `adaptive_player` (the same loop with the predictor of
the whole path and the adaptive stage machine). Each picture goes with `NAME.structure.txt`: one line per
system (`system NAME TYPE`) and per connection (`connect SYSTEM.PORT -> SYSTEM.PORT`), sorted; Graphviz
text itself carries memory addresses and cannot be compared. PNG and SVG need Graphviz's `dot`
(Debian: graphviz); the structure files do not.
"""

from __future__ import annotations

import dataclasses
import shutil
import subprocess
from pathlib import Path

from tabletennis.errors import TableTennisError
from tabletennis.perception.config import PerceptionSource
from tabletennis.scenario import Scenario

DIAGRAMS = Path(__file__).resolve().parents[2] / "diagrams"


def player_diagram(scenario: Scenario, player: str = "biomimetic"):
    """The closed loop `tabletennis evaluate --player PLAYER` runs (without its loggers), built and
    finalized (player: biomimetic or adaptive)."""
    from tabletennis.players.adaptive import add_adaptive_player
    from tabletennis.players.biomimetic import add_biomimetic_player
    from tabletennis.world.world import World

    add = {"biomimetic": add_biomimetic_player, "adaptive": add_adaptive_player}[player]
    world = World(scenario.world)
    player = add(world.builder, world, scenario)
    world.finalize(player.waiting_posture)
    return world.diagram


def structure(diagram) -> str:
    """The diagram's systems and connections, one sorted line each (module docstring)."""
    lines = [f"system {s.get_name()} {type(s).__name__}" for s in diagram.GetSystems()]
    for (dst_sys, dst_port), (src_sys, src_port) in _connections(diagram):
        lines.append(f"connect {src_sys}.{src_port} -> {dst_sys}.{dst_port}")
    return "\n".join(sorted(lines)) + "\n"


def _connections(diagram):
    out = []
    for input_locator, output_locator in diagram.connection_map().items():
        dst, i = input_locator
        src, o = output_locator
        out.append(((dst.get_name(), dst.get_input_port(i).get_name()),
                    (src.get_name(), src.get_output_port(o).get_name())))
    return out


def diagrams(scenario: Scenario | None = None) -> dict[str, object]:
    """name -> built diagram, for every picture in diagrams/."""
    scenario = scenario or Scenario()
    true_state = dataclasses.replace(scenario, perception=dataclasses.replace(
        scenario.perception, source=PerceptionSource.TRUE))
    return {"biomimetic_player": player_diagram(scenario),
            "biomimetic_player_true_state": player_diagram(true_state),
            "adaptive_player": player_diagram(scenario, "adaptive")}


def render(out: Path | None = None, *, pictures: bool = True) -> list[Path]:
    """Writes NAME.structure.txt (and, with Graphviz, NAME.svg / NAME.png) for each diagram."""
    out = Path(out) if out is not None else DIAGRAMS
    out.mkdir(parents=True, exist_ok=True)
    if pictures and shutil.which("dot") is None:
        raise TableTennisError("Graphviz's `dot` is needed to draw the diagrams (Debian: apt-get "
                               "install graphviz); the structure files need nothing")
    written = []
    for name, diagram in diagrams().items():
        path = out / f"{name}.structure.txt"
        path.write_text(structure(diagram))
        written.append(path)
        if pictures:
            dot = diagram.GetGraphvizString(max_depth=1)
            for fmt in ("svg", "png"):
                path = out / f"{name}.{fmt}"
                subprocess.run(["dot", f"-T{fmt}", "-Gdpi=70", "-o", str(path)],
                               input=dot.encode(), check=True)
                written.append(path)
    return written
