"""The table clearance of postures and segments (planning/clearance.py), and the stage machine's
safety stop on a scripted motion into the table."""

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from tabletennis.evaluation.contacts import ArmContacts
from tabletennis.frames import SceneConfig
from tabletennis.planning.clearance import (BLADE_RADIUS, BLADE_THICKNESS, ClearanceConfig,
                                            TableClearance)
from tabletennis.planning.config import StageMachineConfig
from tabletennis.planning.stage_machine import Plan, Stage, StageMachine
from tabletennis.planning.strokes import READY
from tabletennis.quintic import Segment, Segments

from .test_stage_machine import StubPlanner

MODELS = Path(__file__).resolve().parents[2] / "models"
SCENE = SceneConfig()
ZERO = TableClearance(ClearanceConfig(link_margin=0.0, blade_margin=0.0), scene=SCENE)


def test_the_blade_constants_are_the_model_files():
    root = ET.parse(MODELS / "racket.sdf").getroot()
    cyl = root.find(".//collision[@name='blade_collision']/geometry/cylinder")
    assert float(cyl.find("radius").text) == pytest.approx(BLADE_RADIUS)
    assert float(cyl.find("length").text) == pytest.approx(BLADE_THICKNESS)


def _near_table_postures(n=6000, seed=3):
    """Postures inside the joint limits whose blade centre lies within 8 cm of the table top, over
    or near the table (the postures where the check matters)."""
    rng = np.random.default_rng(seed)
    lim = ZERO.limits
    out = []
    for q in rng.uniform(lim.q_lo, lim.q_hi, size=(n, 7)):
        c = ZERO._centre(q)
        if abs(c[2] - SCENE.table_top_z) < 0.08 and c[1] < SCENE.y_robot_end + 0.1 and abs(
                c[0]) < 0.5 * SCENE.table_width + 0.1:
            out.append(q)
    return out


def test_a_tilted_blade_is_caught_where_its_centre_is_clear():
    """The old check (the blade's centre and three link frames 3 cm over the table) passed postures
    whose blade rim or link shapes were in the table; the geometry check flags every one of them
    that the world's own contact query sees in the table."""
    contacts = ArmContacts(SCENE)
    centre_clear_but_touching = 0
    for q in _near_table_postures():
        depth, _ = contacts.depths(q[None])
        c = ZERO._centre(q)
        over = abs(c[0]) <= 0.5 * SCENE.table_width and c[1] <= SCENE.y_robot_end
        if depth > 0.0:
            why = ZERO.violation(q)
            assert "(from the table): " in why or "under the table" in why
            if not (over and c[2] < SCENE.table_top_z + 0.03):
                centre_clear_but_touching += 1
        else:
            assert ZERO.distance(q) >= -1e-9
    assert centre_clear_but_touching > 10


def _posture_in_table():
    for q in _near_table_postures():
        if ("blade_collision (from the table)" in ZERO.violation(q)
                and ZERO._centre(q)[1] < SCENE.y_robot_end - 0.2):
            return q
    raise AssertionError("no posture with the blade in the table")


def test_a_dip_between_the_first_samples_is_found():
    deep = _posture_in_table()
    high = ZERO.lift(deep, 0.3)
    assert ZERO.violation(high) == "" and ZERO.violation(deep) != ""
    # Out and back in 0.4 s: the ends are clear; checked at its ends only, the refinement must
    # find the dip.
    down = Segment.make(0.0, 0.2, high, 0.0, 0.0, deep, 0.0, 0.0)
    up = Segment.make(0.2, 0.4, deep, 0.0, 0.0, high, 0.0, 0.0)
    coarse = TableClearance(ClearanceConfig(link_margin=0.0, blade_margin=0.0, samples=2),
                            scene=SCENE)
    why = coarse.segment_violation(Segments((down, up)))
    assert "(from the table): " in why and "mm inside" in why


def test_lift_raises_the_blade():
    q = np.array(READY)
    c0 = ZERO._centre(q)
    c1 = ZERO._centre(ZERO.lift(q, 0.1))
    assert c1[2] - c0[2] == pytest.approx(0.1, abs=0.006)
    assert c1[1] - c0[1] == pytest.approx(0.1, abs=0.006)


def test_the_safety_stop_keeps_a_motion_aimed_into_the_table_out_of_it():
    deep = _posture_in_table()
    config = StageMachineConfig(waiting="ready")
    sm = StageMachine(StubPlanner(), config)
    ctx = sm.CreateDefaultContext()
    for port in (sm.valid_input, sm.t_hit_input):
        port.FixValue(ctx, [0.0])
    for port in (sm.p_WHit_input, sm.v_WHit_input):
        port.FixValue(ctx, np.zeros(3))
    sm.arm_state_input.FixValue(ctx, np.r_[READY, np.zeros(7)])
    sim = Simulator(sm, ctx)
    sim.Initialize()
    # A scripted finish from READY into the table in 0.8 s.
    plan = Plan(Segment.make(0.0, 0.8, READY, 0.0, 0.0, deep, 0.0, 0.0))
    sm.set_stage_and_plan(sim.get_mutable_context(), Stage.FINISHING, plan)
    lowest = np.inf
    for t in np.arange(0.002, 4.0, 0.002):
        sim.AdvanceTo(t)
        q = sm.desired_state_output.Eval(sim.get_context())[:7]
        lowest = min(lowest, ZERO.distance(q))
    final = sm.plan(sim.get_context())
    assert final.safety_stops == 1
    assert "safety stop" in final.last_reason
    assert lowest > 0.0                       # the desired motion never reached the table
    assert np.allclose(q, READY, atol=1e-6)   # and it went back to rest


def test_a_posture_asked_for_again_after_another_is_measured_again():
    """The last posture's pairs are remembered (an arm at rest is asked about the same posture every
    safety period); a posture set by anything else in between must not leave them standing, or the
    blade's depth under the table would be read at that other posture."""
    under = next(q for q in _near_table_postures() if "under the table" in ZERO.violation(q))
    fresh = TableClearance(ClearanceConfig(link_margin=0.0, blade_margin=0.0), scene=SCENE)
    expected = fresh.proximity(under)
    assert expected < 0.0
    assert ZERO.proximity(under) == expected
    assert ZERO.proximity(under) == expected          # remembered
    ZERO._centre(READY)                                # another posture set in between
    assert ZERO.proximity(under) == expected
    ZERO.lift(READY, 0.1)
    assert "under the table" in ZERO.violation(under)
    assert ZERO.distance(READY) == fresh.distance(READY)


def test_the_quick_least_distance_is_the_named_pairs_own_over_random_postures():
    # With one margin for every shape proximity, distance and a clear posture's violation skip
    # naming the pairs; they must be what the per-pair path gives (margins that differ take it).
    quick = TableClearance(ClearanceConfig(), scene=SCENE)
    named = TableClearance(ClearanceConfig(), scene=SCENE)
    named._one_margin = False
    assert quick._one_margin
    assert not TableClearance(ClearanceConfig(blade_margin=0.02), scene=SCENE)._one_margin
    rng = np.random.default_rng(5)
    near = clashes = 0
    for _ in range(200):
        q = rng.uniform(quick.limits.q_lo, quick.limits.q_hi)
        assert quick.proximity(q) == named.proximity(q)
        assert quick.distance(q, within=0.05) == min(
            (d for d, _, _, _ in named._pairs(q, 0.05)), default=np.inf)
        near += quick.proximity(q) < quick.config.cap
        why = quick.violation(q)
        assert why == named.violation(q)
        clashes += bool(why)
    assert near > 50   # most postures have something within the cap: the test compares numbers
    assert 20 < clashes < 180   # and both verdicts of violation occur
