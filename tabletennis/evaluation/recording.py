"""A self-contained Meshcat HTML replay of chosen serves.

    record(scenario, [0, 3, 7], Path("out/serves.html"))

Each serve is played as an episode (episode.py: deterministic, the same outcome as in a batch) with its
trajectories logged; the logged arm and ball are then posed, at 60 frames a second, in a separate
viewer world whose MeshcatVisualizer records them, one serve after another on the recording's
timeline (half a second apart). Drake's StaticHtml makes one file that plays offline in a browser. The
viewer listens on loopback only.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from tabletennis.errors import ConfigError

#: From beside and behind the robot, looking down the table towards the launcher.
CAMERA_FROM = np.array([2.2, 1.4, 0.4])
CAMERA_TO = np.array([0.0, -1.2, -0.9])
FPS = 60.0
GAP = 0.5   # s between two serves on the recording's timeline


def _interp(t: np.ndarray, x: np.ndarray, at: float) -> np.ndarray:
    k = int(np.clip(np.searchsorted(t, at), 1, len(t) - 1))
    a = (at - t[k - 1]) / max(t[k] - t[k - 1], 1e-12)
    return (1 - a) * x[k - 1] + a * x[k]


def record(scenario, serves: list[int], path: Path, *, player: str = "biomimetic",
           meshcat=None) -> Path:
    """Plays `serves` and writes their replay to `path` (an .html file); returns the path."""
    from pydrake.geometry import Meshcat, MeshcatParams

    from tabletennis.evaluation.episode import Session
    from tabletennis.world.world import World

    if not serves:
        raise ConfigError("record: no serves to record")
    session = Session(scenario, player=player)
    episodes = [session.run(k, trajectories=True)[1] for k in serves]
    if meshcat is None:
        params = MeshcatParams()
        params.host = "127.0.0.1"
        meshcat = Meshcat(params)
    meshcat.SetCameraPose(CAMERA_FROM, CAMERA_TO)
    viewer = World(scenario.world, meshcat=meshcat, publish_period=1.0 / FPS)
    viewer.finalize()
    plant, viz = viewer.plant, viewer.visualizer
    root = viewer.simulator.get_mutable_context()
    plant_ctx = plant.GetMyMutableContextFromRoot(root)
    viz_ctx = viz.GetMyContextFromRoot(root)
    ball = viewer.handles.ball_body.model_instance()
    viz.StartRecording(set_transforms_while_recording=False)
    offset = 0.0
    for arrays in episodes:
        t = arrays["t"]
        for at in np.arange(t[0], t[-1], 1.0 / FPS):
            plant.SetPositions(plant_ctx, viewer.handles.wam, _interp(t, arrays["q"], at))
            plant.SetPositions(plant_ctx, ball,
                               np.concatenate([[1.0, 0.0, 0.0, 0.0],
                                               _interp(t, arrays["ball_p"], at)]))
            root.SetTime(offset + at)
            viz.ForcedPublish(viz_ctx)
        offset += float(t[-1]) + GAP
    viz.StopRecording()
    viz.PublishRecording()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(meshcat.StaticHtml())
    return path


def contact_time(arrays: dict) -> float | None:
    """The time of the racket's contact in an episode's trajectory arrays: where the ball, flying
    towards the robot (+y), turns back towards the opponent (None if it never does)."""
    vy, y = arrays["ball_v"][:, 1], arrays["ball_p"][:, 1]
    turn = np.flatnonzero((vy[:-1] > 0.0) & (vy[1:] < 0.0) & (y[1:] > -1.0))
    return float(arrays["t"][turn[0] + 1]) if turn.size else None


def snapshot(scenario, serve: int, path: Path, *, player: str = "adaptive",
             at: float | None = None, meshcat=None) -> tuple[Path, float]:
    """One frame of a serve's episode as a static Meshcat HTML page (no animation, no grid or
    axes): at `at` [s, episode time], by default the racket's contact (`contact_time`). Returns the
    path and the frame's time."""
    from pydrake.geometry import Meshcat, MeshcatParams

    from tabletennis.evaluation.episode import Session
    from tabletennis.world.world import World

    arrays = Session(scenario, player=player).run(serve, trajectories=True)[1]
    if at is None:
        at = contact_time(arrays)
        if at is None:
            raise ConfigError(f"snapshot: serve {serve} was not hit by {player!r}; pass at=")
    if meshcat is None:
        params = MeshcatParams()
        params.host = "127.0.0.1"
        meshcat = Meshcat(params)
    meshcat.SetCameraPose(CAMERA_FROM, CAMERA_TO)
    meshcat.SetProperty("/Grid", "visible", False)
    meshcat.SetProperty("/Axes", "visible", False)
    viewer = World(scenario.world, meshcat=meshcat, publish_period=1.0 / FPS)
    viewer.finalize()
    plant = viewer.plant
    root = viewer.simulator.get_mutable_context()
    plant_ctx = plant.GetMyMutableContextFromRoot(root)
    t = arrays["t"]
    plant.SetPositions(plant_ctx, viewer.handles.wam, _interp(t, arrays["q"], at))
    plant.SetPositions(plant_ctx, viewer.handles.ball_body.model_instance(),
                       np.concatenate([[1.0, 0.0, 0.0, 0.0], _interp(t, arrays["ball_p"], at)]))
    viewer.visualizer.ForcedPublish(viewer.visualizer.GetMyContextFromRoot(root))
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(meshcat.StaticHtml())
    return path, float(at)
