"""Where the robot aims: the uniform strategy (thesis 2.3.3) beside the strategy learned by IRL.

    python examples/strategy_targets.py [--reward reward.json] [--balls 300] [--seed 0]
                                        [--out docs/strategy_targets.png]

Without --reward it first learns one (MMS, thesis 4.2.2) from a quick simulated study with the
thesis's expert planted (python -m tabletennis.strategy learn writes the same kind of file). For each
ball index the learned strategy draws the opponent's racket-hand position (seeded per index) and picks
the target and net height of highest learned reward; the uniform strategy ignores the opponent. Left:
the uniform targets (marker area = how often); second: the learned targets, coloured by where the
opponent stood (x), with the opponents' positions as crosses; third: the same for the reward we
planted in the simulated expert (what a perfect recovery would aim at); right: net-crossing heights.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from tabletennis.frames import SceneConfig  # noqa: E402
from tabletennis.planning.strategy import StrategyConfig, UniformStrategy  # noqa: E402
from tabletennis.strategy.learned import (IrlStrategy, IrlStrategyConfig, LearnedReward,  # noqa: E402
                                          learn_reward, load_reward)
from tabletennis.strategy.matches import MatchSimulator, study_config  # noqa: E402
from tabletennis.strategy.players import THESIS_EXPERT, default_roster, reward_vector  # noqa: E402


def _court(ax, scene: SceneConfig) -> None:
    w = 0.5 * scene.table_width
    ax.add_patch(plt.Rectangle((-w, scene.y_opponent_end), 2 * w, scene.y_net - scene.y_opponent_end,
                               facecolor="#1f5f3f", edgecolor="white", lw=2, zorder=0))
    ax.plot([0, 0], [scene.y_opponent_end, scene.y_net], color="white", lw=0.8, zorder=1)
    ax.plot([-w - 0.15, w + 0.15], [scene.y_net, scene.y_net], color="k", lw=3, zorder=1)
    ax.set_xlim(-1.0, 1.0)
    ax.set_ylim(-3.9, -1.55)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]  (+x: the opponent's forehand)")
    ax.set_ylabel("y [m]")


def make_figure(*, reward_path: str | None = None, balls: int = 300, seed: int = 0,
                out: str = "docs/strategy_targets.png") -> dict:
    """Draws the figure; returns a summary of the two strategies' targets."""
    scene = SceneConfig()
    if reward_path:
        reward = load_reward(reward_path)
    else:
        study = MatchSimulator(study_config(quick=True, seed=seed)).study(
            default_roster(THESIS_EXPERT, seed=seed))
        reward = learn_reward(study.data, "MMS")
    uniform = UniformStrategy(StrategyConfig(seed=seed))
    learned = IrlStrategy(reward, IrlStrategyConfig(seed=seed))
    planted = IrlStrategy(LearnedReward(reward_vector(THESIS_EXPERT), reward.features, "planted"),
                          IrlStrategyConfig(seed=seed))
    u = [uniform.choose(k) for k in range(balls)]
    O = np.array([learned.opponent(k)[0] for k in range(balls)])
    t = [learned.choose(k) for k in range(balls)]
    q = [planted.choose(k) for k in range(balls)]
    U, L, Q = (np.array([x.p_WTarget[:2] for x in s]) for s in (u, t, q))

    fig, axes = plt.subplots(1, 4, figsize=(19, 6.0), layout="constrained",
                             gridspec_kw={"width_ratios": [1, 1, 1, 0.9]})
    ax = axes[0]
    _court(ax, scene)
    pts, counts = np.unique(U, axis=0, return_counts=True)
    ax.scatter(pts[:, 0], pts[:, 1], s=8 * counts, color="#f0c040", edgecolor="k", zorder=2)
    ax.set_title(f"uniform strategy: {balls} balls")
    jitter = np.random.default_rng(0).normal(0, 0.035, L.shape)    # to show how many share a target
    for ax, P, title in ((axes[1], L, f"learned ({reward.method or 'IRL'}) reward"),
                         (axes[2], Q, "planted expert reward (reference)")):
        _court(ax, scene)
        ax.scatter(O[:, 0], O[:, 1], c=O[:, 0], cmap="coolwarm", vmin=-0.7, vmax=0.7, marker="x",
                   s=14, zorder=2)
        sc = ax.scatter(P[:, 0] + jitter[:, 0], P[:, 1] + jitter[:, 1], c=O[:, 0], cmap="coolwarm",
                        vmin=-0.7, vmax=0.7, edgecolor="k", lw=0.4, s=18, alpha=0.8, zorder=3)
        ax.set_title(f"{title},\nopponent (crosses) drawn per ball")
    fig.colorbar(sc, ax=list(axes[1:3]), shrink=0.7, label="opponent's hand x [m]")
    ax = axes[3]
    zu, zl, zq = (np.array([x.z_net for x in s]) - scene.net_top_z for s in (u, t, q))
    bins = np.linspace(0.0, max(zu.max(), zl.max(), zq.max()) + 0.02, 25)
    ax.hist(zu, bins=bins, color="#f0c040", alpha=0.8, label="uniform")
    ax.hist(zl, bins=bins, color="#4060c0", alpha=0.7, label="learned")
    ax.hist(zq, bins=bins, color="#c04040", alpha=0.5, label="planted")
    ax.set_xlabel("ball centre above the net's top at the net [m]")
    ax.set_ylabel("balls")
    ax.legend()
    ax.set_title("net-crossing height")
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return {"out": out, "balls": balls,
            "backhand_share": {"uniform": float(np.mean(U[:, 0] < 0)),
                               "learned": float(np.mean(L[:, 0] < 0)),
                               "planted": float(np.mean(Q[:, 0] < 0))},
            "mean_lateral_distance_to_opponent_m": {
                "uniform": float(np.abs(U[:, 0] - O[:, 0]).mean()),
                "learned": float(np.abs(L[:, 0] - O[:, 0]).mean()),
                "planted": float(np.abs(Q[:, 0] - O[:, 0]).mean())},
            "mean_net_clearance_m": {"uniform": float(zu.mean()), "learned": float(zl.mean()),
                                     "planted": float(zq.mean())}}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--reward", default=None, help="reward file (JSON); default: learn one")
    ap.add_argument("--balls", type=int, default=300)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="docs/strategy_targets.png")
    args = ap.parse_args()
    t = time.perf_counter()
    res = make_figure(reward_path=args.reward, balls=args.balls, seed=args.seed, out=args.out)
    print(f"{res} in {time.perf_counter() - t:.1f} s")


if __name__ == "__main__":
    main()
