"""VisionSystem: the 60 Hz stereo cameras as a LeafSystem that samples the true ball state.

Every `VisionConfig.period` seconds (a periodic discrete update) the system captures the ball's
position from its `ball_state` input (the world's true [p_WBall, v_WBall, w_WBall]), corrupts it by
the noise model, and queues it; it delivers the capture `latency_frames` frames later and holds it
until the next frame. Noise model (`measure`, pure): no measurement outside the view box; else a
dropout with `dropout_probability`, else an outlier (a wrong blob `outlier_distance` away in a random
direction) with `outlier_probability`, else the true position plus Gaussian noise `noise_std` per
world axis (largest along y, the cameras' depth axis). Frame k's random draws come from
numpy.random.Generator(PCG64(SeedSequence([seed, k]))), so no random state is kept outside the
Context and the same seed gives the same frames.

Capture time. A discrete plant's state output between two steps t_j < t < t_j+1 already holds the
state of t_j+1 (Drake updates it at t_j), and the world's ball readout follows it. With `source_step`
h > 0 (the world's event-mode plant step; `add_vision_system` sets it) the capture is stamped with
the time its data shows, ceil(t / h) h, not the frame time t; h = 0 (continuous plant, fixed input
ports) stamps t. The frame offset must keep frames off the step grid, where the plant's update and
the frame's would race (the constructor checks).

Input ports:
    ball_state          (9)  [p_WBall, v_WBall, w_WBall], world frame, SI (only p_WBall is used)
Output ports (hold the delivered frame):
    p_WBall_measured    (3)  measured ball position [m]; NaN when measurement_valid is 0
    t_measured          (1)  capture time [s] of the delivered frame (valid or not); NaN before the
                             first delivery
    measurement_valid   (1)  1.0 if the frame holds a measurement, else 0.0
    measurement_kind    (1)  the MeasurementKind of the delivered frame (for tests and logs; a real
                             camera cannot tell an outlier, the filter never reads this)
"""

from __future__ import annotations

import enum
import math

import numpy as np
from pydrake.systems.framework import BasicVector, Context, DiscreteValues, LeafSystem

from tabletennis.config import from_dict
from tabletennis.errors import ConfigError
from tabletennis.perception.config import VisionConfig

#: Entries of one queued frame: p (3), t, valid, kind.
_FRAME = 6


class MeasurementKind(enum.IntEnum):
    """What a frame delivered."""

    GOOD = 0
    OUTLIER = 1
    DROPOUT = 2
    OUT_OF_VIEW = 3
    NONE = 4        # nothing delivered yet


def frame_rng(seed: int, frame: int) -> np.random.Generator:
    """The random stream of camera frame `frame` (>= 0)."""
    return np.random.default_rng(np.random.SeedSequence([seed, frame]))


def in_view(p_W: np.ndarray, config: VisionConfig) -> bool:
    """Whether the cameras see a ball centred at p_W (inside the view box)."""
    return all(lo <= float(c) <= hi for c, lo, hi in zip(p_W, config.view_min, config.view_max))


def measure(p_W: np.ndarray, rng: np.random.Generator,
            config: VisionConfig) -> tuple[np.ndarray, MeasurementKind]:
    """One frame's measurement of a ball at p_W: (z (3,) or NaNs, kind). Pure given rng.

    The draws are made in a fixed order (dropout, outlier, noise) whatever the outcome, so that two
    configs differing only in a probability see the same noise.
    """
    u_drop, u_out = rng.random(2)
    noise = rng.standard_normal(3) * np.asarray(config.noise_std)
    direction = rng.standard_normal(3)
    distance = rng.uniform(*config.outlier_distance)
    if not in_view(p_W, config):
        return np.full(3, np.nan), MeasurementKind.OUT_OF_VIEW
    if u_drop < config.dropout_probability:
        return np.full(3, np.nan), MeasurementKind.DROPOUT
    if u_out < config.outlier_probability:
        n = float(np.linalg.norm(direction))
        direction = direction / n if n > 1e-12 else np.array([1.0, 0.0, 0.0])
        return p_W + distance * direction, MeasurementKind.OUTLIER
    return p_W + noise, MeasurementKind.GOOD


def capture_time(t: float, source_step: float) -> float:
    """The time the ball state read at frame time t shows (module docstring)."""
    if source_step <= 0.0:
        return t
    return math.ceil(t / source_step) * source_step


def check_off_grid(config: VisionConfig, source_step: float, margin: float = 1e-5) -> None:
    """Raises ConfigError if some camera frame falls within `margin` of the source's step grid."""
    if source_step <= 0.0:
        return
    for k in range(600):
        t = config.offset + k * config.period
        r = math.fmod(t, source_step)
        if min(r, source_step - r) < margin:
            raise ConfigError(
                f"VisionConfig.offset {config.offset!r} s puts camera frame {k} (t = {t:.6f} s) on "
                f"the world's {source_step} s plant-step grid, where the frame and the plant update "
                "race; choose an offset that keeps every frame at least 10 microseconds off it "
                "(e.g. 0.25 ms for 1-2 ms steps)")


class VisionSystem(LeafSystem):
    """Noisy, late 60 Hz ball measurements (see the module docstring for ports and timing)."""

    def __init__(self, config: VisionConfig | dict | None = None, *, source_step: float = 0.0):
        super().__init__()
        self.config = config = from_dict(VisionConfig, config) if not isinstance(
            config, VisionConfig) else config
        if not (math.isfinite(source_step) and source_step >= 0.0):
            raise ConfigError(f"VisionSystem source_step must be a non-negative time step, got "
                              f"{source_step!r}")
        check_off_grid(config, source_step)
        self.source_step = float(source_step)
        n = config.latency_frames + 1     # slot 0 is delivered; slots 1..L wait
        empty = np.tile([np.nan, np.nan, np.nan, np.nan, 0.0, float(MeasurementKind.NONE)], n)
        self._state = self.DeclareDiscreteState(empty)
        # The noise seed is a parameter of the Context (default: config.seed), so that one built
        # diagram can run many seeded episodes (set_seed).
        self._seed = self.DeclareNumericParameter(BasicVector([float(config.seed)]))
        self._ball_state = self.DeclareVectorInputPort("ball_state", 9)
        self.DeclarePeriodicDiscreteUpdateEvent(period_sec=config.period,
                                                offset_sec=config.offset, update=self._update)
        # The same update on demand (CalcForcedDiscreteVariableUpdate): tests and benchmarks.
        self.DeclareForcedDiscreteUpdateEvent(self._update)
        state_only = {self.xd_ticket()}
        self.DeclareVectorOutputPort("p_WBall_measured", 3, self._calc_p,
                                     prerequisites_of_calc=state_only)
        self.DeclareVectorOutputPort("t_measured", 1, self._calc_t,
                                     prerequisites_of_calc=state_only)
        self.DeclareVectorOutputPort("measurement_valid", 1, self._calc_valid,
                                     prerequisites_of_calc=state_only)
        self.DeclareVectorOutputPort("measurement_kind", 1, self._calc_kind,
                                     prerequisites_of_calc=state_only)

    def frame_index(self, t: float) -> int:
        return int(round((t - self.config.offset) / self.config.period))

    def seed(self, context: Context) -> int:
        """The noise seed in `context` (this system's own context)."""
        return int(context.get_numeric_parameter(self._seed).GetAtIndex(0))

    def set_seed(self, context: Context, seed: int) -> None:
        """Sets the noise seed (a non-negative integer below 2^53) in this system's context."""
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not (
                0 <= seed < 2 ** 53):
            raise ConfigError(f"VisionSystem seed must be a non-negative integer below 2^53, got "
                              f"{seed!r}")
        context.get_mutable_numeric_parameter(self._seed).SetAtIndex(0, float(seed))

    def _update(self, context: Context, discrete_state: DiscreteValues) -> None:
        t = context.get_time()
        p_W = np.asarray(self._ball_state.Eval(context)[:3], dtype=float)
        z, kind = measure(p_W, frame_rng(self.seed(context), self.frame_index(t)), self.config)
        valid = 1.0 if kind in (MeasurementKind.GOOD, MeasurementKind.OUTLIER) else 0.0
        frame = np.array([*z, capture_time(t, self.source_step), valid, float(kind)])
        queue = context.get_discrete_state(self._state).get_value()
        discrete_state.get_mutable_vector(self._state).set_value(
            np.concatenate([queue[_FRAME:], frame]))

    def _delivered(self, context: Context) -> np.ndarray:
        return context.get_discrete_state(self._state).get_value()[:_FRAME]

    def _calc_p(self, context: Context, out: BasicVector) -> None:
        out.SetFromVector(self._delivered(context)[:3])

    def _calc_t(self, context: Context, out: BasicVector) -> None:
        out.SetAtIndex(0, self._delivered(context)[3])

    def _calc_valid(self, context: Context, out: BasicVector) -> None:
        out.SetAtIndex(0, self._delivered(context)[4])

    def _calc_kind(self, context: Context, out: BasicVector) -> None:
        out.SetAtIndex(0, self._delivered(context)[5])
