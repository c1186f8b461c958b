"""Demonstrations of striking movements: one recorded stroke with its submovements and its context,
the file they are kept in, and the movement library learned from them (one hitting DMP per
demonstration, thesis Algorithm 4).

A `Demonstration` is what a recording of an arm gives, whether the simulated player's own stroke
(evaluation/demos.py records those) or a real arm moved by a teacher (kinesthetic teach-in): joint
positions and velocities over time, the time the racket met the ball, and the primitive's augmented
state s~ = [p_WBall (3), v_WBall (3), T (1)]: the ball's position and velocity just before the contact
(thesis Section 3.3.3: "the Cartesian ball positions and velocities at the hitting point") and the time
from the start of the hitting submovement to the contact (Section 3.2.1's "time until hitting the
ball", part of the augmented state: a stroke fits the time the ball leaves). `demonstration_from_
recording` builds one from raw arrays: it finds the contact in the ball's track when it is not given
(the largest jump of the ball's velocity), fits the ball's state at the contact (`ball_state_at`), cuts
the arm's motion into submovements (primitives/segmentation.py) and appends T. The hitting primitive is
learned from the submovement that ends at the contact (`hitting_primitive`).

Format "tabletennis.demonstrations", version 1: one NumPy .npz archive, written without pickles and
read with allow_pickle=False, by the same checked reader as the primitive library (library.py: every
member's CRC-32 checked, every key, dtype, shape and value checked, errors naming the file):

    key                     dtype / shape   meaning
    format                  str, ()         "tabletennis.demonstrations"
    version                 int, ()         1
    count                   int, ()         M >= 1
    d{i}.source             str, ()         who moved the arm: "biomimetic", "adaptive", "kinesthetic", ...
    d{i}.t                  float64, (K,)   sample times, s, strictly increasing
    d{i}.q                  float64, (K, D) joint positions, rad
    d{i}.qd                 float64, (K, D) joint velocities, rad/s
    d{i}.t_contact          float64, ()     the ball-racket contact, s (NaN: none in the recording)
    d{i}.augmented_state    float64, (S,)   s~ (S = 7 above; S = 0 if unknown)
    d{i}.segment_bounds     int64, (P, 2)   first and last sample of each submovement
    d{i}.segment_labels     str, (P,)       "preparation", "hitting", "follow_through", "return", ...
    d{i}.segment_reasons    str, (P, 2)     why each begins and ends: "start", "end", "contact",
                                            "zero_velocity", "direction" (segmentation.py)
    d{i}.reward             float64, ()     the stroke's reward exp(-distance of the return's bounce to
                                            its target [m]) (NaN: unknown)

Later versions add keys and bump `version`; readers refuse versions they do not know.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np
from scipy.interpolate import CubicHermiteSpline

from tabletennis.errors import DataFormatError, DmpError
from tabletennis.primitives.config import DmpConfig, Formulation
from tabletennis.primitives.learning import learn_primitive
from tabletennis.primitives.library import (FORMAT_NAME as LIBRARY_FORMAT, LibraryEntry,
                                            _Reader, _read_arrays, load_library, write_npz)
from tabletennis.primitives.primitive import DmpPrimitive
from tabletennis.primitives.segmentation import (HITTING, Segment, SegmentationConfig,
                                                 segment)

FORMAT_NAME = "tabletennis.demonstrations"
FORMAT_VERSION = 1
#: Size of the augmented state: the ball's position and velocity at the contact, the hit's time.
AUGMENTED_SIZE = 7


@dataclass(frozen=True, eq=False)
class Demonstration:
    """One recorded stroke (module docstring): t (K,), q and qd (K, D), t_contact (s, NaN if none),
    augmented_state (S,), its submovements, source, reward (NaN if unknown)."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    t_contact: float
    augmented_state: np.ndarray
    segments: tuple[Segment, ...]
    source: str = ""
    reward: float = math.nan

    @property
    def n_dofs(self) -> int:
        return self.q.shape[1]

    def submovement(self, label: str) -> Segment:
        """The first submovement with this label; DmpError if there is none."""
        for s in self.segments:
            if s.label == label:
                return s
        raise DmpError(f"the demonstration ({self.source or 'unnamed'}) has no {label!r} "
                       f"submovement; it has {[s.label for s in self.segments]}")

    def hitting(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(t, q, qd) of the hitting submovement: its samples up to the contact."""
        s = self.submovement(HITTING)
        sl = slice(s.start, s.end + 1)
        return self.t[sl], self.q[sl], self.qd[sl]


def ball_state_at(ball_t, ball_p, t: float, *, samples: int = 6,
                  max_window: float = 0.15) -> np.ndarray:
    """The ball's position and velocity (6,) at time t from its track before t: a quadratic in time
    per axis (a flight of constant acceleration: gravity and the nearly constant drag over a tenth of
    a second), least squares over the last `samples` samples at or before t, none older than
    `max_window` s (6 samples: 10 ms at 500 Hz, 83 ms at a 60 Hz camera). Needs 4 samples."""
    bt = np.asarray(ball_t, dtype=float)
    bp = np.asarray(ball_p, dtype=float)
    if bt.ndim != 1 or bp.shape != (bt.shape[0], 3):
        raise DmpError(f"ball track must be times (N,) and positions (N, 3), got {bt.shape} and "
                       f"{bp.shape}")
    near = np.flatnonzero((bt <= t + 1e-12) & (bt >= t - max_window))[-samples:]
    if near.size < 4:
        raise DmpError(f"the ball track has {near.size} samples in the {max_window} s before "
                       f"t = {t}; at least 4 are needed to fit its state there")
    dt = bt[near] - t
    A = np.stack([np.ones_like(dt), dt, 0.5 * dt * dt], axis=1)
    coef, *_ = np.linalg.lstsq(A, bp[near], rcond=None)
    return np.concatenate([coef[0], coef[1]])


def contact_time(ball_t, ball_p) -> float:
    """The ball-racket contact in a ball track: the middle of the sample interval across which the
    ball's finite-difference velocity jumps most."""
    bt = np.asarray(ball_t, dtype=float)
    bp = np.asarray(ball_p, dtype=float)
    if bt.ndim != 1 or bt.shape[0] < 4 or bp.shape != (bt.shape[0], 3):
        raise DmpError(f"ball track must be times (N >= 4,) and positions (N, 3), got {bt.shape} "
                       f"and {bp.shape}")
    v = np.diff(bp, axis=0) / np.diff(bt)[:, None]
    k = int(np.argmax(np.linalg.norm(np.diff(v, axis=0), axis=1)))
    return float(bt[k + 1])


def demonstration_from_recording(t, q, qd=None, *, t_contact: float | None = None, ball_t=None,
                                 ball_p=None, ball_state=None, augmented_state=None,
                                 source: str = "", reward: float = math.nan, speed_scale=None,
                                 config: SegmentationConfig | None = None) -> Demonstration:
    """A Demonstration from a recording (module docstring). t (K,), q (K, D), qd (K, D) or None
    (finite differences); t_contact or a ball track (ball_t (N,), ball_p (N, 3)) to find it in; the
    ball's state at the contact, [p, v] (6,), given or fitted from the track; the augmented state
    [ball state, T] made from it, or given whole (augmented_state); speed_scale (D,): see
    segmentation.py."""
    t = np.asarray(t, dtype=float)
    q = np.asarray(q, dtype=float)
    if qd is None and q.ndim == 2 and t.ndim == 1 and t.shape[0] == q.shape[0] >= 3:
        qd = np.gradient(q, t, axis=0, edge_order=2)
    has_ball = ball_t is not None and ball_p is not None
    if t_contact is None and has_ball:
        t_contact = contact_time(ball_t, ball_p)
    parts = segment(t, q, qd, t_contact=t_contact, speed_scale=speed_scale, config=config)
    if ball_state is None and augmented_state is None and t_contact is not None and has_ball:
        ball_state = ball_state_at(ball_t, ball_p, t_contact)
    if augmented_state is None:
        hit = next((p for p in parts if p.label == HITTING), None)
        if ball_state is not None and hit is not None:
            augmented_state = np.concatenate([np.asarray(ball_state, dtype=float).ravel(),
                                              [t[hit.end] - t[hit.start]]])
        else:
            augmented_state = np.zeros(0)
    s = np.asarray(augmented_state, dtype=float)
    if s.ndim != 1 or not np.all(np.isfinite(s)):
        raise DmpError(f"augmented_state must be a finite vector, got {augmented_state!r}")
    return Demonstration(t=t, q=q, qd=np.asarray(qd, dtype=float),
                         t_contact=math.nan if t_contact is None else float(t_contact),
                         augmented_state=s, segments=tuple(parts), source=str(source),
                         reward=float(reward))


def hitting_primitive(demo: Demonstration, *, formulation: Formulation = Formulation.MUELLING,
                      config: DmpConfig | None = None) -> DmpPrimitive:
    """Imitation learning (Algorithm 4) of the demonstration's hitting submovement: g_f and g-dot_f
    are the arm's position and velocity at the contact, T_f the submovement's duration. A submovement
    sampled more coarsely than the regression needs (2 samples per basis function) is resampled
    first, by the cubic Hermite interpolant of its positions and velocities."""
    config = config or DmpConfig()
    t, q, qd = demo.hitting()
    need = 2 * config.n_basis + 1
    if t.shape[0] < need:
        spline = CubicHermiteSpline(t, q, qd, axis=0)
        t = np.linspace(t[0], t[-1], need)
        q, qd = spline(t), spline(t, 1)
    return learn_primitive(t, q, qd, formulation=formulation, config=config)


def library_from_demonstrations(demos: Sequence[Demonstration], *,
                                formulation: Formulation = Formulation.MUELLING,
                                config: DmpConfig | None = None) -> list[LibraryEntry]:
    """The movement library: one hitting primitive per demonstration, named by its source and index,
    with the demonstration's augmented state."""
    entries = []
    for i, d in enumerate(demos):
        try:
            p = hitting_primitive(d, formulation=formulation, config=config)
        except DmpError as e:
            raise DmpError(f"demonstration {i} ({d.source or 'unnamed'}): {e}") from e
        entries.append(LibraryEntry(p, name=f"{d.source or 'demo'} {i}",
                                    augmented_state=d.augmented_state))
    return entries


def save_demonstrations(path: str | Path, demos: Sequence[Demonstration]) -> Path:
    """Writes `demos` (format above; written whole, then renamed into place). Returns the path."""
    path = Path(path)
    demos = list(demos)
    if not demos:
        raise DataFormatError(f"{path}: a demonstrations file needs at least one demonstration")
    arrays: dict[str, np.ndarray] = {
        "format": np.array(FORMAT_NAME), "version": np.array(FORMAT_VERSION, dtype=np.int64),
        "count": np.array(len(demos), dtype=np.int64)}
    for i, d in enumerate(demos):
        if not isinstance(d, Demonstration):
            raise DataFormatError(f"{path}: entry {i} is a {type(d).__name__}, not a Demonstration")
        pre = f"d{i}."
        arrays[pre + "source"] = np.array(d.source)
        arrays[pre + "t"] = np.asarray(d.t, dtype=np.float64)
        arrays[pre + "q"] = np.asarray(d.q, dtype=np.float64)
        arrays[pre + "qd"] = np.asarray(d.qd, dtype=np.float64)
        arrays[pre + "t_contact"] = np.array(d.t_contact, dtype=np.float64)
        arrays[pre + "augmented_state"] = np.asarray(d.augmented_state, dtype=np.float64)
        arrays[pre + "segment_bounds"] = np.array([[s.start, s.end] for s in d.segments],
                                                  dtype=np.int64).reshape(-1, 2)
        arrays[pre + "segment_labels"] = np.array([s.label for s in d.segments], dtype=str)
        arrays[pre + "segment_reasons"] = np.array([[s.begins, s.ends] for s in d.segments],
                                                   dtype=str).reshape(-1, 2)
        arrays[pre + "reward"] = np.array(d.reward, dtype=np.float64)
    write_npz(path, arrays)
    return path


def load_demonstrations(path: str | Path) -> list[Demonstration]:
    """Reads a demonstrations file; DataFormatError naming the file and the problem."""
    path = Path(path)
    if not path.is_file():
        raise DataFormatError(f"{path}: no such demonstrations file")
    reader = _DemoReader(path, _read_arrays(path, FORMAT_NAME))
    fmt = reader.text("format")
    if fmt != FORMAT_NAME:
        raise DataFormatError(f"{path}: format is {fmt!r}, expected {FORMAT_NAME!r}")
    version = reader.integer("version")
    if version != FORMAT_VERSION:
        raise DataFormatError(f"{path}: {FORMAT_NAME} version {version} is not supported "
                              f"(this reader knows version {FORMAT_VERSION})")
    count = reader.integer("count")
    if count < 1:
        raise DataFormatError(f"{path}: count is {count}, expected at least 1")
    return [reader.demonstration(i) for i in range(count)]


def load_movement_library(path: str | Path, *, formulation: Formulation = Formulation.MUELLING,
                          config: DmpConfig | None = None) -> list[LibraryEntry]:
    """A movement library from a primitive library file (library.py) or a demonstrations file (the
    hitting primitives learned on loading); DataFormatError for anything else."""
    path = Path(path)
    if not path.is_file():
        raise DataFormatError(f"{path}: no such movement library or demonstrations file")
    fmt = _Reader(path, _read_arrays(path, f"{LIBRARY_FORMAT} or {FORMAT_NAME}")).text("format")
    if fmt == LIBRARY_FORMAT:
        return load_library(path)
    if fmt == FORMAT_NAME:
        try:
            return library_from_demonstrations(load_demonstrations(path), formulation=formulation,
                                               config=config)
        except DmpError as e:
            raise DataFormatError(f"{path}: {e}") from e
    raise DataFormatError(f"{path}: format is {fmt!r}, expected {LIBRARY_FORMAT!r} or "
                          f"{FORMAT_NAME!r}")


class _DemoReader(_Reader):
    def strings(self, key: str, shape: tuple) -> np.ndarray:
        a = self.get(key)
        if a.dtype.kind != "U" or a.shape != shape:
            raise DataFormatError(f"{self.path}: {key!r} must be strings with shape {shape}, got "
                                  f"dtype {a.dtype} shape {a.shape}")
        return a

    def scalar(self, key: str) -> float:
        a = self.get(key)
        if a.dtype.kind != "f" or a.shape != ():
            raise DataFormatError(f"{self.path}: {key!r} must be a float, got dtype {a.dtype} "
                                  f"shape {a.shape}")
        return float(a)

    def demonstration(self, i: int) -> Demonstration:
        pre = f"d{i}."
        t = self.get(pre + "t")
        if t.ndim != 1:
            raise DataFormatError(f"{self.path}: {pre}t must have shape (K,), got {t.shape}")
        t = self.floats(pre + "t", t.shape)
        q = self.get(pre + "q")
        if q.ndim != 2 or q.shape[0] != t.shape[0]:
            raise DataFormatError(f"{self.path}: {pre}q must have shape ({t.shape[0]}, D), got "
                                  f"{q.shape}")
        q = self.floats(pre + "q", q.shape)
        qd = self.floats(pre + "qd", q.shape)
        s = self.get(pre + "augmented_state")
        s = self.floats(pre + "augmented_state", (s.shape[0] if s.ndim == 1 else -1,))
        bounds = self.get(pre + "segment_bounds")
        if bounds.dtype.kind not in "iu" or bounds.ndim != 2 or bounds.shape[1] != 2:
            raise DataFormatError(f"{self.path}: {pre}segment_bounds must be integers (P, 2), got "
                                  f"dtype {bounds.dtype} shape {bounds.shape}")
        P = bounds.shape[0]
        labels = self.strings(pre + "segment_labels", (P,))
        reasons = self.strings(pre + "segment_reasons", (P, 2))
        K = t.shape[0]
        if P and (np.any(bounds < 0) or np.any(bounds >= K) or np.any(bounds[:, 1] <= bounds[:, 0])):
            raise DataFormatError(f"{self.path}: {pre}segment_bounds must be sample pairs "
                                  f"first < last inside 0..{K - 1}, got {bounds.tolist()}")
        t_contact = self.scalar(pre + "t_contact")
        reward = self.scalar(pre + "reward")
        if not np.all(np.diff(t) > 0.0):
            raise DataFormatError(f"{self.path}: {pre}t must increase strictly")
        segments = tuple(Segment(int(a), int(b), str(lab), str(r[0]), str(r[1]))
                         for (a, b), lab, r in zip(bounds, labels, reasons))
        return Demonstration(t=t, q=q, qd=qd, t_contact=t_contact, augmented_state=s,
                             segments=segments, source=self.text(pre + "source"), reward=reward)
