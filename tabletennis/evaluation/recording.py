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
