"""Helpers shared by several test modules: the thesis's constants made explicit, independent flights."""

from __future__ import annotations

import numpy as np

from tabletennis.ball.model import BallModel, BallState, PlaneCrossing
from tabletennis.ball.params import BallParams, ImpactConfig
from tabletennis.frames import SceneConfig

SCENE = SceneConfig()


def thesis_model(ball: BallParams | None = None, impacts: ImpactConfig | None = None,
                 **kwargs) -> BallModel:
    """The reference model with the thesis's constants unless given (explicit, for tests)."""
    return BallModel(ball or BallParams(), impacts or ImpactConfig(), SCENE, **kwargs)


def fly_to_end_plane(launch: BallState, ball: BallParams | None = None,
                     impacts: ImpactConfig | None = None):
    """An independent flight with the reference model (table, net, floor) to the robot's end plane.

    Returns (crossing, impacts before it, net-plane crossing).
    """
    res = thesis_model(ball, impacts).simulate(
        launch, launch.t + 3.0, planes=(PlaneCrossing("net", 1, SCENE.y_net),
                                        PlaneCrossing("end", 1, SCENE.y_robot_end)),
        stop_on=("end", "floor"))
    end = [c for c in res.crossings if c.name == "end"]
    net = [c for c in res.crossings if c.name == "net"]
    assert end, f"the serve from {launch} never reached the end plane"
    return end[0], res.impacts, net[0]


def assert_lands_as_served(serve, ball=None, impacts=None, tol=0.02):
    """The serve crosses the end plane within tol of its target, after one bounce on the robot's half,
    clearing the net. Returns (crossing, bounce)."""
    cross, hits, net = fly_to_end_plane(serve.launch, ball, impacts)
    assert [h.surface for h in hits] == ["table"], hits
    assert SCENE.on_robot_half(hits[0].p)
    assert net.p[2] > SCENE.net_top_z + 0.02
    assert np.linalg.norm(cross.p - serve.p_WTarget) < tol
    assert abs(hits[0].p[1] - (SCENE.y_robot_end - serve.bounce_distance)) < tol
    return cross, hits[0]
