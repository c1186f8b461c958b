"""What became of one serve, read from the world's impact record alone (pure; no Drake, no player).

    classify(impacts, t_launch, scene, refusals) -> Classified

A serve is
  * `hit` if the racket met the ball after its launch. The return then *first touched* the
    opponent's court, the robot's own court, the net or something out of play (the floor, or nothing
    within the record: it flew off), and *landed* where its first bounce on the table or the floor
    was (a return that clips the net and then bounces on the opponent's court lands there: in play,
    as in a rally);
  * `refused` if it was not hit and the player said it let the ball go (a refusal recorded at or
    after the launch; the first such reason is kept), or never started a stroke for it (the caller
    says why: `no_stroke`, e.g. the predictor never reported a crossing of the hitting plane). Once
    a stroke was tried (`strokes`: the hitting stages' spans), only a refusal during one counts (a
    safety stop, a stroke given up): one before it was followed by a retry that started the stroke,
    and those after it are about the ball's later flight (serve 880 of the learned player's
    chapter-2 run: its stroke missed, then its search found no hit on the ball flying on);
  * `missed` otherwise (the stroke was tried and did not meet the ball).
A return is *on court* when it landed on the opponent's court. Surfaces are the impact record's
names: "table", "net", "floor", "racket".
"""

from __future__ import annotations

import enum
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from tabletennis.ball.model import Impact
from tabletennis.frames import SceneConfig


class Result(enum.Enum):
    HIT = "hit"
    MISSED = "missed"
    REFUSED = "refused"


class Touch(enum.Enum):
    """Where a return first touched, or landed."""

    OPPONENT_COURT = "opponent_court"
    OWN_COURT = "own_court"
    NET = "net"
    OUT = "out"


@dataclass(frozen=True)
class Classified:
    """One serve's outcome. hit: the racket impact; first_touch / landing / p_WLand: for hits (p_WLand
    is the ball's centre at the landing bounce, None if it never landed on the table or floor)."""

    result: Result
    reason: str | None = None
    hit: Impact | None = None
    first_touch: Touch | None = None
    landing: Touch | None = None
    p_WLand: np.ndarray | None = None
    t_land: float | None = None

    @property
    def on_court(self) -> bool:
        return self.landing is Touch.OPPONENT_COURT

    @property
    def settled(self) -> bool:
        """Whether nothing later can change the outcome (a hit's landing is known)."""
        return self.result is not Result.HIT or self.landing is not None


def _table_side(impact: Impact, scene: SceneConfig) -> Touch:
    if scene.on_opponent_half(impact.p):
        return Touch.OPPONENT_COURT
    if scene.on_robot_half(impact.p):
        return Touch.OWN_COURT
    return Touch.OUT   # the table's edge or side outside the playing surface's lines


def classify(impacts: Sequence[Impact], t_launch: float, scene: SceneConfig,
             refusals: Sequence[tuple[float, str]] = (), no_stroke: str | None = None,
             strokes: Sequence[tuple[float, float]] = (), tolerance: float = 2.5e-3
             ) -> Classified:
    """The outcome of the serve launched at t_launch (module docstring). no_stroke: why the player
    started no stroke for this ball (None if it did); strokes: (start, end) [s] of each hitting
    stage after the launch, as logged (a refusal within `tolerance`, about a log step, of one is
    during it)."""
    after = [i for i in impacts if i.t >= t_launch - 1e-9]
    k = next((j for j, i in enumerate(after) if i.surface == "racket"), None)
    if k is None:
        refused = [reason for t, reason in refusals if t >= t_launch - 1e-9 and (
            not strokes or any(a - tolerance <= t <= b + tolerance for a, b in strokes))]
        if refused:
            return Classified(Result.REFUSED, reason=refused[0])
        if no_stroke is not None:
            return Classified(Result.REFUSED, reason=no_stroke)
        return Classified(Result.MISSED)
    hit = after[k]
    first_touch = landing = None
    p_land = t_land = None
    for imp in after[k + 1:]:
        if imp.surface == "racket":
            continue   # the blade met the ball again on its way out: not a touch of the court
        touch = (Touch.NET if imp.surface == "net" else
                 _table_side(imp, scene) if imp.surface == "table" else Touch.OUT)
        if first_touch is None:
            first_touch = touch
        if touch is not Touch.NET:
            landing, p_land, t_land = touch, imp.p.copy(), imp.t
            break
    return Classified(Result.HIT, hit=hit, first_touch=first_touch, landing=landing,
                      p_WLand=p_land, t_land=t_land)


def racket_ball_offset(hit: Impact) -> float:
    """How far from the blade's centre the ball met it [m]: the contact point's distance from the
    racket frame's origin within the blade's plane (contact point = ball centre - radius n; n is the
    contact normal, the blade's normal on a face hit). NaN without the racket's pose."""
    if hit.p_WRacket is None:
        return float("nan")
    n = hit.n / np.linalg.norm(hit.n)
    d = hit.p - hit.p_WRacket
    in_plane = d - float(d @ n) * n
    return float(np.linalg.norm(in_plane))
