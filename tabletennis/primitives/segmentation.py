"""Cutting a recorded stroke into its submovements (thesis Section 3.3.3: "the recorded arm movements
were divided into submovements according to the following events: contact with the ball, zero velocity
and change in movement direction"), pure numpy.

A recording is joint positions q (K, D) at times t (K,) (velocities qd measured or, if missing, by
finite differences) and, if the ball was met, the contact time. The boundaries are

  * contact: the sample nearest the ball's contact time;
  * zero velocity: where the arm comes to rest or leaves it. The speed is measured joint by joint
    relative to a scale (`speed_scale`, e.g. the joints' speed limits, so that a slow base joint and
    a fast wrist count alike): s(t) = max_j |qd_j(t)| / scale_j. The arm rests where s is below
    `SegmentationConfig.rest_fraction` of the recording's peak s; each rest interval's first and
    last samples are boundaries (a single-sample rest, a motion passing through zero speed, gives one);
  * change of direction: where the direction of motion turns by more than `turn_angle` between two
    samples `window` apart without stopping (the motion keeps going, so it is no rest), located in
    the middle of the turn, where the directions before and after differ most. Directions are
    compared in the same scaled joint space.

Boundaries closer than `min_duration` to a stronger one (contact beats zero velocity beats change of
direction) are merged into it. Between consecutive boundaries lie the submovements; the arm at rest
is no submovement. Labels follow the stroke's order around the contact: the submovement that ends at
the contact is "hitting", the one before it "preparation", the one after it "follow_through", later
ones "return"; earlier ones and all of a recording without contact are "movement".

Shapes: K samples, D joints; times s, positions rad, velocities rad/s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tabletennis.config import require_in_range, require_positive
from tabletennis.errors import DmpError

HITTING = "hitting"
PREPARATION = "preparation"
FOLLOW_THROUGH = "follow_through"
RETURN = "return"
MOVEMENT = "movement"


@dataclass(frozen=True)
class SegmentationConfig:
    """rest_fraction: speeds below this share of the recording's peak count as rest (2 %: a tracked
    arm "at rest" drifts by well under that); turn_angle [rad]: a turn of the direction of motion
    larger than this (90 deg: the motion reverses its component along its earlier direction) is a
    change of direction; window [s]: the interval over which directions are compared (40 ms, short
    against a 250-350 ms stroke); min_duration [s]: the shortest submovement kept."""

    rest_fraction: float = 0.02
    turn_angle: float = math.pi / 2
    window: float = 0.04
    min_duration: float = 0.03

    def __post_init__(self) -> None:
        require_in_range("SegmentationConfig", "rest_fraction", self.rest_fraction, 1e-6, 0.5)
        require_in_range("SegmentationConfig", "turn_angle", self.turn_angle, 0.1, math.pi)
        require_positive("SegmentationConfig", window=self.window, min_duration=self.min_duration)


@dataclass(frozen=True, eq=False)
class Segment:
    """One submovement: samples start..end (inclusive) of the recording, its label, and why it begins
    and ends ("start", "end", "contact", "zero_velocity", "direction")."""

    start: int
    end: int
    label: str
    begins: str
    ends: str


def _checked(t, q, qd):
    t = np.asarray(t, dtype=float)
    q = np.asarray(q, dtype=float)
    if t.ndim != 1 or t.shape[0] < 3:
        raise DmpError(f"recording times must have shape (K,) with K >= 3, got {t.shape}")
    if q.ndim != 2 or q.shape[0] != t.shape[0]:
        raise DmpError(f"recording positions must have shape (K, D) = ({t.shape[0]}, D), got "
                       f"{q.shape}")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(q))):
        raise DmpError("recording times and positions must be finite")
    if not np.all(np.diff(t) > 0.0):
        k = int(np.argmin(np.diff(t)))
        raise DmpError(f"recording times must increase strictly; t[{k}] = {t[k]} >= t[{k + 1}] = "
                       f"{t[k + 1]}")
    qd = np.gradient(q, t, axis=0, edge_order=2) if qd is None else np.asarray(qd, dtype=float)
    if qd.shape != q.shape or not np.all(np.isfinite(qd)):
        raise DmpError(f"recording velocities must be finite with shape {q.shape}, got {qd.shape}")
    return t, q, qd


def scaled_speed(qd: np.ndarray, speed_scale: np.ndarray | None = None) -> np.ndarray:
    """s (K,) = max_j |qd_j| / scale_j (module docstring); scale 1 rad/s for every joint if None."""
    scale = np.ones(qd.shape[1]) if speed_scale is None else np.asarray(speed_scale, dtype=float)
    if scale.shape != (qd.shape[1],) or not np.all(scale > 0.0):
        raise DmpError(f"speed_scale must be {qd.shape[1]} positive numbers, got {speed_scale!r}")
    return np.max(np.abs(qd) / scale, axis=1)


def boundaries(t, q, qd=None, *, t_contact: float | None = None, speed_scale=None,
               config: SegmentationConfig | None = None) -> list[tuple[int, str]]:
    """The boundaries (sample index, kind) of a recording, sorted, first and last sample included
    (kinds "start" / "end"); see the module docstring."""
    cfg = config or SegmentationConfig()
    t, q, qd = _checked(t, q, qd)
    K = t.shape[0]
    s = scaled_speed(qd, speed_scale)
    peak = float(s.max())
    found: dict[int, str] = {}
    strength = {"contact": 3, "zero_velocity": 2, "direction": 1}
    if peak > 0.0:
        rest = s <= cfg.rest_fraction * peak
        edges = np.flatnonzero(np.diff(rest.astype(int)))
        for k in edges:
            # rest -> motion: the last rest sample; motion -> rest: the first rest sample
            found[int(k) if rest[k] else int(k + 1)] = "zero_velocity"
        found.update(_direction_changes(t, qd, s, rest, speed_scale, cfg))
    if t_contact is not None:
        if not (math.isfinite(t_contact) and t[0] <= t_contact <= t[-1]):
            raise DmpError(f"t_contact {t_contact!r} lies outside the recording's times "
                           f"[{t[0]}, {t[-1]}]")
        found[int(np.argmin(np.abs(t - t_contact)))] = "contact"
    # Merge boundaries closer than min_duration, keeping the stronger (then the earlier) one.
    kept: list[tuple[int, str]] = []
    for k in sorted(found):
        kind = found[k]
        if kept and t[k] - t[kept[-1][0]] < cfg.min_duration:
            if strength[kind] > strength[kept[-1][1]]:
                kept[-1] = (k, kind)
            continue
        kept.append((k, kind))
    kept = [(k, kind) for k, kind in kept
            if t[k] - t[0] >= cfg.min_duration or kind == "contact"]
    kept = [(k, kind) for k, kind in kept if t[-1] - t[k] >= cfg.min_duration or kind == "contact"]
    out = [(0, "start")] + [(k, kind) for k, kind in kept if 0 < k < K - 1] + [(K - 1, "end")]
    return out


def _direction_changes(t, qd, s, rest, speed_scale, cfg) -> dict[int, str]:
    """Where the scaled direction of motion turns by more than turn_angle across `window`, outside
    rest: in each run of samples k whose directions at k - w and k + w differ so, the k where they
    differ most (the turn's middle)."""
    scale = np.ones(qd.shape[1]) if speed_scale is None else np.asarray(speed_scale, dtype=float)
    u = qd / scale
    norm = np.linalg.norm(u, axis=1)
    moving = (~rest) & (norm > 0.0)
    u = np.where(moving[:, None], u / np.where(norm > 0.0, norm, 1.0)[:, None], 0.0)
    dt = float(np.median(np.diff(t)))
    w = max(1, int(round(0.5 * cfg.window / dt)))
    K = t.shape[0]
    if K <= 2 * w:
        return {}
    cos = np.full(K, 1.0)
    cos[w:K - w] = np.sum(u[:K - 2 * w] * u[2 * w:], axis=1)
    # Moving all across the window (no rest inside it: a stop is a zero velocity instead).
    resting = np.concatenate([[0], np.cumsum(~moving)])
    clear = np.zeros(K, bool)
    clear[w:K - w] = (resting[2 * w + 1:] - resting[:K - 2 * w]) == 0
    turning = clear & (cos < math.cos(cfg.turn_angle))
    out: dict[int, str] = {}
    edges = np.flatnonzero(np.diff(np.concatenate([[0], turning.astype(int), [0]])))
    for a, b in zip(edges[::2], edges[1::2]):
        out[int(a + np.argmin(cos[a:b]))] = "direction"
    return out


def segment(t, q, qd=None, *, t_contact: float | None = None, speed_scale=None,
            config: SegmentationConfig | None = None) -> list[Segment]:
    """The submovements of a recording (module docstring), in time order."""
    cfg = config or SegmentationConfig()
    t_arr, q_arr, qd_arr = _checked(t, q, qd)
    bounds = boundaries(t_arr, q_arr, qd_arr, t_contact=t_contact, speed_scale=speed_scale,
                        config=cfg)
    s = scaled_speed(qd_arr, speed_scale)
    rest = s <= cfg.rest_fraction * max(float(s.max()), 1e-300)
    parts = []
    for (k0, why0), (k1, why1) in zip(bounds[:-1], bounds[1:]):
        if np.all(rest[k0:k1 + 1]) or k1 - k0 < 2:
            continue   # the arm at rest, or no samples to speak of
        parts.append((k0, k1, why0, why1))
    contact = next((i for i, p in enumerate(parts) if p[3] == "contact"), None)
    out = []
    for i, (k0, k1, why0, why1) in enumerate(parts):
        if contact is None or i < contact - 1:
            label = MOVEMENT
        elif i == contact - 1:
            label = PREPARATION
        elif i == contact:
            label = HITTING
        elif i == contact + 1:
            label = FOLLOW_THROUGH
        else:
            label = RETURN
        out.append(Segment(k0, k1, label, why0, why1))
    return out
