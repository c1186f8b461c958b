"""Compliant mode: Drake's own contact holds the thesis's coefficients at typical impact speeds."""

from __future__ import annotations

import numpy as np
import pytest

from tabletennis.ball.flight import fly
from tabletennis.ball.model import BallState
from tabletennis.world.config import ImpactMode, WorldConfig

from .conftest import free_arm_world, held_arm_world

CFG = WorldConfig(mode=ImpactMode.COMPLIANT)
SCENE = CFG.scene


def _first(world, surface):
    found = [i for i in world.impacts if i.surface == surface]
    assert found, f"no {surface} impact among {[i.surface for i in world.impacts]}"
    return found[0]


def _table_bounce(v_contact):
    """Launches the ball so that it meets the table with velocity v_contact; returns the impact."""
    world = free_arm_world(CFG)
    p_contact = np.array([0.0, -1.0, SCENE.table_top_z + CFG.ball.radius])
    p0, v0 = fly(p_contact, np.asarray(v_contact, float), np.zeros(3), -0.15, CFG.ball, 1e-4)
    world.schedule_launch(BallState.make(0.0, p0, v0))
    world.advance_to(0.2)
    return _first(world, "table")


def test_vertical_table_restitution_at_a_drop_of_2_4_m_s():
    imp = _table_bounce([0.0, 0.0, -2.4])
    e = -imp.v_after[2] / imp.v_before[2]
    assert e == pytest.approx(0.92, abs=0.02)


def test_tangential_ratio_at_a_typical_serve_bounce():
    # A served ball meets the table at about 4 m/s along it and 3 m/s down (35-40 degrees).
    imp = _table_bounce([0.0, 4.0, -3.0])
    assert imp.v_after[1] / imp.v_before[1] == pytest.approx(0.73, abs=0.05)
    assert -imp.v_after[2] / imp.v_before[2] == pytest.approx(0.92, abs=0.03)


def _racket_restitution(speed):
    world = held_arm_world(CFG)
    world.advance_to(0.1)
    X = world.racket_pose_now()
    n = X.rotation().matrix()[:, 2]
    p_aim = X.translation() + n * (CFG.ball.radius + 0.5 * world.blade.thickness)
    p0, v0 = fly(p_aim, -speed * n, np.zeros(3), -0.02, CFG.ball, 1e-4)
    world.schedule_launch(BallState.make(0.12, p0, v0))
    world.advance_to(0.16)
    imp = _first(world, "racket")
    return -((imp.v_after - imp.v_surface) @ imp.n) / ((imp.v_before - imp.v_surface) @ imp.n)


def test_racket_restitution_at_3_m_s_and_where_compliant_contact_cannot_hold_it():
    assert _racket_restitution(3.0) == pytest.approx(0.78, abs=0.03)
    # Hunt-Crossley dissipation grows with speed: at 8 m/s the compliant racket is far too soft.
    # This is why event mode is the default for batch work.
    assert _racket_restitution(8.0) < 0.70
