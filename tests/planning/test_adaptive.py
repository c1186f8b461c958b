import numpy as np
import pytest

from tabletennis.planning.adaptive import stroke_durations


def test_a_stroke_near_a_limit_is_shortened_to_start_inside_it():
    lo, hi = -np.ones(7), np.ones(7)
    q, qd = np.zeros(7), np.zeros(7)
    assert stroke_durations(q, qd, lo, hi, 0.3, 0.12) == [0.3]
    q[5], qd[5] = -0.7, 4.0            # 0.3 rad behind it: from rest it needs 0.15 s
    T = stroke_durations(q, qd, lo, hi, 0.3, 0.12)
    assert T[0] == 0.3 and T[1] == pytest.approx(0.15)
    assert np.all(q - 0.5 * T[1] * qd >= lo - 1e-12)
    q[5] = -0.9                          # 0.1 rad: 0.05 s, shorter than allowed
    assert stroke_durations(q, qd, lo, hi, 0.3, 0.12) == [0.3]


@pytest.mark.parametrize("share", [0.1, 0.0])
def test_a_stroke_far_from_its_hit_is_replanned_at_most_once_a_share_of_the_time_left(share):
    """AdaptiveConfig.replan_share: with a new, moved prediction every camera frame, a stroke whose
    hit is 2.4 s ahead re-plans ever more often as the hit nears (0: on every frame)."""
    import math
    from types import SimpleNamespace

    from tabletennis.planning.adaptive import AdaptiveStageMachine, _Choice
    from tabletennis.planning.config import AdaptiveConfig, PlannerConfig, StageMachineConfig
    from tabletennis.planning.planner import HitPlanner, PlannedHit
    from tabletennis.planning.stages import Plan, Stage
    from tabletennis.planning.strategy import Target
    from tabletennis.planning.strokes import READY, stroke_for
    from tabletennis.quintic import Segment

    from ..support import thesis_model

    sm = AdaptiveStageMachine(HitPlanner(PlannerConfig(), model=thesis_model()),
                              StageMachineConfig(), AdaptiveConfig(replan_share=share))
    asked = []

    def choose(t, *args, **kwargs):   # every re-plan fails: the old plan is kept
        asked.append(t)
        return _Choice(math.inf, None, None, "stub")

    sm.choose = choose
    sm._moved = lambda path, hit: True
    t_hit, p = 2.5, np.array([0.0, -0.3, -0.6])
    stroke = stroke_for(p)
    hit = PlannedHit(t_hit, p, np.array([0.0, 4.0, -1.0]), stroke.comfort, np.zeros(7),
                     np.zeros(3), np.array([0.0, -1.0, 0.0]), np.zeros(3),
                     Target(np.array([0.0, -2.5, -0.9]), -0.55), stroke.kind, 1)
    plan = Plan(Segment.make(0.1, t_hit, READY, 0.0, 0.0, stroke.comfort, 0.0, 0.0), hit=hit)
    frames = np.arange(0.1, t_hit - 0.1, 1.0 / 60.0)
    for t in frames:
        path = SimpleNamespace(track_id=1, t_estimate=t, path=SimpleNamespace(
            t_start=t, t_end=3.0, sample=lambda ts: (np.array([p]), np.array([hit.v_WHit]))))
        stage, plan = sm.step(float(t), Stage.HITTING, plan, path)
        assert stage is Stage.HITTING
    if share == 0.0:
        assert len(asked) == len(frames)
        return
    # Each re-plan waited the share of the time left when it came, and not a frame more.
    gaps, left = np.diff(asked), t_hit - np.array(asked[1:])
    assert np.all(gaps >= share * left - 1e-9)
    assert np.all(gaps <= share * left + 1.0 / 60.0 + 1e-9)
    assert len(asked) < 0.3 * len(frames)   # 28 of the 138 frames
