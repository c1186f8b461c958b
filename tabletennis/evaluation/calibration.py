"""Measure the world's impact coefficients from its own impact records, in either mode; and the two
small worlds that does it in (arm free or held), which the tests use too.

Used by the tests that hold each mode to the thesis's coefficients and by
benchmarks/contact_coefficients.py, which maps where compliant contact holds them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.systems.primitives import ConstantVectorSource

from tabletennis.ball.flight import fly
from tabletennis.ball.model import BallState, Impact
from tabletennis.control.controller import add_arm_controller, hold_posture
from tabletennis.planning.strokes import READY
from tabletennis.errors import TableTennisError
from tabletennis.world.config import WorldConfig
from tabletennis.world.world import World

#: A posture that keeps the arm well clear of a bounce at (0, -1) m on the table.
ARM_ASIDE = np.array([2.0, 0.5, 0.0, 1.5, 0.0, 0.0, 0.0])


@dataclass(frozen=True)
class Coefficients:
    """Ratios of one impact, from its record: e_n = -v_n' / v_n, e_t = |v_t'| / |v_t| (relative to
    the surface's contact point)."""

    normal: float
    tangential: float
    impact: Impact


def ratios(impact: Impact) -> Coefficients:
    v_s = np.zeros(3) if impact.v_surface is None else impact.v_surface
    n = impact.n
    before, after = impact.v_before - v_s, impact.v_after - v_s
    bn, an = before @ n, after @ n
    bt, at = before - bn * n, after - an * n
    tangential = float(np.linalg.norm(at) / np.linalg.norm(bt)) if np.linalg.norm(bt) > 1e-9 \
        else float("nan")
    return Coefficients(float(-an / bn), tangential, impact)


def _first(world: World, surface: str) -> Impact:
    for impact in world.impacts:
        if impact.surface == surface:
            return impact
    raise TableTennisError(f"no {surface} impact among {[i.surface for i in world.impacts]}")


def free_arm_world(config: WorldConfig, q0=READY, v0=None) -> World:
    """A finalized world whose arm gets zero torque: it moves under gravity from (q0, v0)."""
    world = World(config)
    zero = world.builder.AddSystem(ConstantVectorSource(np.zeros(7)))
    zero.set_name("zero_torque")
    world.builder.Connect(zero.get_output_port(), world.arm_actuation_input)
    world.finalize()
    world.set_arm_state(q0, v0)
    return world


def held_arm_world(config: WorldConfig, q=READY) -> World:
    """A finalized world whose arm the inverse-dynamics controller holds at posture q."""
    world = World(config)
    hold_posture(world.builder, add_arm_controller(world.builder, world), q)
    world.finalize()
    world.set_arm_state(q)
    return world


def table_bounce(config: WorldConfig, v_contact) -> Coefficients:
    """Launches the ball so that it meets the table at (0, -1) m with velocity v_contact."""
    world = free_arm_world(config, ARM_ASIDE)
    p_contact = np.array([0.0, -1.0, config.scene.table_top_z + config.ball.radius])
    p0, v0 = fly(p_contact, np.asarray(v_contact, float), np.zeros(3), -0.15, config.ball, 1e-4)
    world.schedule_launch(BallState.make(0.0, p0, v0))
    world.advance_to(0.2)
    return ratios(_first(world, "table"))


def racket_restitution(config: WorldConfig, speed: float) -> Coefficients:
    """Fires the ball at `speed` along the normal onto the blade of the arm held at READY."""
    world = held_arm_world(config, READY)
    world.advance_to(0.1)
    X = world.racket_pose_now()
    n = X.rotation().matrix()[:, 2]
    p_aim = X.translation() + n * (config.ball.radius + 0.5 * world.blade.thickness)
    p0, v0 = fly(p_aim, -speed * n, np.zeros(3), -0.02, config.ball, 1e-4)
    world.schedule_launch(BallState.make(0.12, p0, v0))
    world.advance_to(0.16)
    return ratios(_first(world, "racket"))


def true_plane_crossing(world: World, y: float) -> tuple[float, np.ndarray]:
    """Steps `world` until its ball's centre crosses the plane y = const (moving +y); returns the
    crossing time and position, interpolated linearly between the two plant steps around it."""
    prev = world.ball_state_at_now()
    while True:
        world.advance_to(world.time + world.config.event.time_step)
        cur = world.ball_state_at_now()
        if cur.p[1] >= y:
            break
        prev = cur
    a = (y - prev.p[1]) / (cur.p[1] - prev.p[1])
    return prev.t + a * (cur.t - prev.t), prev.p + a * (cur.p - prev.p)
