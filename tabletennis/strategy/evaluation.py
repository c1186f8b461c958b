"""The evaluation of thesis section 4.3.2 on rally data, and how well a learned reward recovers a planted
one.

Design (thesis 4.3.2): the expert set is the expert's competitive game (condition 3); the sub-optimal
set is every game of the other subjects plus the expert's cooperative game. Leave-one-subject-out:
for each other subject (and for the expert's cooperative game, "Coop."), learn without its rallies
and without `held_out_rallies` rallies of the expert, then compare the average reward per stroke of
those expert rallies with that of the left-out subject's competitive game (or of the cooperative
game). The win/loss feature is left out of that reward (the thesis: "the feature of winning and
loosing the game were not included"), and the rest is scaled to |w|_2 = 1 so methods share a scale.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.stats import spearmanr

from tabletennis.config import require_in_range, require_positive
from tabletennis.errors import ConfigError
from tabletennis.strategy.data import RallyData
from tabletennis.strategy.features import (BACKHAND_CELLS, CELLS, FEATURE_NAMES, FOREHAND_CELLS,
                                           INDEX, WIN_LOSS, FeatureConfig, stroke_features)
from tabletennis.strategy.irl import (MmsConfig, RelEntConfig, mmg, mms, rally_feature_counts,
                                      relative_entropy)

METHODS = ("MMG", "MMS", "RE")
STATE_COLUMNS = ("ball_x", "ball_y", "ball_speed", "alpha_py", "alpha_pz", "player_x", "player_y",
                 "opponent_x", "opponent_y", "opponent_vx", "opponent_vy")
COOP = "Coop."
KEY_ELEMENTS = ("backhand", "distance", "flat")


def data_features(data: RallyData, config: FeatureConfig | None = None) -> np.ndarray:
    """(N, 20) features of every stroke row (features.stroke_features on the row's action)."""
    return stroke_features(np.stack([data["target_x"], data["target_y"]], axis=1), data["speed"],
                           data["alpha_oy"], data["alpha_oz"],
                           np.stack([data["opponent_x"], data["opponent_y"]], axis=1),
                           np.stack([data["opponent_vx"], data["opponent_vy"]], axis=1),
                           data.outcome_sign(), config)


def data_states(data: RallyData) -> np.ndarray:
    """(N, 11) the state vectors of the rows (STATE_COLUMNS) that MMS's neighbours are found in."""
    return np.stack([data[c] for c in STATE_COLUMNS], axis=1)


def strategic(w: np.ndarray) -> np.ndarray:
    """w without the win/loss weight, scaled to unit norm (the evaluated reward)."""
    v = np.array(w, dtype=float)
    v[WIN_LOSS] = 0.0
    n = np.linalg.norm(v)
    return v / n if n > 0 else v


@dataclass(frozen=True)
class EvaluationConfig:
    """seed: which expert rallies are held out; held_out_rallies: how many (the thesis's 20);
    gamma: discount of the rally feature counts; dominant: planted weights with |w| >= this fraction
    of the largest count as dominant; key_threshold: a key element comes out when its score (with the
    thesis's sign) reaches this fraction of the largest weight, i.e. when it is a dominant weight."""

    seed: int = 0
    held_out_rallies: int = 20
    gamma: float = 1.0
    mms: MmsConfig = field(default_factory=MmsConfig)
    relent: RelEntConfig = field(default_factory=RelEntConfig)
    features: FeatureConfig = field(default_factory=FeatureConfig)
    dominant: float = 0.3
    key_threshold: float = 0.3

    def __post_init__(self) -> None:
        require_positive("EvaluationConfig", held_out_rallies=self.held_out_rallies)
        require_in_range("EvaluationConfig", "gamma", self.gamma, 1e-9, 1.0)
        require_in_range("EvaluationConfig", "dominant", self.dominant, 0.0, 1.0)
        require_in_range("EvaluationConfig", "key_threshold", self.key_threshold, 0.0, 1.0)


class Experiment:
    """The data of one simulated (or recorded) study, split as the thesis splits it."""

    def __init__(self, data: RallyData, expert: str = "Expert",
                 config: EvaluationConfig | None = None):
        self.config = config or EvaluationConfig()
        self.data = data
        self.F = data_features(data, self.config.features)
        self.S = data_states(data)
        self.rally = data.rally_keys()
        player, cond = data["player"], data["condition"]
        if not np.any(player == expert):
            raise ConfigError(f"no rows of the expert {expert!r} in the data")
        self.expert = expert
        self.expert_comp = (player == expert) & (cond == "competitive")
        self.expert_coop = (player == expert) & (cond == "cooperative")
        self.non_expert = (player != expert) | self.expert_coop
        self.subjects = [p for p in dict.fromkeys(player.tolist()) if p != expert]
        ids = np.unique(self.rally[self.expert_comp])
        n = min(self.config.held_out_rallies, len(ids) // 2)
        held = np.random.default_rng(self.config.seed).choice(ids, size=n, replace=False)
        self.expert_test = self.expert_comp & np.isin(self.rally, held)
        self.expert_train = self.expert_comp & ~self.expert_test

    # Learning -----------------------------------------------------------------------------------
    def learn(self, method: str, E: np.ndarray, N: np.ndarray, horizon: int | None = None
              ) -> np.ndarray:
        """Unit weights (20,) learned by MMG / MMS / RE from expert rows E and sub-optimal rows N
        (boolean masks)."""
        g = self.config.gamma
        if method == "MMG":
            f_E = rally_feature_counts(self.F[E], self.rally[E], g).mean(axis=0)
            groups = sorted({(p, c) for p, c in zip(self.data["player"][N],
                                                    self.data["condition"][N])})
            pol = []
            for p, c in groups:
                m = N & (self.data["player"] == p) & (self.data["condition"] == c)
                pol.append(rally_feature_counts(self.F[m], self.rally[m], g).mean(axis=0))
            return mmg(f_E, np.array(pol)).w
        if method == "MMS":
            cfg = self.config.mms
            if horizon is not None:
                cfg = MmsConfig(horizon=horizon, k=cfg.k, state_scale=cfg.state_scale)
            return mms(self.F[E], self.rally[E], self.S[E], self.F[N], self.rally[N], self.S[N],
                       cfg)
        if method == "RE":
            f_E = rally_feature_counts(self.F[E], self.rally[E], g).mean(axis=0)
            return relative_entropy(f_E, rally_feature_counts(self.F[N], self.rally[N], g),
                                    self.config.relent).w
        raise ConfigError(f"unknown IRL method {method!r}; known: {METHODS}")

    def learn_all(self, method: str, horizon: int | None = None) -> np.ndarray:
        """Weights from all of the expert's competitive rallies against all sub-optimal rows."""
        return self.learn(method, self.expert_comp, self.non_expert, horizon)

    # Leave one subject out ----------------------------------------------------------------------
    def folds(self) -> list[tuple[str, np.ndarray, np.ndarray]]:
        """(left out, training sub-optimal mask, test mask) for each subject and for Coop."""
        out = []
        for s in self.subjects:
            p = self.data["player"] == s
            out.append((s, self.non_expert & ~p, p & (self.data["condition"] == "competitive")))
        out.append((COOP, self.non_expert & ~self.expert_coop, self.expert_coop))
        return out

    def reward(self, w: np.ndarray, mask: np.ndarray) -> np.ndarray:
        return self.F[mask] @ strategic(w)

    def before_terminal(self, w: np.ndarray, mask: np.ndarray, n_last: int) -> float:
        """Mean reward over the last n_last strokes of each decided rally in `mask`."""
        r = self.F @ strategic(w)
        vals = []
        idx = np.flatnonzero(mask)
        for rid in np.unique(self.rally[idx]):
            rows = idx[self.rally[idx] == rid]
            if self.data["outcome"][rows[-1]]:
                vals.extend(r[rows[-n_last:]].tolist())
        return float(np.mean(vals)) if vals else float("nan")

    def loso(self, method: str, horizon: int | None = None) -> dict[str, dict[str, float]]:
        """Per left-out subject: the average reward difference (expert minus subject) over the
        whole game, and over the last H - 1 strokes before a terminal state (H = horizon >= 2)."""
        out = {}
        for name, N, test in self.folds():
            w = self.learn(method, self.expert_train, N, horizon)
            row = {"all": float(self.reward(w, self.expert_test).mean()
                                - self.reward(w, test).mean())}
            if horizon is not None and horizon >= 2:
                row["before_terminal"] = (self.before_terminal(w, self.expert_test, horizon - 1)
                                          - self.before_terminal(w, test, horizon - 1))
            out[name] = row
        return out


def expert_rank(diffs: dict[str, dict[str, float]]) -> int:
    """1 + the number of left-out players whose average reward is at least the expert's."""
    return 1 + sum(v["all"] <= 0 for v in diffs.values())


def centred(w: np.ndarray) -> np.ndarray:
    """The 19 strategic weights with the nine cell weights' mean removed: the cell probabilities sum
    to one, so a common offset of the cell weights is a constant reward and not identifiable."""
    v = np.array(w, dtype=float)
    v[CELLS] -= v[CELLS].mean()
    return np.delete(v, WIN_LOSS)


def compare_weights(w_learned: np.ndarray, w_planted: np.ndarray, dominant: float = 0.3) -> dict:
    """Sign agreement and Spearman rank correlation of the learned weights on the planted reward's
    dominant weights (|w| >= dominant x max |w|, after centring the cells)."""
    wl, wp = centred(w_learned), centred(w_planted)
    names = np.delete(np.array(FEATURE_NAMES), WIN_LOSS)
    dom = np.abs(wp) >= dominant * np.abs(wp).max()
    sign = float(np.mean(np.sign(wl[dom]) == np.sign(wp[dom])))
    rho = float(spearmanr(wl[dom], wp[dom]).statistic) if dom.sum() >= 3 else float("nan")
    return {"sign_agreement": sign, "rank_correlation": rho, "dominant": names[dom].tolist()}


def key_elements(w: np.ndarray, threshold: float = 0.3) -> dict[str, dict]:
    """The thesis's key elements in a reward (thesis 4.4): each one's score and whether it is found
    (score >= threshold x the largest centred strategic weight).

    backhand: (mean backhand-cell weight - mean forehand-cell weight) - w_alpha_y (cross to the
    backhand raises both); distance: w_dist_opp_side (far from the opponent sideways);
    flat: -w_alpha_z."""
    v = np.array(w, dtype=float)
    scale = float(np.abs(centred(v)).max())
    scores = {"backhand": float(v[list(BACKHAND_CELLS)].mean() - v[list(FOREHAND_CELLS)].mean()
                                - v[INDEX["alpha_y"]]),
              "distance": float(v[INDEX["dist_opp_side"]]),
              "flat": float(-v[INDEX["alpha_z"]])}
    return {k: {"score": s / scale if scale > 0 else 0.0,
                "found": bool(scale > 0 and s >= threshold * scale)} for k, s in scores.items()}
