"""A batch's pictures (matplotlib, PNG), from its rows and, for the stroke, one serve's trajectories.

    write_plots(rows, scenario, out_dir) -> [paths]

  * `landings.png`: the returns' landing points on the opponent's court against their targets (the
    thesis's Fig. 2.6 kind of view), returns off the court marked;
  * `hitting_plane.png`: where each serve crossed the hitting plane (the reference model's flight of
    its launch), marked hit / missed / refused by reason, with the part of the plane the planner
    accepts;
  * `stroke.png`: the ball's and the racket centre's paths of one hit serve, seen from the side and
    from above, coloured by the stage machine's stage (thesis Figs. 2.2 / 2.5). Its trajectories are
    re-simulated for the first hit serve (the episode is deterministic), unless given.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from tabletennis.evaluation.report import reason_kind
from tabletennis.frames import SceneConfig
from tabletennis.planning.stage_machine import Stage

STAGE_COLOURS = {Stage.AWAITING: "0.6", Stage.PREPARATION: "tab:blue", Stage.HITTING: "tab:red",
                 Stage.FINISHING: "tab:green"}


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _court(ax, scene: SceneConfig, *, half: str = "opponent") -> None:
    w = 0.5 * scene.table_width
    y0, y1 = ((scene.y_opponent_end, scene.y_net) if half == "opponent"
              else (scene.y_opponent_end, scene.y_robot_end))
    ax.add_patch(_rect(-w, y0, 2 * w, y1 - y0))
    ax.plot([0, 0], [y0, y1], color="white", lw=1)
    ax.axhline(scene.y_net, color="k", lw=2)
    ax.set_xlim(-w - 0.3, w + 0.3)
    ax.set_ylim(y0 - 0.3, y1 + 0.2)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m] (along the net)")
    ax.set_ylabel("y [m] (the robot at y = 0)")


def _rect(x, y, w, h):
    from matplotlib.patches import Rectangle
    return Rectangle((x, y), w, h, facecolor="#1f5f8b", edgecolor="white", lw=2, alpha=0.85)


def plot_landings(rows: list[dict], scene: SceneConfig, path: Path) -> Path:
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(5.5, 6.5))
    _court(ax, scene)
    hits = [r for r in rows if r["result"] == "hit" and r.get("p_WLand")]
    targets = {tuple(r["p_WTarget"][:2]) for r in hits if r.get("p_WTarget")}
    for t in targets:
        ax.plot(*t, marker="x", color="yellow", ms=12, mew=3)
    on = np.array([r["p_WLand"][:2] for r in hits if r.get("on_court")]).reshape(-1, 2)
    off = np.array([r["p_WLand"][:2] for r in hits if not r.get("on_court")]).reshape(-1, 2)
    for r in hits:
        if r.get("on_court") and r.get("p_WTarget"):
            ax.plot([r["p_WTarget"][0], r["p_WLand"][0]], [r["p_WTarget"][1], r["p_WLand"][1]],
                    color="yellow", lw=0.5, alpha=0.6)
    ax.scatter(on[:, 0], on[:, 1], s=14, color="white", label=f"on court ({len(on)})", zorder=3)
    if len(off):
        ax.scatter(off[:, 0], off[:, 1], s=14, color="tab:red", label=f"off court ({len(off)})",
                   zorder=3)
    ax.plot([], [], marker="x", color="yellow", ls="", label="targets")
    n = len(rows)
    ax.set_title(f"returns of {n} serves: {len(on)} on the opponent's court")
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_hitting_plane(rows: list[dict], scene: SceneConfig, plane, path: Path) -> Path:
    from matplotlib.patches import Rectangle

    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7.5, 4.2))
    w = 0.5 * scene.table_width
    ax.axhline(scene.table_top_z, color="#1f5f8b", lw=3, label="table top")
    ax.axvline(-w, color="0.7", lw=0.8)
    ax.axvline(w, color="0.7", lw=0.8)
    (x0, x1), (z0, z1) = plane.x_range, plane.z_range
    ax.add_patch(Rectangle((x0, z0), x1 - x0, z1 - z0, fill=False, ls="--", color="0.3",
                           label="accepted by the planner"))
    groups: dict[str, list] = {}
    for r in rows:
        if r["result"] == "error" or not (r.get("serve") or {}).get("p_WHittingPlane"):
            continue
        key = r["result"] if r["result"] != "refused" else f"refused: {reason_kind(r['reason'])}"
        if r["result"] == "hit":
            key = "hit, on court" if r.get("on_court") else "hit, off court"
        groups.setdefault(key, []).append(r["serve"]["p_WHittingPlane"])
    markers = {"hit, on court": ("o", "tab:green"), "hit, off court": ("o", "tab:orange"),
               "missed": ("x", "tab:red")}
    cycle = iter(["tab:purple", "tab:brown", "tab:pink", "tab:gray", "tab:olive", "tab:cyan",
                  "k", "tab:blue"])
    for key in sorted(groups):
        pts = np.array(groups[key]).reshape(-1, 3)
        m, c = markers.get(key, ("s", next(cycle, "k")))
        ax.scatter(pts[:, 0], pts[:, 2], marker=m, color=c, s=22, label=f"{key} ({len(pts)})")
    ax.set_xlabel("x [m] (along the net)")
    ax.set_ylabel("z [m] (world; the table top at %.2f)" % scene.table_top_z)
    ax.set_title(f"where each serve crossed the hitting plane y = {plane.y:g} m")
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_stroke(arrays: dict, racket_p: np.ndarray, scene: SceneConfig, path: Path,
                title: str = "") -> Path:
    """arrays: one episode's trajectory_arrays; racket_p: (N, 3) the racket centre at each sample."""
    plt = _pyplot()
    fig, (side, top) = plt.subplots(1, 2, figsize=(11, 4.2))
    stage = arrays["stage"].astype(int)
    ball = arrays["ball_p"]
    in_play = np.linalg.norm(arrays["ball_v"], axis=1) > 0.1
    for ax, (i, j), name in ((side, (1, 2), "side view (y, z)"), (top, (1, 0), "top view (y, x)")):
        ax.plot(ball[in_play, i], ball[in_play, j], color="orange", lw=1.5, label="ball")
        for s in Stage:
            k = stage == int(s)
            if k.any():
                ax.scatter(racket_p[k, i], racket_p[k, j], s=3, color=STAGE_COLOURS[s],
                           label=f"racket: {s.name.lower()}")
        ax.set_title(name)
        ax.set_xlabel("y [m]")
        ax.invert_xaxis()
    side.axhline(scene.table_top_z, color="#1f5f8b", lw=3)
    side.axvline(scene.y_robot_end, color="#1f5f8b", lw=1)
    side.set_ylabel("z [m]")
    top.set_ylabel("x [m]")
    top.axvline(scene.y_robot_end, color="#1f5f8b", lw=1)
    side.legend(fontsize=7, loc="best")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def racket_path(q: np.ndarray, scene: SceneConfig) -> np.ndarray:
    """The racket centre (N, 3) for joint angles q (N, 7), by the arm-only plant's kinematics."""
    from pydrake.multibody.plant import MultibodyPlant

    from tabletennis.world.models import add_arm_only

    plant = MultibodyPlant(0.0)
    arm = add_arm_only(plant, scene)
    plant.Finalize()
    ctx = plant.CreateDefaultContext()
    out = np.empty((len(q), 3))
    for k, qk in enumerate(q):
        plant.SetPositions(ctx, qk)
        out[k] = arm.racket_frame.CalcPoseInWorld(ctx).translation()
    return out


def write_plots(rows: list[dict], scenario, out: Path, *, stroke_arrays: dict | None = None,
                player: str = "biomimetic") -> list[Path]:
    """All three plots into `out` (module docstring); the stroke plot only if a serve was hit."""
    out = Path(out)
    scene = scenario.world.scene
    paths = [plot_landings(rows, scene, out / "landings.png"),
             plot_hitting_plane(rows, scene, scenario.planner.plane, out / "hitting_plane.png")]
    hit = next((r for r in rows if r["result"] == "hit"), None)
    if hit is not None:
        if stroke_arrays is None:
            from tabletennis.evaluation.episode import Session
            _, stroke_arrays = Session(scenario, player=player).run(hit["index"], trajectories=True)
        paths.append(plot_stroke(stroke_arrays, racket_path(stroke_arrays["q"], scene), scene,
                                 out / "stroke.png",
                                 title=f"serve {hit['index']}: ball and racket centre by stage"))
    return paths
