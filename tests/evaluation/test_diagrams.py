"""diagrams/ shows what runs: the committed structure of each drawn closed loop (its systems and their
connections) equals the structure `tabletennis render-diagrams` would draw now."""

from __future__ import annotations

import pytest

from tabletennis.evaluation.diagrams import DIAGRAMS, diagrams, structure


@pytest.fixture(scope="module")
def built():
    return diagrams()


@pytest.mark.parametrize("name", ["biomimetic_player", "biomimetic_player_true_state",
                                  "adaptive_player"])
def test_the_drawn_structure_is_the_structure_built_now(built, name):
    committed = (DIAGRAMS / f"{name}.structure.txt").read_text()
    assert committed == structure(built[name]), (
        f"diagrams/{name} is stale: run `tabletennis render-diagrams` and commit the result")
    for fmt in ("svg", "png"):
        assert (DIAGRAMS / f"{name}.{fmt}").is_file()


def test_every_system_drawn_is_named_in_the_readme(built):
    readme = (DIAGRAMS / "README.md").read_text()
    for name, diagram in built.items():
        for system in diagram.GetSystems():
            assert f"`{system.get_name()}`" in readme, (name, system.get_name())
