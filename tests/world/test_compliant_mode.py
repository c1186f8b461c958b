"""Compliant mode: Drake's own contact holds the thesis's coefficients at typical impact speeds.

Read from the impact records, which in this mode are the plant's states where each contact begins and
ends (world.ContactMonitor). tests/world/test_plant_coefficients.py measures both modes from plant
states sampled by the test itself.
"""

from __future__ import annotations

import pytest

from tabletennis.evaluation.calibration import racket_restitution, table_bounce
from tabletennis.world.config import ImpactMode, WorldConfig

CFG = WorldConfig(mode=ImpactMode.COMPLIANT)


def test_vertical_table_restitution_at_a_drop_of_2_4_m_s():
    assert table_bounce(CFG, [0.0, 0.0, -2.4]).normal == pytest.approx(0.92, abs=0.02)


def test_tangential_ratio_at_a_typical_serve_bounce():
    # A served ball meets the table at about 4 m/s along it and 3 m/s down (35-40 degrees).
    c = table_bounce(CFG, [0.0, 4.0, -3.0])
    assert c.tangential == pytest.approx(0.73, abs=0.05)
    assert c.normal == pytest.approx(0.92, abs=0.03)


def test_racket_restitution_at_3_m_s_and_where_compliant_contact_cannot_hold_it():
    assert racket_restitution(CFG, 3.0).normal == pytest.approx(0.78, abs=0.03)
    # Hunt-Crossley dissipation grows with speed: at 8 m/s the compliant racket is far too soft.
    # This is why event mode is the default for batch work.
    assert racket_restitution(CFG, 8.0).normal < 0.70
