"""The reward features of thesis section 4.2.3, as pure numpy functions over arrays of strokes.

Frame. Every stroke is seen by its hitter at the near (robot) end of the table, playing to the far
court (the subject's frame; the far player's strokes are turned by `matches.to_near` first). The thesis
writes its features in table axes x = along the table towards the opponent and y = across it; here
they are the court coordinates
    l = y_net - p_y   (depth beyond the net, 0 at the net, 1.37 m at the far end line) = thesis x,
    u = p_x           (lateral; + is the right-handed far opponent's forehand side)  = thesis y,
so "alpha_y < 0 is cross to the backhand" holds as in the thesis.

Features (m = 20, in this order; names in FEATURE_NAMES), each scaled as the thesis says: into [0, 1],
alpha_y and the opponent-movement feature into [-1, 1]:
  0-8  cell_<depth>_<side>: Pr(c_i | p_b) = exp(-eps |p_b - c_i|^2) / sum_j exp(-eps |p_b - c_j|^2)
       over the 3 x 3 cells of the far court (depth short / mid / long, side backhand / middle /
       forehand).
  9    edge_depth: delta_tx = exp(-1.5 |e_tx - p_bx|), proximity to the far end line.
  10   edge_side: delta_ty = exp(-1.5 |e_ty - p_by|), proximity to the nearer side line.
  11   dist_opp_depth: delta_ox = |p_ox - p_bx| (depth) / depth_scale, clipped to 1.
  12   dist_opp_side: delta_oy = |p_oy - p_by| (lateral) / side_scale, clipped to 1.
  13   elbow: exp(-|u_e - (u_b + tan(alpha_y) (l_e - l_b))|): the lateral miss of the ball's straight
       extrapolation to the elbow's depth (the thesis's delta_elbow, written geometrically).
  14   speed: |v_b| / speed_scale, clipped to 1.
  15   opp_motion: v_o = 10 (p_oy - p_by) v_oy (lateral), / motion_scale, clipped to [-1, 1].
  16   alpha_y: / alpha_y_scale, clipped to [-1, 1].   17  alpha_z: / alpha_z_scale, clipped to [0, 1].
  18   smash: 1 if |v_b| > smash_speed (10 m/s) else 0.
  19   win_loss: +1 on the stroke before a won terminal state, -1 before a lost one, else 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tabletennis.config import require_positive
from tabletennis.frames import SceneConfig

DEPTHS = ("short", "mid", "long")
SIDES = ("backhand", "middle", "forehand")
CELL_NAMES = tuple(f"cell_{d}_{s}" for d in DEPTHS for s in SIDES)
FEATURE_NAMES = CELL_NAMES + ("edge_depth", "edge_side", "dist_opp_depth", "dist_opp_side", "elbow",
                              "speed", "opp_motion", "alpha_y", "alpha_z", "smash", "win_loss")
N_FEATURES = len(FEATURE_NAMES)
INDEX = {n: i for i, n in enumerate(FEATURE_NAMES)}
CELLS = slice(0, 9)
WIN_LOSS = INDEX["win_loss"]
#: the columns of the cells on each side of the opponent (for "plays to the backhand")
BACKHAND_CELLS = tuple(INDEX[f"cell_{d}_backhand"] for d in DEPTHS)
FOREHAND_CELLS = tuple(INDEX[f"cell_{d}_forehand"] for d in DEPTHS)


@dataclass(frozen=True)
class FeatureConfig:
    """Shape and scale constants of the features (thesis section 4.2.3). SI units.

    cell_shape: eps of the soft cell assignment [1/m^2]. edge_decay: the thesis's 1.5 [1/m].
    depth_scale, side_scale: distances mapping to 1 [m]. speed_scale [m/s]. motion_scale: value of
    10 (p_oy - p_by) v_oy mapping to 1 [m^2/s]. alpha_y_scale, alpha_z_scale [rad].
    smash_speed: the thesis's 10 m/s. elbow_offset: the opponent's elbow relative to his racket hand,
    (lateral u, depth l) [m]: a right-hander's elbow is to his left (-u) and behind (+l) the hand.
    """

    cell_shape: float = 8.0
    edge_decay: float = 1.5
    depth_scale: float = 2.5
    side_scale: float = 1.5
    speed_scale: float = 15.0
    motion_scale: float = 10.0
    alpha_y_scale: float = 0.7
    alpha_z_scale: float = 1.0
    smash_speed: float = 10.0
    elbow_offset: tuple[float, float] = (-0.2, 0.15)

    def __post_init__(self) -> None:
        require_positive("FeatureConfig", cell_shape=self.cell_shape, edge_decay=self.edge_decay,
                         depth_scale=self.depth_scale, side_scale=self.side_scale,
                         speed_scale=self.speed_scale, motion_scale=self.motion_scale,
                         alpha_y_scale=self.alpha_y_scale, alpha_z_scale=self.alpha_z_scale,
                         smash_speed=self.smash_speed)


def court_coordinates(p_xy: np.ndarray, scene: SceneConfig | None = None) -> np.ndarray:
    """(N, 2) world (x, y) on or around the far court -> (N, 2) court (u, l) = (x, y_net - y)."""
    scene = scene or SceneConfig()
    p = np.asarray(p_xy, dtype=float)
    return np.stack([p[..., 0], scene.y_net - p[..., 1]], axis=-1)


def cell_centres(scene: SceneConfig | None = None) -> np.ndarray:
    """(9, 2) court (u, l) centres of the 3 x 3 cells of the far court (thesis Fig. 4.2b), in the
    order of CELL_NAMES: depth rows short -> long, sides backhand (-u) -> forehand (+u)."""
    scene = scene or SceneConfig()
    w, h = scene.table_width, 0.5 * scene.table_length
    us, ls = (np.arange(3) - 1.0) * w / 3.0, (np.arange(3) + 0.5) * h / 3.0
    return np.array([(u, l) for l in ls for u in us])


def cell_probabilities(ul_b: np.ndarray, eps: float, centres: np.ndarray) -> np.ndarray:
    """(N, 2) bounce points (u, l) -> (N, 9) soft assignment Pr(c_i | p_b) (thesis 4.2.3)."""
    d2 = ((ul_b[:, None, :] - centres[None, :, :]) ** 2).sum(axis=2)
    a = -eps * d2
    a -= a.max(axis=1, keepdims=True)
    e = np.exp(a)
    return e / e.sum(axis=1, keepdims=True)


def stroke_features(p_WBounce: np.ndarray, speed: np.ndarray, alpha_y: np.ndarray,
                    alpha_z: np.ndarray, p_WOpponent: np.ndarray, v_WOpponent: np.ndarray,
                    outcome: np.ndarray | None = None, config: FeatureConfig | None = None,
                    scene: SceneConfig | None = None) -> np.ndarray:
    """The (N, 20) feature matrix of N strokes (thesis 4.2.3; see the module docstring).

    p_WBounce (N, 2): the ball's bounce (x, y) on the far court; speed (N,) [m/s] and alpha_y,
    alpha_z (N,) [rad] at that bounce; p_WOpponent, v_WOpponent (N, 2): the opponent's racket hand
    (x, y) and its velocity when the stroke is chosen; outcome (N,): +1 won / -1 lost after this
    stroke, 0 not terminal (None: all 0).
    """
    cfg, scene = config or FeatureConfig(), scene or SceneConfig()
    p_b = np.atleast_2d(np.asarray(p_WBounce, dtype=float))
    n = len(p_b)
    vec = lambda a: np.broadcast_to(np.asarray(a, dtype=float), (n,))   # noqa: E731
    speed, alpha_y, alpha_z = vec(speed), vec(alpha_y), vec(alpha_z)
    ul_b = court_coordinates(p_b, scene)
    ul_o = court_coordinates(np.broadcast_to(np.asarray(p_WOpponent, float), (n, 2)), scene)
    v_o = np.broadcast_to(np.asarray(v_WOpponent, dtype=float), (n, 2))
    half_w, half_l = 0.5 * scene.table_width, 0.5 * scene.table_length
    F = np.zeros((n, N_FEATURES))
    F[:, CELLS] = cell_probabilities(ul_b, cfg.cell_shape, cell_centres(scene))
    F[:, INDEX["edge_depth"]] = np.exp(-cfg.edge_decay * np.abs(half_l - ul_b[:, 1]))
    F[:, INDEX["edge_side"]] = np.exp(-cfg.edge_decay * np.abs(half_w - np.abs(ul_b[:, 0])))
    F[:, INDEX["dist_opp_depth"]] = np.minimum(np.abs(ul_o[:, 1] - ul_b[:, 1]) / cfg.depth_scale, 1)
    F[:, INDEX["dist_opp_side"]] = np.minimum(np.abs(ul_o[:, 0] - ul_b[:, 0]) / cfg.side_scale, 1)
    ul_e = ul_o + np.asarray(cfg.elbow_offset)[None, :]
    miss = ul_e[:, 0] - (ul_b[:, 0] + np.tan(alpha_y) * (ul_e[:, 1] - ul_b[:, 1]))
    F[:, INDEX["elbow"]] = np.exp(-np.abs(miss))
    F[:, INDEX["speed"]] = np.minimum(speed / cfg.speed_scale, 1.0)
    motion = 10.0 * (ul_o[:, 0] - ul_b[:, 0]) * v_o[:, 0]
    F[:, INDEX["opp_motion"]] = np.clip(motion / cfg.motion_scale, -1.0, 1.0)
    F[:, INDEX["alpha_y"]] = np.clip(alpha_y / cfg.alpha_y_scale, -1.0, 1.0)
    F[:, INDEX["alpha_z"]] = np.clip(alpha_z / cfg.alpha_z_scale, 0.0, 1.0)
    F[:, INDEX["smash"]] = (speed > cfg.smash_speed).astype(float)
    if outcome is not None:
        F[:, WIN_LOSS] = vec(outcome)
    return F


def bounce_angles(v_WBall: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(N, 3) ball velocities just before a bounce on the far court -> (alpha_y, alpha_z) [rad].

    alpha_y = atan2(v_x, -v_y): the direction in the table's plane, 0 straight down the table, > 0
    towards +x (the far opponent's forehand). alpha_z = atan2(-v_z, |v_xy|): the descent angle below
    the horizontal, small = flat (thesis Fig. 4.3)."""
    v = np.atleast_2d(np.asarray(v_WBall, dtype=float))
    return np.arctan2(v[:, 0], -v[:, 1]), np.arctan2(-v[:, 2], np.hypot(v[:, 0], v[:, 1]))
