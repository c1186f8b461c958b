"""Demonstrations: built from raw recordings (a real arm's too), kept in their versioned file, and
turned into the movement library (one hitting primitive each, Algorithm 4)."""

import zipfile

import numpy as np
import pytest

from tabletennis.errors import DataFormatError, DmpError
from tabletennis.primitives.demonstrations import (
    FORMAT_NAME, ball_state_at, contact_time, demonstration_from_recording, hitting_primitive,
    library_from_demonstrations, load_demonstrations, load_movement_library, save_demonstrations)
from tabletennis.primitives.dmp import initial_state, rollout
from tabletennis.primitives.library import save_library
from tests.primitives.test_segmentation import QD_HIT, Q_HIT, scripted_stroke

G = np.array([0.0, 0.0, -9.81])


def ball_track(t_contact=1.0, rate=60.0):
    """A ball flying under gravity towards the robot (+y), hit at t_contact and flying back: camera
    samples at `rate` (an offset grid, no sample at the contact itself)."""
    p0, v0 = np.array([0.2, -1.5, -0.5]), np.array([0.1, 4.0, 1.0])
    t = np.arange(0.4 + 0.3 / rate, 1.3, 1.0 / rate)
    before = t <= t_contact
    dt = t - t_contact
    p_c = p0 + v0 * (t_contact - 0.4) + 0.5 * G * (t_contact - 0.4) ** 2
    v_c = v0 + G * (t_contact - 0.4)
    v_out = np.array([-0.2, -5.0, 1.5])
    p = np.where(before[:, None], p_c + v_c * dt[:, None] + 0.5 * G * dt[:, None] ** 2,
                 p_c + v_out * dt[:, None] + 0.5 * G * dt[:, None] ** 2)
    return t, p, np.concatenate([p_c, v_c])


def test_a_recording_with_a_ball_track_gives_the_contact_and_the_ball_state_there():
    t, q, qd = scripted_stroke()
    bt, bp, truth = ball_track()
    assert abs(contact_time(bt, bp) - 1.0) <= 1.0 / 60.0
    np.testing.assert_allclose(ball_state_at(bt, bp, 1.0), truth, atol=1e-9)   # exact for a parabola
    demo = demonstration_from_recording(t, q, None, ball_t=bt, ball_p=bp, t_contact=1.0,
                                        source="kinesthetic")
    th, qh, qdh = demo.hitting()
    # The augmented state: the ball at the contact, and the hitting stroke's duration.
    np.testing.assert_allclose(demo.augmented_state[:6], truth, atol=1e-9)
    assert demo.augmented_state[6] == pytest.approx(th[-1] - th[0])
    assert abs(demo.augmented_state[6] - 0.3) < 0.05   # the scripted hit: 0.7 -> 1.0 s
    assert th[-1] == 1.0 and np.allclose(qh[-1], Q_HIT, atol=1e-12)
    np.testing.assert_allclose(qdh[-1], QD_HIT, atol=0.02)   # finite differences of a 500 Hz record


def test_file_round_trip_keeps_every_number_and_submovement(tmp_path):
    t, q, qd = scripted_stroke()
    demos = [demonstration_from_recording(t, q, qd, t_contact=1.0, augmented_state=np.arange(6.0),
                                          source="biomimetic", reward=0.8),
             demonstration_from_recording(t[::2], q[::2], None, source="kinesthetic")]
    back = load_demonstrations(save_demonstrations(tmp_path / "d.npz", demos))
    for a, b in zip(demos, back):
        for name in ("t", "q", "qd", "augmented_state"):
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
        assert [(s.start, s.end, s.label, s.begins, s.ends) for s in a.segments] == \
               [(s.start, s.end, s.label, s.begins, s.ends) for s in b.segments]
        assert a.source == b.source
    assert back[0].reward == 0.8 and np.isnan(back[1].reward) and np.isnan(back[1].t_contact)
    with np.load(tmp_path / "d.npz", allow_pickle=False) as npz:
        assert str(npz["format"]) == FORMAT_NAME and int(npz["version"]) == 1


def test_the_hitting_primitive_reproduces_the_demonstrated_hit():
    t, q, qd = scripted_stroke()
    demo = demonstration_from_recording(t, q, qd, t_contact=1.0, augmented_state=np.zeros(6))
    p = hitting_primitive(demo)
    run = rollout(p, initial_state(p))
    th, qh, qdh = demo.hitting()
    assert abs(p.duration - (th[-1] - th[0])) < 1e-12
    np.testing.assert_allclose(run.position[-1], Q_HIT, atol=2e-3)
    np.testing.assert_allclose(run.velocity[-1], qdh[-1], atol=0.05)
    # A coarse recording (100 Hz: 31 samples of the hit, fewer than the regression needs) is
    # resampled by its cubic Hermite interpolant first, and reproduces the hit as well.
    coarse = demonstration_from_recording(t[::5], q[::5], qd[::5], t_contact=1.0,
                                          augmented_state=np.zeros(6))
    pc = hitting_primitive(coarse)
    np.testing.assert_allclose(rollout(pc, initial_state(pc)).position[-1], Q_HIT, atol=2e-3)


def test_the_movement_library_loads_from_either_file(tmp_path):
    t, q, qd = scripted_stroke()
    demos = [demonstration_from_recording(t, q, qd, t_contact=1.0,
                                          augmented_state=np.full(6, float(k))) for k in range(2)]
    path = save_demonstrations(tmp_path / "d.npz", demos)
    from_demos = load_movement_library(path)
    lib = save_library(tmp_path / "lib.npz", library_from_demonstrations(demos))
    from_lib = load_movement_library(lib)
    assert len(from_demos) == len(from_lib) == 2
    for a, b in zip(from_demos, from_lib):
        np.testing.assert_array_equal(a.primitive.weights, b.primitive.weights)
        np.testing.assert_array_equal(a.augmented_state, b.augmented_state)


def test_damaged_foreign_and_strokeless_files_are_named(tmp_path):
    t, q, qd = scripted_stroke()
    path = save_demonstrations(tmp_path / "d.npz", [demonstration_from_recording(
        t, q, qd, t_contact=1.0, augmented_state=np.zeros(6))])
    data = path.read_bytes()
    cut = tmp_path / "cut.npz"
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(DataFormatError, match="cut.npz"):
        load_demonstrations(cut)
    with pytest.raises(DataFormatError, match="no such"):
        load_movement_library(tmp_path / "none.npz")
    other = tmp_path / "other.npz"
    with zipfile.ZipFile(other, "w") as z:
        z.writestr("format.npy", b"x")
    with pytest.raises(DataFormatError, match="other.npz"):
        load_movement_library(other)
    # A recording without a contact has no hitting submovement: no primitive can be learned.
    no_hit = demonstration_from_recording(t, q, qd, augmented_state=np.zeros(6))
    with pytest.raises(DmpError, match="no 'hitting' submovement"):
        hitting_primitive(no_hit)
    with pytest.raises(DataFormatError, match="at least one"):
        save_demonstrations(tmp_path / "e.npz", [])
