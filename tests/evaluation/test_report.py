"""Refusal reasons grouped by what limited the player (evaluation/report.py's reason_kind)."""

from tabletennis.evaluation.report import reason_kind


def test_a_learned_players_reason_is_grouped_by_its_own_durations_stroke():
    # The stroke of the mixture's duration passed J6's range; the shortest of the shorter ones
    # tried then needed J2 beyond its speed limit. The refusal is J6's (the speed pattern comes
    # first in REASON_KINDS and would win on the whole text).
    why = ("the mixture's stroke: joint 6 passes its position limit by 0.187 rad at t = 0.697 s; "
           "so do 4 shorter strokes, down to 0.250 s (mixture's stroke: joint 2 needs 1.20x its "
           "speed limit 3.55 rad/s at t = 0.512 s)")
    assert reason_kind(why) == "joint position limit"
    assert reason_kind(why.replace("; so do", ", so do")) == "joint speed limit"
    assert reason_kind("the follow-through: joint 5 passes its position limit by 1.496 rad at "
                       "t = 2.016 s") == "joint position limit"
    assert reason_kind("safety stop at t = 0.780 s: the arm would come within 4 mm of the table "
                       "(margin 5 mm)") == "safety stop"
    assert reason_kind(None) == reason_kind("") == "other"
