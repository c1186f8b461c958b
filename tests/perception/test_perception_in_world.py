"""The chain in the spin-free world: camera -> EKF -> predictor against the plant's own ball.

Per camera setting (the default, and a much worse camera) eight seeded sessions of six serves each,
camera seed k and launcher seed 100 + k (48 serves; statistics over all of them, not a chosen seed);
each serve is checked 10 frames after its launch (the estimate) and 300 ms before it reaches the
hitting plane (the prediction against the plant ball's actual crossing, interpolated between 2 ms
steps). The prediction's goal, 2 cm and 10 ms 300 ms ahead, holds for most serves, not all: a serve
whose bounce the filter places a little off carries that into the prediction (measured worst 3.7 cm
of 48 with the default camera).
"""

import numpy as np
import pytest

from tabletennis.ball.model import PlaneCrossing
from tabletennis.control.controller import add_arm_controller, hold_posture
from tabletennis.planning.strokes import READY
from tabletennis.frames import HittingPlaneConfig
from tabletennis.perception.config import CAMERA_PERIOD, PerceptionConfig, VisionConfig
from tabletennis.perception.pipeline import add_perception
from tabletennis.evaluation.calibration import true_plane_crossing
from tabletennis.world.config import WorldConfig
from tabletennis.world.launcher import Launcher, LauncherConfig
from tabletennis.world.world import World

SERVES = 6
SESSIONS = 8
PLANE = HittingPlaneConfig()


def session(vision: VisionConfig, launcher_seed: int):
    config = WorldConfig()
    world = World(config)
    hold_posture(world.builder, add_arm_controller(world.builder, world), READY)
    chain = add_perception(world.builder, world, PerceptionConfig(vision=vision), plane=PLANE)
    world.finalize()
    world.set_arm_state(READY)
    # The chapter-3 target area: every serve crosses the hitting plane above the table's height.
    launcher = Launcher(LauncherConfig(seed=launcher_seed, target_size=(1.1, 0.3),
                                       serve_interval=(1.6, 2.0)), model=world.ball_model)
    serves = launcher.serves(SERVES)
    for s in serves:
        world.schedule_launch(s.launch)
    root = world.simulator.get_context()
    est, pred = chain.estimator, chain.predictor
    ec, pc = est.GetMyContextFromRoot(root), pred.GetMyContextFromRoot(root)
    reference = world.ball_model.variant(max_step=1e-3)
    rows = []
    for s in serves:
        row = {}
        # 10 frames after the launch (+ the camera's one frame of latency and the filter's delay).
        world.advance_to(s.t_launch + 11 * CAMERA_PERIOD + 1e-3)
        t_est = est.GetOutputPort("t_estimate").Eval(ec)[0]
        x = est.GetOutputPort("x_hat").Eval(ec)
        true = reference.simulate(s.launch, t_est).final
        row["has_track"] = est.GetOutputPort("has_track").Eval(ec)[0]
        row["track_at_start"] = est.GetOutputPort("track_id").Eval(ec)[0]
        row["pos_err"] = np.linalg.norm(x[:3] - true.p)
        row["vel_err"] = np.linalg.norm(x[3:] - true.v)
        # When the ball will reach the plane (only to know when to look).
        t_plane = reference.simulate(s.launch, s.t_launch + 3.0,
                                     planes=(PlaneCrossing("hp", 1, PLANE.y),),
                                     stop_on=("hp", "floor")).final.t
        world.advance_to(t_plane - 0.3)
        row["valid"] = pred.GetOutputPort("valid").Eval(pc)[0]
        row["t_hit"] = pred.GetOutputPort("t_hit").Eval(pc)[0]
        row["p_hit"] = pred.GetOutputPort("p_WHit").Eval(pc).copy()
        row["track_id"] = est.GetOutputPort("track_id").Eval(ec)[0]
        row["t_cross"], row["p_cross"] = true_plane_crossing(world, PLANE.y)
        rows.append(row)
    return rows


def sessions(**camera) -> list[dict]:
    """The rows of SESSIONS sessions, session k with camera seed k and launcher seed 100 + k."""
    return [row for k in range(SESSIONS)
            for row in session(VisionConfig(seed=k, **camera), launcher_seed=100 + k)]


@pytest.fixture(scope="module")
def default_camera():
    return sessions()


@pytest.fixture(scope="module")
def bad_camera():
    return sessions(dropout_probability=0.2, outlier_probability=0.05)


def test_estimate_after_ten_frames(default_camera):
    rows = default_camera
    assert all(r["has_track"] == 1.0 for r in rows)
    noise_rms = np.linalg.norm(VisionConfig().noise_std)
    # Measured RMS over the 48 serves: position 4.3 mm (the camera's noise is 7.3 mm), velocity
    # 0.058 m/s.
    assert np.sqrt(np.mean([r["pos_err"] ** 2 for r in rows])) < noise_rms
    assert np.sqrt(np.mean([r["vel_err"] ** 2 for r in rows])) < 0.1


@pytest.mark.parametrize("camera", ["default_camera", "bad_camera"])
def test_hit_point_300_ms_ahead_within_2_cm_and_10_ms_for_most_serves(camera, request):
    rows = request.getfixturevalue(camera)
    assert len(rows) == SESSIONS * SERVES and all(r["valid"] == 1.0 for r in rows)
    err = np.array([np.linalg.norm(r["p_hit"] - r["p_cross"]) for r in rows])
    dt = np.array([abs(r["t_hit"] - r["t_cross"]) for r in rows])
    # Measured (default / bad camera): median 0.65 / 0.75 cm, 90th percentile 1.49 / 1.55 cm,
    # within 2 cm 45 / 44 of 48, worst 3.7 / 3.0 cm; time 90th percentile 5.7 / 4.6 ms, worst
    # 9.8 / 7.0 ms.
    assert np.median(err) < 0.010
    assert np.percentile(err, 90) < 0.020
    assert np.mean(err < 0.02) >= 0.85
    assert err.max() < 0.05
    assert np.mean(dt < 0.010) >= 0.95
    assert dt.max() < 0.015


@pytest.mark.parametrize("camera", ["default_camera", "bad_camera"])
def test_every_serve_is_picked_up_and_its_track_never_breaks(camera, request):
    # The track a serve had 10 frames after its launch is the one it has 300 ms before the plane
    # (dropouts and outliers never broke it), and each serve started a new one. (Between serves a
    # ball deflected by the arm or bouncing off the floor may be tracked too.) Measured: every one
    # of the 48 serves with either camera; with the bad camera and launcher seed 11, one serve of 60
    # (camera seed 4) was picked up only after its tenth frame: the bad camera may miss one in 48.
    rows = request.getfixturevalue(camera)
    kept = [r["has_track"] == 1.0 and r["track_at_start"] == r["track_id"] for r in rows]
    assert sum(kept) >= len(rows) - (0 if camera == "default_camera" else 1)
    for k in range(SESSIONS):
        ids = [r["track_id"] for r in rows[k * SERVES:(k + 1) * SERVES]]
        assert ids[0] >= 1.0 and all(b > a for a, b in zip(ids, ids[1:]))


def test_camera_stamps_each_frame_with_the_instant_the_world_readout_shows():
    # A noise-free camera in the event-mode world: every measurement is the plant's ball at its
    # t_measured (the plant step the readout holds, not the frame time), to micrometres.
    config = WorldConfig()
    world = World(config)
    hold_posture(world.builder, add_arm_controller(world.builder, world), READY)
    camera = VisionConfig(noise_std=(0.0, 0.0, 0.0), dropout_probability=0.0,
                          outlier_probability=0.0)
    chain = add_perception(world.builder, world, PerceptionConfig(vision=camera), plane=PLANE)
    world.finalize()
    world.set_arm_state(READY)
    serve = Launcher(LauncherConfig(seed=3, target_size=(1.1, 0.3)),
                     model=world.ball_model).serves(1)[0]
    world.schedule_launch(serve.launch)
    reference = world.ball_model.variant(max_step=5e-4)
    vc = chain.vision.GetMyContextFromRoot(world.simulator.get_context())
    errors, stamps = [], []
    state = serve.launch
    while world.time < serve.t_bounce + 0.1:
        world.advance_to(world.time + CAMERA_PERIOD)
        if chain.vision.GetOutputPort("measurement_valid").Eval(vc)[0] < 0.5:
            continue
        t_m = chain.vision.GetOutputPort("t_measured").Eval(vc)[0]
        if t_m <= serve.t_launch:
            continue
        state = reference.simulate(state, t_m).final
        z = chain.vision.GetOutputPort("p_WBall_measured").Eval(vc)
        errors.append(np.linalg.norm(z - state.p))
        stamps.append(t_m)
    assert len(errors) > 20
    assert max(errors) < 1e-4
    h = config.event.time_step
    assert all(abs(t / h - round(t / h)) < 1e-6 for t in stamps)   # on the plant's step grid
