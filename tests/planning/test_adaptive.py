import numpy as np
import pytest

from tabletennis.planning.adaptive import stroke_durations


def test_a_stroke_near_a_limit_is_shortened_to_start_inside_it():
    lo, hi = -np.ones(7), np.ones(7)
    q, qd = np.zeros(7), np.zeros(7)
    assert stroke_durations(q, qd, lo, hi, 0.3, 0.12) == [0.3]
    q[5], qd[5] = -0.7, 4.0            # 0.3 rad behind it: from rest it needs 0.15 s
    T = stroke_durations(q, qd, lo, hi, 0.3, 0.12)
    assert T[0] == 0.3 and T[1] == pytest.approx(0.15)
    assert np.all(q - 0.5 * T[1] * qd >= lo - 1e-12)
    q[5] = -0.9                          # 0.1 rad: 0.05 s, shorter than allowed
    assert stroke_durations(q, qd, lo, hi, 0.3, 0.12) == [0.3]
