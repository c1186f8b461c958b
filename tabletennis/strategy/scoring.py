"""The rules a simulated match is scored by (ITTF laws 2.5-2.13, with the thesis's exceptions of
section 4.3.1: no change of ends, no expedite system, the subject serves first). Pure Python.

Rally verdicts (`judge_return`): a struck ball is good when its first impact other than the net is
the table on the receiver's half; a serve that touches the net and is otherwise good is a let (played
again); anything else (own half, floor, no impact before the receiver's plane) is a fault and the point
goes to the receiver. A good ball the receiver does not reach wins the point for the striker.

Scoreboard: a set goes to the first to 11 points with a lead of 2 (from 10:10 it goes on until one
leads by 2); the service changes every 2 points, and every point from 10:10; the player who served
first in a set receives first in the next; the game goes to the first to win 3 sets (best of five).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

from tabletennis.config import require_positive
from tabletennis.errors import ScoringError

PLAYER, OPPONENT = 0, 1


class Verdict(enum.Enum):
    GOOD = "good"
    LET = "let"
    FAULT = "fault"


def judge_return(surfaces: list[str], ys: list[float], *, y_net: float, striker_near: bool,
                 serve: bool) -> Verdict:
    """The verdict on one struck ball from its impacts in time order until the receiver plays it:
    surfaces ("table", "net", "floor") and the y of each impact's point; striker_near: the striker
    plays from the near half (y > y_net) to the far one."""
    net = False
    for s, y in zip(surfaces, ys):
        if s == "net":
            net = True
            continue
        if s == "table" and ((y < y_net) if striker_near else (y > y_net)):
            return Verdict.LET if (serve and net) else Verdict.GOOD
        return Verdict.FAULT
    return Verdict.FAULT


@dataclass(frozen=True)
class ScoringConfig:
    """points: to win a set (11); lead: margin needed (2); sets: to win the game (3 = best of five);
    serves: consecutive serves per server before deuce (2)."""

    points: int = 11
    lead: int = 2
    sets: int = 3
    serves: int = 2

    def __post_init__(self) -> None:
        require_positive("ScoringConfig", points=self.points, lead=self.lead, sets=self.sets,
                         serves=self.serves)


@dataclass
class Scoreboard:
    """The score of one game between PLAYER (0, the subject) and OPPONENT (1)."""

    config: ScoringConfig = field(default_factory=ScoringConfig)
    first_server: int = PLAYER
    points: list[int] = field(default_factory=lambda: [0, 0])       # current set
    sets: list[int] = field(default_factory=lambda: [0, 0])
    set_scores: list[tuple[int, int]] = field(default_factory=list)
    totals: list[int] = field(default_factory=lambda: [0, 0])       # points over the game

    @property
    def over(self) -> bool:
        return max(self.sets) >= self.config.sets

    @property
    def winner(self) -> int | None:
        if not self.over:
            return None
        return PLAYER if self.sets[PLAYER] > self.sets[OPPONENT] else OPPONENT

    def set_first_server(self) -> int:
        """Who serves first in the current set: the game's first server in sets 1, 3, 5."""
        return self.first_server if len(self.set_scores) % 2 == 0 else 1 - self.first_server

    def server(self) -> int:
        """Who serves the next rally."""
        a, b = self.points
        n, c = a + b, self.config
        deuce = c.points - 1
        if a >= deuce and b >= deuce:
            turns = (2 * deuce) // c.serves + (n - 2 * deuce)
        else:
            turns = n // c.serves
        return self.set_first_server() if turns % 2 == 0 else 1 - self.set_first_server()

    def award(self, winner: int) -> None:
        """Gives the rally's point to `winner` (PLAYER or OPPONENT) and closes sets and the game."""
        if winner not in (PLAYER, OPPONENT):
            raise ScoringError(f"winner must be {PLAYER} (player) or {OPPONENT} (opponent), "
                               f"got {winner!r}")
        if self.over:
            raise ScoringError(f"the game is over ({self.sets[0]}:{self.sets[1]} in sets); no more "
                               f"points can be awarded")
        self.points[winner] += 1
        self.totals[winner] += 1
        a, b = self.points
        c = self.config
        if max(a, b) >= c.points and abs(a - b) >= c.lead:
            self.sets[PLAYER if a > b else OPPONENT] += 1
            self.set_scores.append((a, b))
            self.points = [0, 0]
