"""OraclePredictor: the hitting-plane prediction of served balls from the reference ball model, on the
HittingPlanePredictor's port contract, for closed loops run before (or without) perception.

For each serve it flies the launch state with the reference model (BallModel, table and net impacts)
to the hitting plane y = HittingPlaneConfig.y; from the serve's launch time until `hold_after` seconds
after that crossing its outputs give the crossing exactly, with status 0 (ok), else valid 0 and
status 1 (no track). The outputs are a function of the Context's time only: the system has no state.

Output ports (the same as HittingPlanePredictor's, tabletennis/perception/predictor.py):
    valid (1), t_hit (1: absolute time [s] of the crossing), p_WHit (3), v_WHit (3),
    p_WBounce (3: the bounce on the robot's half before the crossing), status (1).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from tabletennis.ball.model import BallModel, BallState, PlaneCrossing
from tabletennis.frames import HittingPlaneConfig


@dataclass(frozen=True)
class OracleWindow:
    """One serve's prediction and the time window in which it is shown."""

    t_from: float
    t_until: float
    t_hit: float
    p_WHit: np.ndarray
    v_WHit: np.ndarray
    p_WBounce: np.ndarray


def predict_crossing(launch: BallState, model: BallModel, plane: HittingPlaneConfig,
                     horizon: float = 3.0) -> OracleWindow | None:
    """The reference model's crossing of the hitting plane after the first table bounce, or None."""
    res = model.simulate(launch, launch.t + horizon, planes=(PlaneCrossing("hit", 1, plane.y),),
                         stop_on=("hit",))
    if res.stopped_by != "hit":
        return None
    bounces = [imp for imp in res.impacts if imp.surface == "table"]
    c = res.crossings[-1]
    return OracleWindow(launch.t, np.inf, c.t, c.p.copy(), c.v.copy(),
                        bounces[-1].p.copy() if bounces else np.full(3, np.nan))


class OraclePredictor(LeafSystem):
    """Shows each window's prediction from t_from to t_hit + hold_after (module docstring)."""

    def __init__(self, windows: list[OracleWindow], hold_after: float = 0.2):
        super().__init__()
        self.windows = sorted(windows, key=lambda w: w.t_from)
        self.hold_after = float(hold_after)
        self.DeclareVectorOutputPort("valid", 1, lambda c, o: o.SetFromVector(
            [0.0 if self._window(c) is None else 1.0]), prerequisites_of_calc={self.time_ticket()})
        self.DeclareVectorOutputPort("status", 1, lambda c, o: o.SetFromVector(
            [1.0 if self._window(c) is None else 0.0]), prerequisites_of_calc={self.time_ticket()})
        for name, field in (("t_hit", "t_hit"), ("p_WHit", "p_WHit"), ("v_WHit", "v_WHit"),
                            ("p_WBounce", "p_WBounce")):
            size = 1 if name == "t_hit" else 3
            self.DeclareVectorOutputPort(name, size, self._make_calc(field, size),
                                         prerequisites_of_calc={self.time_ticket()})

    def _window(self, context) -> OracleWindow | None:
        t = context.get_time()
        for w in reversed(self.windows):
            if w.t_from <= t <= min(w.t_until, w.t_hit + self.hold_after):
                return w
        return None

    def _make_calc(self, field: str, size: int):
        def calc(context, output: BasicVector) -> None:
            w = self._window(context)
            output.SetFromVector(np.zeros(size) if w is None
                                 else np.atleast_1d(np.asarray(getattr(w, field), dtype=float)))
        return calc
