"""The filter through a table bounce at every phase of a camera frame.

Near a bounce one camera measurement cannot tell which side of it the ball is on (3 mm of noise is 1 ms
at 3 m/s), yet the two sides' vertical velocities differ by 5 m/s. Swept across a frame, the bounce
must never be missed (the track kept, no fall through the table), the error must stay inside the
covariance (NEES in its 99 % band), and the vertical velocity's sign may be wrong only within 1 ms of
the bounce, where the covariance covers the other side.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import chi2

from tabletennis.ball.model import BallState
from tabletennis.perception.config import EstimatorConfig, VisionConfig
from tabletennis.perception.ekf_model import FilterDynamics
from tabletennis.perception.estimator import BallFilter, empty_state, estimate_of
from tabletennis.perception.vision import frame_rng, measure

from ..support import SCENE, thesis_model

T = 1.0 / 60.0
PHASES = 20
SEEDS = (0, 1, 2)
CAMERA = VisionConfig(dropout_probability=0.0, outlier_probability=0.0)
REFERENCE = thesis_model(max_step=1e-4)
BAND = (chi2.ppf(0.005, 6), chi2.ppf(0.995, 6))
SERVES = (BallState.make(0.0, [0.1, -3.1, -0.6], [0.3, 5.5, 1.6]),
          BallState.make(0.0, [-0.3, -3.2, -0.55], [0.5, 6.5, 1.0]))


def track(serve: BallState, phase: float, seed: int):
    """(t - t_bounce, NEES, v_z estimate, v_z true, track id) per frame; frame 20 comes `phase` of a
    frame before the true bounce."""
    bounce = REFERENCE.simulate(serve, 2.0, max_impacts=1).impacts[0]
    t0 = bounce.t - (20 + phase) * T
    config = EstimatorConfig()
    filt = BallFilter(config, FilterDynamics(REFERENCE.ball, REFERENCE.impacts.table, SCENE,
                                             config.max_step))
    s = empty_state()
    state, rows = serve, []
    for k in range(36):
        t = t0 + k * T
        if t < serve.t:
            continue
        state = REFERENCE.simulate(state, t).final
        z, _ = measure(state.p, frame_rng(seed, k), CAMERA)
        filt.step(s, t, z)
        x, P, has, _, track_id = estimate_of(s)
        if not has:
            rows.append((t - bounce.t, math.inf, 0.0, state.v[2], 0))
            continue
        e = x - np.concatenate([state.p, state.v])
        rows.append((t - bounce.t, float(e @ np.linalg.solve(P, e)), x[5], state.v[2], track_id))
    return rows


@pytest.mark.parametrize("serve", SERVES)
def test_every_bounce_phase_keeps_the_track_and_the_error_inside_the_covariance(serve):
    frames = in_band = 0
    worst = 0.0
    for j in range(PHASES):
        phase = (j + 0.5) / PHASES
        for seed in SEEDS:
            rows = track(serve, phase, seed)
            started = next(k for k, r in enumerate(rows) if r[4] == 1)
            rows = rows[started:]
            ids = [r[4] for r in rows]
            assert started <= 3 and set(ids) == {1}, (
                f"phase {phase:.3f} seed {seed}: track lost or restarted (ids {ids})")
            for dt, nees, vz, vz_true, _ in rows:
                frames += 1
                in_band += nees <= BAND[1]
                worst = max(worst, nees)
                if abs(vz_true) > 0.5 and abs(dt) > 1e-3:
                    assert np.sign(vz) == np.sign(vz_true), (
                        f"phase {phase:.3f} seed {seed}: v_z {vz:+.2f} m/s at {dt * 1e3:+.2f} ms "
                        f"from the bounce, truly {vz_true:+.2f}")
    assert in_band / frames >= 0.99, f"NEES inside its 99 % band on {in_band / frames:.3f} of frames"
    # No frame far outside it either (a bounce on the wrong side, uncovered, gave 20 000 - 60 000).
    assert worst < 5 * BAND[1], f"worst NEES {worst:.0f}"
