"""Where the robot aims and where its returns land: the uniform strategy beside the learned (IRL)
one, from real `tabletennis evaluate` runs.

    python examples/robot_aim.py [--reward data/reward_mms_quick.json] [--balls 40] [--seed 0]
                                 [--player adaptive] [--perception true] [--work out/robot_aim]
                                 [--out docs/robot_aim.png]

Runs (or resumes: the batches are resumable) two evaluations with the same serves and seed,

    tabletennis evaluate --player adaptive --perception true --balls 40 --seed 0 --out WORK/uniform
    tabletennis evaluate ... --strategy irl --reward data/reward_mms_quick.json --out WORK/irl

and draws, from their serves.jsonl rows: the targets the robot was planned to hit (squares, area =
how often), the landing points of its returns (dots: on the opponent's court; red: off it) joined to
their targets, and, for the learned strategy, the opponent's racket hand it aimed against (crosses
coloured by x). Both runs draw the same opponent for the same serve (its draw depends only on
the scenario's seed and the ball's draw index), so the uniform run's distance to the opponent is
measured against the opponent the learned strategy saw on that serve, which the uniform one
ignores. Right: the lateral distance between the landing point and the opponent's hand, per
returned ball, and each return's landing error (landing point minus target).

The reward file data/reward_mms_quick.json is the smallest documented one:
`python -m tabletennis.strategy learn --quick --seed 0 --out data/reward_mms_quick.json`
(MMS, H = 3, from a one-set-per-game simulated study with the thesis's expert planted).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from tabletennis.cli import main as tabletennis  # noqa: E402
from tabletennis.evaluation.batch import ROWS, SCENARIO, read_rows  # noqa: E402
from tabletennis.frames import SceneConfig  # noqa: E402
from tabletennis.players.strategy import scenario_strategy  # noqa: E402
from tabletennis.scenario import load_scenario  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
REWARD = REPO / "data" / "reward_mms_quick.json"


def run(work: Path, *, reward: Path, balls: int, seed: int, player: str, perception: str) -> dict:
    """Both evaluations (resumed if WORK holds them); {name: folder}."""
    common = ["evaluate", "--player", player, "--perception", perception, "--balls", str(balls),
              "--seed", str(seed), "--workers", "1", "--no-plots"]
    runs = {"uniform": work / "uniform", "irl": work / "irl"}
    for name, out in runs.items():
        extra = ["--strategy", "irl", "--reward", str(reward)] if name == "irl" else []
        if tabletennis(common + extra + ["--out", str(out)]) != 0:
            raise SystemExit(f"tabletennis evaluate ({name}) failed")
    return runs


def _figures(rows: list[dict], opponent) -> dict:
    """The figures of one run; opponent(index) -> (p, v) of the learned strategy's draw."""
    n = len(rows)
    hits = [r for r in rows if r["result"] == "hit" and r["p_WTarget"] is not None]
    court = [r for r in hits if r["on_court"]]
    T = np.array([r["p_WTarget"][:2] for r in hits]).reshape(-1, 2)
    O = np.array([opponent(r["strategy_index"])[0] for r in hits]).reshape(-1, 2)
    Lc = np.array([r["p_WLand"][:2] for r in court]).reshape(-1, 2)
    Oc = np.array([opponent(r["strategy_index"])[0] for r in court]).reshape(-1, 2)
    err = [r["target_error_m"] for r in court if r["target_error_m"] is not None]

    def mean(a):
        return round(float(np.mean(a)), 4) if len(a) else None

    third = SceneConfig().table_width / 6.0          # the backhand third: x < -w / 6 (cells)
    return {"serves": n, "hit_rate": round(sum(r["result"] == "hit" for r in rows) / n, 4),
            "on_court_rate":
            round(len(court) / n, 4),
            "refused_rate": round(sum(r["result"] == "refused" for r in rows) / n, 4),
            "distinct_targets": int(len(np.unique(T, axis=0))) if len(T) else 0,
            "mean_abs_target_x_minus_opponent_x_m": mean(np.abs(T[:, 0] - O[:, 0])),
            "mean_abs_landing_x_minus_opponent_x_m": mean(np.abs(Lc[:, 0] - Oc[:, 0])),
            "targets_in_backhand_third_share": mean(T[:, 0] < -third),
            "landings_in_backhand_third_share": mean(Lc[:, 0] < -third),
            "mean_landing_error_m": mean(err), "max_landing_error_m":
            round(float(np.max(err)), 4) if err else None,
            "mean_landing_xy": [round(float(v), 4) for v in Lc.mean(axis=0)] if len(Lc) else None}


def _court(ax, scene: SceneConfig) -> None:
    w = 0.5 * scene.table_width
    depth = scene.y_net - scene.y_opponent_end
    ax.add_patch(plt.Rectangle((-w, scene.y_opponent_end), 2 * w, depth, facecolor="#1f5f3f",
                               edgecolor="white", lw=2, zorder=0))
    ax.plot([0, 0], [scene.y_opponent_end, scene.y_net], color="white", lw=0.8, zorder=1)
    ax.plot([-w - 0.15, w + 0.15], [scene.y_net, scene.y_net], color="k", lw=3, zorder=1)
    ax.set_xlim(-1.0, 1.0)
    ax.set_ylim(-3.9, -1.55)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]  (-x: the opponent's backhand)")
    ax.set_ylabel("y [m]")


def _panel(ax, rows, opponent, scene, title, figures, *, show_opponent: bool) -> None:
    _court(ax, scene)
    hits = [r for r in rows if r["result"] == "hit" and r["p_WTarget"] is not None]
    if show_opponent:
        O = np.array([opponent(r["strategy_index"])[0] for r in hits]).reshape(-1, 2)
        ax.scatter(O[:, 0], O[:, 1], c=O[:, 0], cmap="coolwarm", vmin=-0.7, vmax=0.7, marker="x",
                   s=22, zorder=2, label="opponent's hand (drawn per serve)")
    for r in hits:
        if r["on_court"]:
            ax.plot([r["p_WTarget"][0], r["p_WLand"][0]], [r["p_WTarget"][1], r["p_WLand"][1]],
                    color="white", lw=0.6, alpha=0.7, zorder=2)
    T = np.array([r["p_WTarget"][:2] for r in hits]).reshape(-1, 2)
    if len(T):
        pts, counts = np.unique(T, axis=0, return_counts=True)
        ax.scatter(pts[:, 0], pts[:, 1], s=14 * counts, marker="s", facecolor="none",
                   edgecolor="#f0c040", lw=1.5, zorder=3, label="target (area: how often)")
    on = np.array([r["p_WLand"][:2] for r in hits if r["on_court"]]).reshape(-1, 2)
    off = np.array([r["p_WLand"][:2] for r in hits if not r["on_court"] and r["p_WLand"]])
    ax.scatter(on[:, 0], on[:, 1], s=12, color="#f8f8f8", edgecolor="k", lw=0.4, zorder=4,
               label="landing")
    if off.size:
        off = off.reshape(-1, 2)
        ax.scatter(off[:, 0], off[:, 1], s=20, color="#d03030", zorder=4, label="off the court")
    f = figures
    ax.set_title(f"{title}\n{f['serves']} serves: {f['on_court_rate']:.0%} returned, "
                 f"{f['refused_rate']:.0%} refused; landing error "
                 f"{100 * f['mean_landing_error_m']:.1f} cm", fontsize=10)
    ax.legend(loc="lower right", fontsize=7, framealpha=0.8)


def make_figure(runs: dict, out: Path) -> dict:
    scene = SceneConfig()
    rows = {k: read_rows(Path(v) / ROWS) for k, v in runs.items()}
    learned = scenario_strategy(load_scenario(Path(runs["irl"]) / SCENARIO))
    opponent = learned.opponent
    figures = {k: _figures(v, opponent) for k, v in rows.items()}
    fig, axes = plt.subplots(1, 4, figsize=(21, 6.2), layout="constrained",
                             gridspec_kw={"width_ratios": [1, 1, 0.8, 0.8]})
    _panel(axes[0], rows["uniform"], opponent, scene, "uniform strategy (thesis 2.3.3)",
           figures["uniform"], show_opponent=False)
    _panel(axes[1], rows["irl"], opponent, scene,
           f"learned strategy ({learned.reward.method or 'IRL'} reward)", figures["irl"],
           show_opponent=True)
    ax = axes[2]
    bins = np.linspace(0.0, 1.6, 17)
    for name, color in (("uniform", "#f0c040"), ("irl", "#4060c0")):
        d = [abs(r["p_WLand"][0] - opponent(r["strategy_index"])[0][0]) for r in rows[name]
             if r["result"] == "hit" and r["on_court"] and r["strategy_index"] is not None]
        ax.hist(d, bins=bins, color=color, alpha=0.7,
                label=f"{name}: mean {np.mean(d):.2f} m" if d else name)
    ax.set_xlabel("|landing x - opponent's hand x| [m]")
    ax.set_ylabel("returns on the opponent's court")
    ax.set_title("how far sideways from the opponent the returns land\n(the same opponent per "
                 "serve in both runs)", fontsize=10)
    ax.legend()
    ax = axes[3]
    for name, color, marker in (("uniform", "#c09010", "o"), ("irl", "#4060c0", "s")):
        d = np.array([np.subtract(r["p_WLand"][:2], r["p_WTarget"][:2]) for r in rows[name]
                      if r["result"] == "hit" and r["on_court"] and r["p_WTarget"]]).reshape(-1, 2)
        ax.scatter(100 * d[:, 0], 100 * d[:, 1], color=color, marker=marker, s=18, alpha=0.75,
                   label=f"{name}: mean |error| "
                         f"{100 * figures[name]['mean_landing_error_m']:.1f} cm")
    ax.axhline(0, color="0.6", lw=0.6)
    ax.axvline(0, color="0.6", lw=0.6)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("landing - target, x [cm]")
    ax.set_ylabel("landing - target, y [cm]")
    ax.set_title("landing errors of the returns", fontsize=10)
    ax.legend(fontsize=8)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return {"out": str(out), **figures}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--reward", type=Path, default=REWARD)
    ap.add_argument("--balls", type=int, default=40)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--player", default="adaptive")
    ap.add_argument("--perception", default="true")
    ap.add_argument("--work", type=Path, default=REPO / "out" / "robot_aim")
    ap.add_argument("--out", type=Path, default=REPO / "docs" / "robot_aim.png")
    args = ap.parse_args()
    t = time.perf_counter()
    runs = run(args.work, reward=args.reward, balls=args.balls, seed=args.seed,
               player=args.player, perception=args.perception)
    res = make_figure(runs, args.out)
    print(json.dumps(res, indent=2))
    print(f"in {time.perf_counter() - t:.1f} s")


if __name__ == "__main__":
    main()
