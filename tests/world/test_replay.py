"""Replay of measured ball states: the frame transform on hand-made records, strict reading, screening
that reports (not drops) what the robot cannot see, and the launcher's replay mode.

Every fixture is written here, small and made up; the measured data set is never read by the tests.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from tabletennis.ball.model import BallState, PlaneCrossing
from tabletennis.ball.params import BallParams
from tabletennis.config import load_yaml
from tabletennis.errors import DataFormatError, ServeError
from tabletennis.frames import SceneConfig
from tabletennis.world.launcher import (Launcher, LauncherConfig, ServeMode, SpinKind, solve_serve,
                                        spin_vector)
from tabletennis.world.replay import (R_WT, MeasuredState, ReplayConfig, Rejected, ReplayedState,
                                      load_measured_states, measured_to_world, screen_state,
                                      screen_states)

from ..support import thesis_model

SCENE = SceneConfig()


def record(rid, p_T, v_T, w_T=(0.0, 0.0, 0.0)) -> dict:
    keys = ("pos_x", "pos_y", "pos_z", "vel_x", "vel_y", "vel_z", "w_vel_x", "w_vel_y", "w_vel_z")
    return {"id": rid, **dict(zip(keys, [*p_T, *v_T, *w_T]))}


def record_from_world(rid, state: BallState, scene: SceneConfig = SCENE) -> dict:
    """The inverse transform, written out independently: T is W turned half a turn about z."""
    p_T = R_WT.T @ (state.p - scene.p_WTable)
    return record(rid, p_T.tolist(), (R_WT.T @ state.v).tolist(), (R_WT.T @ state.w).tolist())


# Hand-made serves in their frame (server at +y, moving -y), and states the robot cannot see.
SHORT_SERVE = record(10, (0.1, 1.2, 0.25), (0.0, -4.5, -1.5))              # bounces both halves
SPIN_SERVE = record("s2", (-0.3, 1.0, 0.2), (0.3, -5.0, -1.0), (20.0, 5.0, -10.0))
AWAY = record(11, (0.0, 1.2, 0.3), (0.0, 4.0, 0.0))                       # towards the server
WIDE = record(12, (2.5, 1.2, 0.3), (-1.0, -4.0, 0.0))                     # starts beside the table
LOW = record(13, (0.0, 1.0, 0.01), (0.0, -4.0, 0.0))                      # inside the table top
OFF_SIDE = record(14, (0.6, 1.2, 0.3), (3.0, -4.0, 0.0))                  # lands on the floor
OVER = record(15, (0.0, 1.3, 0.3), (0.0, -12.0, 0.5))                     # flies over the table
DIES = record(16, (0.0, 1.2, 0.15), (0.0, -1.0, 0.0))                     # rolls out, too slow


def write(tmp_path, records, name="serves.json"):
    path = tmp_path / name
    path.write_text(json.dumps(records))
    return path


# The transform -------------------------------------------------------------------------------------

def test_their_table_centre_is_our_table_centre_and_axes_turn_half_a_turn():
    s = measured_to_world(MeasuredState(0, np.zeros(3), np.zeros(3), np.zeros(3)), SCENE)
    np.testing.assert_allclose(s.p, SCENE.p_WTable)
    rec = MeasuredState(1, np.array([0.3, 1.0, 0.2]), np.array([0.1, -5.0, 1.0]),
                        np.array([10.0, 20.0, 30.0]))
    s = measured_to_world(rec, SCENE, t=2.5)
    assert s.t == 2.5
    np.testing.assert_allclose(s.p, [-0.3, SCENE.y_net - 1.0, SCENE.table_top_z + 0.2])
    np.testing.assert_allclose(s.v, [-0.1, 5.0, 1.0])        # towards their -y = towards our +y
    np.testing.assert_allclose(s.w, [-10.0, -20.0, 30.0])
    assert s.p[1] < SCENE.y_net                               # their server side is our opponent's
    # Another scene moves the table, not the transform's rotation.
    far = SceneConfig(table_gap=0.5, table_top_below_base=1.0)
    s_far = measured_to_world(rec, far)
    np.testing.assert_allclose(s_far.p - s.p, [0.0, -0.2, -0.1])
    np.testing.assert_allclose(s_far.v, s.v)


def test_their_server_end_line_is_our_opponent_end_line():
    s = measured_to_world(MeasuredState(0, np.array([0.7625, 1.37, 0.0]), np.zeros(3),
                                        np.zeros(3)), SCENE)
    np.testing.assert_allclose(s.p, [-0.7625, SCENE.y_opponent_end, SCENE.table_top_z], atol=1e-12)


def test_topspin_in_their_frame_is_topspin_in_ours():
    """A ball moving along their -y with topspin about z x h_T has topspin about z x h_W in W."""
    h_T = np.array([0.2, -1.0])
    w_T = spin_vector(SpinKind.TOP, 50.0, h_T)
    s = measured_to_world(MeasuredState(0, np.zeros(3), np.array([*h_T, 0.0]), w_T), SCENE)
    np.testing.assert_allclose(s.w, spin_vector(SpinKind.TOP, 50.0, s.v[:2]))


# Reading -------------------------------------------------------------------------------------------

def test_reads_records_in_file_order(tmp_path):
    states = load_measured_states(write(tmp_path, [SHORT_SERVE, SPIN_SERVE]))
    assert [s.id for s in states] == [10, "s2"]
    np.testing.assert_array_equal(states[1].p_T, [-0.3, 1.0, 0.2])
    np.testing.assert_array_equal(states[1].v_T, [0.3, -5.0, -1.0])
    np.testing.assert_array_equal(states[1].w_T, [20.0, 5.0, -10.0])


def _with(rec, **changes):
    out = dict(rec)
    for k, v in changes.items():
        if v is _DROP:
            del out[k]
        else:
            out[k] = v
    return out


_DROP = object()


@pytest.mark.parametrize("records, match", [
    ({"id": 1}, r"expected a JSON list of records, got dict"),
    ([], r"contains no records"),
    ([SHORT_SERVE, 7], r"record 1: expected an object, got int"),
    ([_with(SHORT_SERVE, vel_y=_DROP)], r"record 0 \(id 10\): missing field\(s\) \['vel_y'\]"),
    ([_with(SHORT_SERVE, id=_DROP)], r"record 0: missing field\(s\) \['id'\]"),
    ([_with(SHORT_SERVE, spin="top")], r"record 0 \(id 10\): unknown field\(s\) \['spin'\]"),
    ([SHORT_SERVE, _with(SHORT_SERVE, id=3, pos_z="0.2")],
     r"record 1 \(id 3\): field 'pos_z' must be a finite number, got '0.2'"),
    ([_with(SHORT_SERVE, w_vel_x=None)], r"field 'w_vel_x' must be a finite number, got None"),
    ([_with(SHORT_SERVE, vel_x=True)], r"field 'vel_x' must be a finite number, got True"),
    ([_with(SHORT_SERVE, vel_z=float("nan"))], r"field 'vel_z' must be a finite number, got nan"),
    ([_with(SHORT_SERVE, pos_x=float("inf"))], r"field 'pos_x' must be a finite number, got inf"),
    ([_with(SHORT_SERVE, id=1.5)], r"field 'id' must be an integer or a non-empty string"),
    ([_with(SHORT_SERVE, id="")], r"field 'id' must be an integer or a non-empty string"),
    ([SHORT_SERVE, SHORT_SERVE], r"record 1 \(id 10\): id 10 repeats record 0"),
])
def test_malformed_files_name_file_record_and_field(tmp_path, records, match):
    path = write(tmp_path, records, name="bad.json")
    with pytest.raises(DataFormatError, match=match) as info:
        load_measured_states(path)
    assert "bad.json" in str(info.value)


def test_missing_and_non_json_files(tmp_path):
    with pytest.raises(DataFormatError, match=r"nothere\.json' does not exist"):
        load_measured_states(tmp_path / "nothere.json")
    bad = tmp_path / "truncated.json"
    bad.write_text(json.dumps([SHORT_SERVE])[:-20])
    with pytest.raises(DataFormatError, match=r"truncated\.json: not valid JSON"):
        load_measured_states(bad)


# Screening -----------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def model():
    return thesis_model()


def test_screening_reports_every_state_the_robot_cannot_see(tmp_path, model):
    records = [SHORT_SERVE, AWAY, WIDE, SPIN_SERVE, LOW, OFF_SIDE, OVER, DIES]
    accepted, rejected = screen_states(load_measured_states(write(tmp_path, records)), model)
    assert [a.id for a in accepted] == [10, "s2"]
    reasons = dict(rejected)
    assert list(reasons) == [11, 12, 13, 14, 15, 16]          # none dropped, in file order
    assert reasons[11].startswith("moving away from the robot")
    assert reasons[12].startswith("starts off the table region") and "0.5 m" in reasons[12]
    assert reasons[13].startswith("starts off the table region")
    assert "below the playing" in reasons[13]
    assert reasons[14].startswith("hits the floor")
    assert reasons[15].startswith("never bounces on the robot's half") and "none" in reasons[15]
    assert reasons[16].startswith("never reaches the robot's end plane")
    assert "p_T=[0.0, 1.2, 0.3]" in reasons[11]               # the reason shows the record's values
    for r in rejected:
        assert isinstance(r, Rejected) and isinstance(r, tuple)


def test_accepted_states_bounce_on_both_halves_and_the_prediction_is_the_models(model):
    rec = MeasuredState(10, np.array([0.1, 1.2, 0.25]), np.array([0.0, -4.5, -1.5]), np.zeros(3))
    out = screen_state(rec, model)
    assert isinstance(out, ReplayedState)
    assert out.bounces >= 2 and SCENE.on_robot_half(out.p_WBounce)
    res = thesis_model().simulate(measured_to_world(rec, SCENE), 3.0,
                               planes=(PlaneCrossing("end", 1, SCENE.y_robot_end),),
                               stop_on=("end",))
    tables = [i for i in res.impacts if i.surface == "table"]
    assert SCENE.on_opponent_half(tables[0].p)                 # the server's own half first
    np.testing.assert_allclose(res.crossings[0].p, out.p_WCross, atol=1e-12)
    assert out.t_bounce < out.t_cross
    # Too short a horizon: reported, not dropped.
    short = screen_state(rec, model, horizon=0.2)
    assert isinstance(short, Rejected) and "within 0.2 s" in short.reason


def test_a_launcher_serve_written_in_their_frame_replays_to_the_same_landing(tmp_path, model):
    p_launch = np.array([0.0, SCENE.y_opponent_end - 0.2, SCENE.table_top_z + 0.25])
    target = (0.25, SCENE.table_top_z + 0.35)
    sol = solve_serve(p_launch, target, SCENE.y_robot_end - 0.5, model=model)
    path = write(tmp_path, [record_from_world("solved", sol.launch)])
    (out,), rejected = screen_states(load_measured_states(path), model)
    assert not rejected and out.bounces == 1
    np.testing.assert_allclose(out.p_WCross[[0, 2]], target, atol=1e-6)


# The launcher's replay mode ------------------------------------------------------------------------

def replay_launcher(path, **replay):
    cfg = LauncherConfig(mode=ServeMode.REPLAY, seed=4, serve_interval=(1.0, 3.0),
                         replay=ReplayConfig(path=str(path), **replay))
    return Launcher(cfg, model=thesis_model())


def test_replay_serves_the_seeable_states_in_order_and_reports_the_rest(tmp_path):
    path = write(tmp_path, [AWAY, SHORT_SERVE, WIDE, SPIN_SERVE, OVER])
    launcher = replay_launcher(path)
    a, b = launcher.serves(2)
    assert (a.record_id, b.record_id) == (10, "s2")
    assert a.mode is ServeMode.REPLAY and a.p_WTarget is None and a.bounce_distance is None
    assert not a.magnus
    assert a.t_launch == 0.5 and 1.0 <= b.t_launch - a.t_launch <= 3.0
    expected = measured_to_world(load_measured_states(path)[1], SCENE, t=a.t_launch)
    np.testing.assert_array_equal(a.launch.p, expected.p)
    np.testing.assert_array_equal(a.launch.v, expected.v)
    assert a.launch.t == a.t_launch
    assert a.t_launch < a.t_bounce < a.t_cross
    # The prediction, shifted to the launch time, is an independent flight's.
    res = thesis_model().simulate(b.launch, b.t_launch + 3.0,
                               planes=(PlaneCrossing("end", 1, SCENE.y_robot_end),),
                               stop_on=("end",))
    np.testing.assert_allclose(res.crossings[0].p, b.p_WCross, atol=1e-12)
    assert math.isclose(res.crossings[0].t, b.t_cross, abs_tol=1e-9)
    assert [r.id for r in launcher.rejected] == [11, 12]       # the ones passed so far
    with pytest.raises(ServeError, match=r"only 2 of its 5 states can be served \(3 rejected"):
        launcher.serves(3)
    assert [r.id for r in launcher.rejected] == [11, 12, 15]
    assert [s.record_id for s in launcher] == [10, "s2"]       # iteration ends with the file


def test_replay_cycle_shuffle_and_magnus(tmp_path):
    path = write(tmp_path, [SHORT_SERVE, AWAY, SPIN_SERVE, _with(SHORT_SERVE, id=20, pos_x=-0.2)])
    cycled = replay_launcher(path, cycle=True).serves(7)
    assert [s.record_id for s in cycled] == [10, "s2", 20, 10, "s2", 20, 10]
    assert np.all(np.diff([s.t_launch for s in cycled]) >= 1.0)
    first = [s.record_id for s in replay_launcher(path, shuffle=True).serves(3)]
    again = [s.record_id for s in replay_launcher(path, shuffle=True).serves(3)]
    assert first == again and sorted(first, key=str) == sorted([10, "s2", 20], key=str)
    spun = replay_launcher(path, magnus=True)
    plain = replay_launcher(path)
    s_spun, s_plain = spun.serves(2)[1], plain.serves(2)[1]
    assert s_spun.magnus and spun.model.ball.magnus and not s_plain.magnus
    assert np.linalg.norm(s_spun.p_WBounce - s_plain.p_WBounce) > 0.01  # its spin acts in flight
    res = thesis_model(BallParams(magnus=True)).simulate(
        s_spun.launch, s_spun.t_launch + 3.0,
        planes=(PlaneCrossing("end", 1, SCENE.y_robot_end),), stop_on=("end",))
    np.testing.assert_allclose(res.crossings[0].p, s_spun.p_WCross, atol=1e-12)


def test_replay_of_a_file_with_nothing_to_serve(tmp_path):
    launcher = replay_launcher(write(tmp_path, [AWAY, WIDE]), cycle=True)
    with pytest.raises(ServeError, match=r"none of its 2 states can be served"):
        launcher.serves(1)
    assert [r.id for r in launcher.rejected] == [11, 12]


def test_replay_of_a_malformed_file_fails_when_the_launcher_is_built(tmp_path):
    with pytest.raises(DataFormatError, match=r"record 0 \(id 10\): missing field"):
        replay_launcher(write(tmp_path, [_with(SHORT_SERVE, pos_y=_DROP)]))


def test_replay_mode_loads_from_yaml(tmp_path):
    path = write(tmp_path, [SHORT_SERVE])
    cfg_file = tmp_path / "launcher.yaml"
    cfg_file.write_text(f"mode: replay\nseed: 3\nreplay:\n  path: {path}\n  magnus: true\n")
    cfg = load_yaml(LauncherConfig, cfg_file)
    assert cfg.mode is ServeMode.REPLAY and cfg.replay.magnus and cfg.replay.path == str(path)
    (serve,) = Launcher(cfg, model=thesis_model()).serves(1)
    assert serve.record_id == 10 and serve.magnus
