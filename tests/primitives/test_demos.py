"""Synthetic striking demonstrations: consistent derivatives, at rest at the start, moving at the
hit, and strokes the WAM can execute."""

import numpy as np
import pytest

from tabletennis.errors import DmpError
from tabletennis.evaluation.accuracy import Stroke, StrokeExecutor
from tabletennis.primitives.demos import demonstration_library, striking_demonstration


@pytest.fixture(scope="module")
def executor():
    return StrokeExecutor()


def _clearance(world, q) -> float:
    """The smallest distance [m] between two of the world's geometries (the ball's aside) at q."""
    world.plant.SetPositions(world.plant_context, world.handles.wam, q)
    query = world.plant.get_geometry_query_input_port().Eval(world.plant_context)
    inspector = world.scene_graph.model_inspector()
    return min(r.distance for r in query.ComputeSignedDistancePairwiseClosestPoints(0.5)
               if "ball" not in inspector.GetName(r.id_A) + inspector.GetName(r.id_B))


def test_the_demonstrations_are_strokes_the_wam_can_execute(executor):
    # Measured (seeds 0-9): at most 59 % of a joint's speed limit and 30 % of the torque its motor
    # gives; executed, 0.9 mrad and 0.02 rad/s from the goal at worst, no motor at its torque limit;
    # every link at least 9.7 cm from the table and the arm. (The strokes of an earlier version put
    # the racket into the table and against the upper arm and ended 0.17-0.22 rad from their goals.)
    for d in demonstration_library(5, seed=0):
        e = executor.execute(Stroke(d.t, d.position, d.velocity, d.acceleration),
                             d.position[-1], d.velocity[-1])
        assert e.infeasible == ""
        assert e.position.max() < 5e-3 and e.velocity.max() < 0.05
        assert e.saturation.max() == 0.0
        assert min(_clearance(executor.world, q) for q in d.position[::20]) > 0.05


def test_analytic_derivatives_match_finite_differences():
    d = striking_demonstration(seed=2, rate_hz=2000.0)
    fd_v = np.gradient(d.position, d.t, axis=0, edge_order=2)
    fd_a = np.gradient(d.velocity, d.t, axis=0, edge_order=2)
    scale_v, scale_a = np.abs(d.velocity).max(), np.abs(d.acceleration).max()
    assert np.abs(fd_v - d.velocity).max() < 1e-4 * scale_v
    assert np.abs(fd_a - d.acceleration).max() < 1e-3 * scale_a


def test_a_stroke_starts_at_rest_swings_back_and_hits_moving():
    for d in demonstration_library(5, seed=0):
        assert d.n_dofs == 7 and d.duration == pytest.approx(0.5)
        np.testing.assert_allclose(d.velocity[0], 0.0, atol=1e-12)
        np.testing.assert_allclose(d.acceleration[0], 0.0, atol=1e-9)
        assert np.all(np.abs(d.velocity[-1]) > 0.3)                 # rad/s at the hitting time
        amplitude = d.position[-1] - d.position[0]
        # The backswing: every joint first moves against its final velocity.
        early = d.position[: len(d.t) // 3] - d.position[0]
        assert np.all(np.min(early * np.sign(d.velocity[-1]), axis=0) < 0.0)
        assert np.all(np.abs(amplitude) > 0.1)


def test_seeds_vary_the_stroke_and_repeat_exactly():
    a, b = striking_demonstration(seed=0), striking_demonstration(seed=1)
    assert np.abs(a.position - b.position).max() > 0.01
    np.testing.assert_array_equal(a.position, striking_demonstration(seed=0).position)


def test_near_zero_amplitude_joint():
    d = striking_demonstration(seed=0, near_zero_amplitude_joints=(1, 4))
    amplitude = d.position[-1] - d.position[0]
    np.testing.assert_allclose(amplitude[[1, 4]], 0.005, atol=1e-12)
    assert np.ptp(d.position[:, 1]) > 0.05                          # it still moves in between
    with pytest.raises(DmpError, match="joints are 0..6"):
        striking_demonstration(near_zero_amplitude_joints=(7,))
    with pytest.raises(DmpError, match="duration"):
        striking_demonstration(duration=-1.0)
