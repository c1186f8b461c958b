"""Shared builders for world tests: a world whose arm is free (zero torque) or held by the controller."""

from __future__ import annotations

import numpy as np
import pytest

from tabletennis.evaluation.calibration import free_arm_world, held_arm_world  # noqa: F401

# A ready posture with the racket about 0.3 m above the table, over the robot's half: in the path of
# test balls fired at the racket, clear of the table's edge.
Q_READY = np.array([0.0, 0.5, 0.0, 1.5, -1.75, 0.0, 0.0])


@pytest.fixture
def rng():
    return np.random.default_rng(20261213)
