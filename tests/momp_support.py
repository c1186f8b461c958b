"""Helpers for the learned player's tests: scripted demonstrations (the planner's own strokes, sampled
like a recording), so that a movement library exists without recording a batch."""

from __future__ import annotations

import dataclasses

import numpy as np

from tabletennis.ball.model import BallModel
from tabletennis.perception.config import PerceptionSource
from tabletennis.planning.oracle import predict_crossing
from tabletennis.planning.planner import HitPlanner, PlannedHit
from tabletennis.planning.strokes import WAITING_POSTURES
from tabletennis.primitives.demonstrations import demonstration_from_recording
from tabletennis.quintic import Segment, thesis_final_acceleration
from tabletennis.scenario import Scenario, load_scenario
from tabletennis.world.launcher import Launcher

CHAPTER3 = "scenarios/thesis_chapter3.yaml"


def chapter3(**momp) -> Scenario:
    """The chapter-3 scenario with the true ball state, and momp fields replaced."""
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    s = load_scenario(root / CHAPTER3)
    s = dataclasses.replace(s, perception=dataclasses.replace(s.perception,
                                                              source=PerceptionSource.TRUE))
    return dataclasses.replace(s, momp=dataclasses.replace(s.momp, **momp)) if momp else s


def scripted_stroke(hit: PlannedHit, start, *, duration: float = 0.6, follow: float = 0.25,
                    rate: float = 500.0):
    """(t, q, qd) of a stroke from rest at `start` to the hit's joint state after `duration` s
    (Eq. 5.9's final acceleration), then decelerated to rest over `follow` s, sampled at `rate`."""
    a_f = thesis_final_acceleration(duration=duration, p_i=start, v_i=0.0, p_f=hit.q_hit,
                                    v_f=hit.qd_hit)
    stroke = Segment.make(0.0, duration, start, 0.0, 0.0, hit.q_hit, hit.qd_hit, a_f)
    end = hit.q_hit + 0.5 * follow * hit.qd_hit
    after = Segment.make(duration, duration + follow, hit.q_hit, hit.qd_hit, 0.0, end, 0.0, 0.0)
    t = np.arange(0.0, duration + follow + 0.1 + 0.5 / rate, 1.0 / rate)
    states = [(stroke if tk <= duration else after).at(float(tk)) for tk in t]
    return t, np.array([s[0] for s in states]), np.array([s[1] for s in states])


def scripted_demonstrations(scenario: Scenario, serves, *, duration: float = 0.6):
    """One demonstration per serve the planner can hit on the hitting plane: the scripted stroke from
    the waiting posture (where the analytical players' strokes start) to its planned hit, the contact at the hit, the ball's predicted state there (and the stroke's
    duration) as augmented state."""
    model = BallModel.from_world(scenario.world)
    launcher = Launcher(scenario.launcher, model=model)
    planner = HitPlanner(scenario.planner, model=model)
    start = WAITING_POSTURES[scenario.planner.stages.waiting]
    demos = []
    for k in serves:
        w = predict_crossing(launcher.serve(k).launch, model, scenario.planner.plane)
        if w is None:
            continue
        hit = planner.plan(w.t_hit, w.p_WHit, w.v_WHit, 1)
        if not isinstance(hit, PlannedHit):
            continue
        t, q, qd = scripted_stroke(hit, start, duration=duration)
        demos.append(demonstration_from_recording(
            t, q, qd, t_contact=duration, ball_state=np.concatenate([w.p_WHit, w.v_WHit]),
            source="scripted", reward=0.9))
    return demos
