"""The recording helpers: where a stroke's frame is taken."""

import numpy as np

from tabletennis.evaluation.recording import contact_time


def test_the_contact_is_where_the_ball_turns_back_towards_the_opponent():
    t = np.linspace(0.0, 1.0, 101)
    vy = np.where(t < 0.62, 4.0, -5.0)           # towards the robot, then returned at 0.62 s
    y = np.cumsum(vy) * 0.01 - 2.0
    p = np.stack([np.zeros_like(t), y, np.zeros_like(t)], axis=1)
    v = np.stack([np.zeros_like(t), vy, np.zeros_like(t)], axis=1)
    assert abs(contact_time({"t": t, "ball_p": p, "ball_v": v}) - 0.62) < 0.011
    # A ball that rolls back far from the robot (y < -1 m) or never turns is no contact.
    assert contact_time({"t": t, "ball_p": p - [0.0, 5.0, 0.0], "ball_v": v}) is None
    assert contact_time({"t": t, "ball_p": p, "ball_v": np.abs(v)}) is None
