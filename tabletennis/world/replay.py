"""Replay of measured ball states: read, check, transform into the world frame, screen with the model.

The format is that of the measured serves released with D'Ambrosio et al., "Achieving Human Level
Competitive Robot Table Tennis" (ICRA 2025; google-deepmind/competitive_robot_table_tennis,
`serves.json`, CC-BY 4.0, Copyright 2025 Google LLC): a JSON list of records

    {"id": 0, "pos_x": .., "pos_y": .., "pos_z": ..,          position [m]
              "vel_x": .., "vel_y": .., "vel_z": ..,          velocity [m/s]
              "w_vel_x": .., "w_vel_y": .., "w_vel_z": ..}    angular velocity [rad/s]

in their table frame T: origin at the centre of the playing surface, x across the table's width, y
along its length, z up from the surface; the server stands at +y and serves towards -y, the receiver
(our robot) is at -y. The data are not part of this project; a user passes the path of such a file.

Our world frame W (frames.py) has the robot at the +y end (y_robot_end = -table_gap) and the opponent
at -y, the table centred at p_WTable = (0, y_net, table_top_z). Their server side +y_T is our
opponent side -y_W and their receiver -y_T is our robot, so T and W differ by a half turn about z
plus a translation:

    R_WT = diag(-1, -1, 1),   p_W = p_WTable + R_WT p_T,   v_W = R_WT v_T,   w_W = R_WT w_T

(angular velocity is an axial vector, but R_WT is a proper rotation, so it maps like a velocity). A
serve moving towards -y_T moves towards +y_W, at the robot.

States the robot can never see are reported with the reason, not dropped silently:
  * moving away from the robot (v_W y <= 0);
  * starting off the table region: outside the table's footprint grown by `start_margin` (their
    serves start up to 0.13 m beyond the server's end line), or below the playing surface plus the
    ball radius;
  * whose reference-model flight (table, net, floor) hits the floor, never reaches the robot's end
    plane y = y_robot_end within the horizon, or reaches it without having bounced on the robot's
    half. (A real serve first bounces on the server's own half, then on the receiver's; both are
    allowed, a let on the net too: the robot still sees the ball.)
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np

from tabletennis.ball.model import BallModel, BallState, PlaneCrossing
from tabletennis.config import require_nonnegative, require_positive
from tabletennis.errors import ConfigError, DataFormatError
from tabletennis.frames import SceneConfig

#: Rotation of their table frame T in our world frame W: a half turn about z.
R_WT = np.diag([-1.0, -1.0, 1.0])

#: The numeric fields of a record, grouped into position, velocity and angular velocity.
POSITION_FIELDS = ("pos_x", "pos_y", "pos_z")
VELOCITY_FIELDS = ("vel_x", "vel_y", "vel_z")
SPIN_FIELDS = ("w_vel_x", "w_vel_y", "w_vel_z")
RECORD_FIELDS = ("id",) + POSITION_FIELDS + VELOCITY_FIELDS + SPIN_FIELDS


@dataclass(frozen=True)
class ReplayConfig:
    """Where the measured states come from and how they are served.

    path: the JSON file (absolute, or relative to the working directory of the run).
    magnus: fly the states' spin with Magnus lift (BallParams.magnus) when screening and predicting;
        off by default like the thesis's world, which has no spin.
    shuffle: serve the accepted states in a seeded random order instead of file order.
    cycle: start again from the first state when all have been served; otherwise the sequence ends.
    start_margin: how far [m] beyond the table's footprint a state may start (0.5 m: their serves
        start up to 0.13 m behind the server's end line, a toss can be wider).
    horizon: the longest flight [s] searched for the robot's end plane (3 s: their slowest serves
        need about 1.5 s).
    """

    path: str = ""
    magnus: bool = False
    shuffle: bool = False
    cycle: bool = False
    start_margin: float = 0.5
    horizon: float = 3.0

    def __post_init__(self) -> None:
        if not isinstance(self.path, str) or not self.path:
            raise ConfigError(f"ReplayConfig.path must name a JSON file of measured ball states, "
                              f"got {self.path!r}")
        require_nonnegative("ReplayConfig", start_margin=self.start_margin)
        require_positive("ReplayConfig", horizon=self.horizon)


@dataclass(frozen=True)
class MeasuredState:
    """One record as read, in their table frame T: id, p_T [m], v_T [m/s], w_T [rad/s], each (3,)."""

    id: int | str
    p_T: np.ndarray
    v_T: np.ndarray
    w_T: np.ndarray

    def __post_init__(self) -> None:
        for name in ("p_T", "v_T", "w_T"):
            a = np.asarray(getattr(self, name), dtype=float)
            if a.shape != (3,) or not np.all(np.isfinite(a)):
                raise DataFormatError(f"measured state {self.id!r}: {name} must be 3 finite "
                                      f"numbers, got {getattr(self, name)!r}")


@dataclass(frozen=True)
class ReplayedState:
    """A measured state the robot can see, in W, with the reference model's prediction of it.

    launch: the state at t = 0 in W. p_WBounce, t_bounce: the first bounce on the robot's half;
    p_WCross, v_WCross, t_cross: the crossing of the end plane y = y_robot_end; bounces: the number
    of table bounces before it (2 for a regular serve). SI units.
    """

    id: int | str
    launch: BallState
    p_WBounce: np.ndarray
    t_bounce: float
    p_WCross: np.ndarray
    v_WCross: np.ndarray
    t_cross: float
    bounces: int


class Rejected(NamedTuple):
    """A state or request that cannot be served, and why: an (id, reason) pair."""

    id: int | str
    reason: str


# Reading -------------------------------------------------------------------------------------------

def load_measured_states(path: str | Path) -> list[MeasuredState]:
    """Reads and checks a JSON file of measured ball states.

    Every record must be an object with exactly the fields `RECORD_FIELDS`: an `id` (integer or
    non-empty string, unique in the file) and nine finite numbers.

    Returns
    -------
    list of MeasuredState, in file order.

    Raises
    ------
    DataFormatError
        Naming the file, the record (index and id) and the field that is missing or malformed.
    """
    path = Path(path)
    if not path.is_file():
        raise DataFormatError(f"measured ball states: file {str(path)!r} does not exist")
    try:
        with path.open() as f:
            data = json.load(f)
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise DataFormatError(f"{path}: not valid JSON: {e}") from e
    if not isinstance(data, list):
        raise DataFormatError(f"{path}: expected a JSON list of records, got {type(data).__name__}")
    if not data:
        raise DataFormatError(f"{path}: contains no records")
    states = []
    seen: dict = {}
    for k, rec in enumerate(data):
        where = f"{path}: record {k}"
        if not isinstance(rec, dict):
            raise DataFormatError(f"{where}: expected an object, got {type(rec).__name__} {rec!r}")
        if "id" in rec:
            where += f" (id {rec['id']!r})"
        missing = [f for f in RECORD_FIELDS if f not in rec]
        if missing:
            raise DataFormatError(f"{where}: missing field(s) {missing}")
        unknown = sorted(set(rec) - set(RECORD_FIELDS))
        if unknown:
            raise DataFormatError(f"{where}: unknown field(s) {unknown}; expected "
                                  f"{list(RECORD_FIELDS)}")
        rid = rec["id"]
        if isinstance(rid, bool) or not (isinstance(rid, int) or (isinstance(rid, str) and rid)):
            raise DataFormatError(f"{where}: field 'id' must be an integer or a non-empty string, "
                                  f"got {rid!r}")
        if rid in seen:
            raise DataFormatError(f"{where}: id {rid!r} repeats record {seen[rid]}")
        seen[rid] = k
        values = {}
        for name in RECORD_FIELDS[1:]:
            v = rec[name]
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise DataFormatError(f"{where}: field {name!r} must be a finite number, got {v!r}")
            values[name] = float(v)
        states.append(MeasuredState(
            id=rid,
            p_T=np.array([values[n] for n in POSITION_FIELDS]),
            v_T=np.array([values[n] for n in VELOCITY_FIELDS]),
            w_T=np.array([values[n] for n in SPIN_FIELDS])))
    return states


# Transforming --------------------------------------------------------------------------------------

def measured_to_world(state: MeasuredState, scene: SceneConfig, t: float = 0.0) -> BallState:
    """The measured state in our world frame W at time t [s] (see the module docstring)."""
    return BallState.make(t, scene.p_WTable + R_WT @ state.p_T, R_WT @ state.v_T,
                          R_WT @ state.w_T)


# Screening -----------------------------------------------------------------------------------------

def screen_state(state: MeasuredState, model: BallModel, *, start_margin: float = 0.5,
                 horizon: float = 3.0) -> ReplayedState | Rejected:
    """Whether the robot can see this state, with the model's prediction if it can.

    Parameters
    ----------
    state : MeasuredState
    model : BallModel
        The reference model (with Magnus on if the spin should act in flight); its scene places the
        table.
    start_margin : float
        How far [m] outside the table's footprint the state may start.
    horizon : float
        Longest flight [s] searched for the robot's end plane.

    Returns
    -------
    ReplayedState, or Rejected(id, reason).
    """
    scene = model.scene
    r = model.ball.radius
    s = measured_to_world(state, scene)
    p, v = s.p, s.v
    where = (f"starts at p_W={np.round(p, 3).tolist()} m with v_W={np.round(v, 3).tolist()} m/s "
             f"(p_T={np.round(state.p_T, 3).tolist()}, v_T={np.round(state.v_T, 3).tolist()})")
    if not v[1] > 0.0:
        return Rejected(state.id, f"moving away from the robot: {where}; it must move towards +y in "
                                  "W (towards -y in the data's frame)")
    half_w = 0.5 * scene.table_width + start_margin
    if not (abs(p[0]) <= half_w and scene.y_opponent_end - start_margin <= p[1]
            <= scene.y_robot_end + start_margin):
        return Rejected(state.id, f"starts off the table region: {where}; it must start within "
                                  f"{start_margin} m of the table's footprint")
    if not p[2] >= scene.table_top_z + r:
        return Rejected(state.id, f"starts off the table region: {where}, below the playing "
                                  f"surface plus the ball radius (z_W >= "
                                  f"{scene.table_top_z + r:.4f} m)")
    res = model.simulate(s, horizon, planes=(PlaneCrossing("end", 1, scene.y_robot_end),),
                         stop_on=("end", "floor"))
    end = next((c for c in res.crossings if c.name == "end"), None)
    if res.stopped_by == "floor":
        floor = res.impacts[-1]
        return Rejected(state.id, f"hits the floor at p_W={np.round(floor.p, 3).tolist()} m after "
                                  f"{floor.t:.3f} s, before the robot's end plane: {where}")
    if end is None:
        return Rejected(state.id, f"never reaches the robot's end plane y={scene.y_robot_end:.4f} m "
                                  f"within {horizon} s: {where}")
    table = [i for i in res.impacts if i.surface == "table"]
    on_robot = [i for i in table if scene.on_robot_half(i.p)]
    if not on_robot:
        bounces = ", ".join(f"y={i.p[1]:.3f} m" for i in table) or "none"
        return Rejected(state.id, f"never bounces on the robot's half before its end plane "
                                  f"(table bounces: {bounces}): {where}")
    b = on_robot[0]
    return ReplayedState(id=state.id, launch=s, p_WBounce=b.p.copy(), t_bounce=b.t,
                         p_WCross=end.p.copy(), v_WCross=end.v.copy(), t_cross=end.t,
                         bounces=len(table))


def screen_states(states: list[MeasuredState], model: BallModel, *, start_margin: float = 0.5,
                  horizon: float = 3.0) -> tuple[list[ReplayedState], list[Rejected]]:
    """Screens every state (see `screen_state`): the servable ones and the (id, reason) of the rest,
    each in input order."""
    accepted, rejected = [], []
    for state in states:
        out = screen_state(state, model, start_margin=start_margin, horizon=horizon)
        (rejected if isinstance(out, Rejected) else accepted).append(out)
    return accepted, rejected
