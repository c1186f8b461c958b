"""Typed configs of the perception chain: camera, filter, predictor, and their common timing.

One frozen dataclass per concern, loadable with `tabletennis.config.from_dict` / `load_yaml`. Units: SI
(metres, seconds). The thesis gives the camera rate (60 Hz, section 2.3.1) and the filter's model
(Eq. 2.1 with the table bounce, section 2.3.2), but no noise figures; the defaults below say where each
number comes from.

Timing. The three systems run periodic discrete updates at the camera rate, each a little after the
one it reads, so that a frame travels camera -> filter -> predictor within the same period instead
of one period per block (simultaneous Drake updates all see the pre-update values):

    camera frame k at   offset_v + k T           (T = 1/60 s)
    filter              offset_v + k T + estimator.delay
    predictor           offset_v + k T + estimator.delay + predictor.delay

The camera's default offset (0.25 ms) keeps its frames off the world's 1 ms and 2 ms plant-step grid
(see vision.py for why that matters); the two delays stand for each block's processing time.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

from tabletennis.config import require_in_range, require_nonnegative, require_positive
from tabletennis.errors import ConfigError

CAMERA_PERIOD = 1.0 / 60.0   # s; the thesis's stereo system runs at 60 Hz (section 2.3.1)


@dataclass(frozen=True)
class VisionConfig:
    """The 60 Hz stereo vision system as a noisy, late, sometimes blind sensor of the ball's centre.

    period: frame period [s], 1/60 (thesis 2.3.1).
    offset: time of frame 0 [s] (0.25 ms; off the world's plant-step grid, see vision.py).
    noise_std: Gaussian noise of the measured position per world axis (x, y, z) [m]. The thesis's
        cameras look along the table (its Fig. 2.3: two stereo pairs behind and above the robot and
        beside the table), so their depth axis is world y: 6 mm there, 3 mm across (x, z). Our
        choice, a few millimetres as for a 640x480 blob detector at 2-3 m; the thesis gives none.
    latency_frames: frames between capture and delivery (1: the thesis's GPU blob detection delivers
        a frame's position while the next frame is exposed).
    dropout_probability: chance a frame in view yields no measurement (0.05; blob lost).
    outlier_probability: chance a delivered measurement is a wrong blob (0.01).
    outlier_distance: (min, max) [m] distance of such a wrong blob from the ball, uniform, in a
        uniformly random direction (5-50 cm: a reflection, a hand, the launcher's mouth).
    view_min, view_max: corners of the box [m, world frame] the cameras see the ball in: the table
        and its surroundings from behind the launcher (y = -3.6) to just behind the robot (y = 0.6),
        from 5 cm under the playing surface (-0.95) to 2.4 m above it (lobs). No measurement
        outside; the parked ball (x = 1.5) and a ball on the floor are out of view.
    seed: seeds every random draw; frame k's draws come from Generator(seed, k), so the same seed
        gives the same measurements, however the simulation is advanced.
    """

    period: float = CAMERA_PERIOD
    offset: float = 2.5e-4
    noise_std: tuple[float, float, float] = (0.003, 0.006, 0.003)
    latency_frames: int = 1
    dropout_probability: float = 0.05
    outlier_probability: float = 0.01
    outlier_distance: tuple[float, float] = (0.05, 0.5)
    view_min: tuple[float, float, float] = (-1.4, -3.6, -0.95)
    view_max: tuple[float, float, float] = (1.4, 0.6, 1.5)
    seed: int = 0

    def __post_init__(self) -> None:
        owner = "VisionConfig"
        require_positive(owner, period=self.period)
        require_nonnegative(owner, offset=self.offset)
        for k, s in enumerate(self.noise_std):
            require_nonnegative(owner, **{f"noise_std[{k}]": s})
        if not (isinstance(self.latency_frames, int) and 0 <= self.latency_frames <= 10):
            raise ConfigError(f"{owner}.latency_frames must be an integer in [0, 10], got "
                              f"{self.latency_frames!r}")
        require_in_range(owner, "dropout_probability", self.dropout_probability, 0.0, 1.0)
        require_in_range(owner, "outlier_probability", self.outlier_probability, 0.0, 1.0)
        lo, hi = self.outlier_distance
        require_nonnegative(owner, **{"outlier_distance[0]": lo})
        if not (math.isfinite(hi) and hi >= lo):
            raise ConfigError(f"{owner}.outlier_distance must be (min, max) with 0 <= min <= max, "
                              f"got {self.outlier_distance!r}")
        for k, (a, b) in enumerate(zip(self.view_min, self.view_max)):
            if not (math.isfinite(a) and math.isfinite(b) and a < b):
                raise ConfigError(f"{owner}: view_min[{k}] = {a!r} must be finite and below "
                                  f"view_max[{k}] = {b!r}")
        if not isinstance(self.seed, int) or self.seed < 0:
            raise ConfigError(f"{owner}.seed must be a non-negative integer, got {self.seed!r}")


@dataclass(frozen=True)
class EstimatorConfig:
    """The ball's extended Kalman filter (thesis 2.3.1-2.3.2): state [p_WBall, v_WBall].

    period: filter rate [s], the camera's (1/60).
    delay: the filter runs this long after each camera frame [s] (0.25 ms of processing).
    measurement_std: the camera noise the filter assumes per world axis [m] (VisionConfig's).
    max_step: largest step [s] of the thesis's symplectic Euler (Eq. 2.1) inside one prediction; a
        frame is split into equal steps no longer than this (2 ms: the first-order scheme's position
        drift a h T / 2 is then 0.16 mm per frame, well under the camera noise; the estimated
        velocity runs a h / 2 = 0.01 m/s ahead, the scheme's half-step stagger).
    acceleration_psd: spectral density q [m^2/s^3] of the white acceleration noise in the process
        model, Q = q [[T^3/3, T^2/2], [T^2/2, T]] per axis (0.01, tuned on seeded spin-free serves in
        the world: the hit point predicted 300 ms ahead was 1-12 mm off at q = 0.01, 5-24 mm at
        q = 0.1; larger q follows unmodelled Magnus accelerations faster but lets more camera noise
        through).
    bounce_velocity_std: extra velocity uncertainty [m/s] per axis added when the prediction applies
        a table bounce (0.03: the factors vary a little from bounce to bounce; 300 ms before the
        hitting plane most balls have just bounced, and 0.1 there doubled the hit-time error of
        seeded spin-free serves, 16 ms worst against 6 ms. A spinning ball whose bounce departs
        from the law by more is gated out and restarts the track, reinit_rejections frames later).
    gate_probability: Mahalanobis gate on the innovation; a measurement outside the chi-square
        quantile (3 degrees of freedom) of this probability is an outlier (0.999 -> d^2 < 16.3).
    init_tolerance: a new track starts from three consecutive measurements when the third lies this
        close [m] to the straight-line extrapolation of the first two (0.05; gravity over two frames
        moves the ball 5 mm off that line).
    max_speed: measurements implying a faster ball [m/s] cannot start a track (25).
    max_coast: the track is dropped when no measurement was accepted for this long [s] (0.1, six
        frames: the ball left the view, or is hidden).
    reinit_rejections: this many consecutive gated-out measurements that agree with each other are a
        new ball (a jump), and restart the track from them (3).
    init_velocity_std: velocity uncertainty [m/s] added to the finite-difference velocity at a new
        track (0.3: drag and gravity over the two frames it spans, and a bounce among them).
    """

    period: float = CAMERA_PERIOD
    delay: float = 2.5e-4
    measurement_std: tuple[float, float, float] = (0.003, 0.006, 0.003)
    max_step: float = 2e-3
    acceleration_psd: float = 0.01
    bounce_velocity_std: float = 0.03
    gate_probability: float = 0.999
    init_tolerance: float = 0.05
    max_speed: float = 25.0
    max_coast: float = 0.1
    reinit_rejections: int = 3
    init_velocity_std: float = 0.3

    def __post_init__(self) -> None:
        owner = "EstimatorConfig"
        require_positive(owner, period=self.period, max_step=self.max_step,
                         init_tolerance=self.init_tolerance, max_speed=self.max_speed,
                         max_coast=self.max_coast)
        require_nonnegative(owner, delay=self.delay, acceleration_psd=self.acceleration_psd,
                            bounce_velocity_std=self.bounce_velocity_std,
                            init_velocity_std=self.init_velocity_std)
        for k, s in enumerate(self.measurement_std):
            require_positive(owner, **{f"measurement_std[{k}]": s})
        if not (0.0 < self.gate_probability < 1.0):
            raise ConfigError(f"{owner}.gate_probability must lie in (0, 1), got "
                              f"{self.gate_probability!r}")
        if not (isinstance(self.reinit_rejections, int) and self.reinit_rejections >= 3):
            raise ConfigError(f"{owner}.reinit_rejections must be an integer >= 3 (a new track "
                              f"needs three measurements), got {self.reinit_rejections!r}")


@dataclass(frozen=True)
class PredictorConfig:
    """The hitting-plane predictor: rolls the spin-free reference model forward from the estimate.

    period, delay: as for the filter; the predictor runs `delay` after it (0.25 ms).
    max_step: the rollout's RK4 step [s] (0.05: a serve's flight to the plane costs 10-20 steps;
        the bounce and the crossing are located inside a step, and the rollout stays within a few
        micrometres of the reference model at 1 ms, see predictor.PredictionModel and the tests).
    horizon: longest rollout [s] (2.0; a serve takes about 1 s from the launcher to the robot).
    min_approach_speed: a ball moving towards the robot (+y) slower than this [m/s] is "not
        approaching" (0.1).
    """

    period: float = CAMERA_PERIOD
    delay: float = 2.5e-4
    max_step: float = 0.05
    horizon: float = 2.0
    min_approach_speed: float = 0.1

    def __post_init__(self) -> None:
        require_positive("PredictorConfig", period=self.period, max_step=self.max_step,
                         horizon=self.horizon)
        require_nonnegative("PredictorConfig", delay=self.delay,
                            min_approach_speed=self.min_approach_speed)


class PerceptionSource(enum.Enum):
    """What the predictor rolls forward: the filter's estimate of the camera's noisy frames, or the
    world's true ball state at the same frames (the thesis's "true ball state", section 2.4.1)."""

    NOISY = "noisy"
    TRUE = "true"


@dataclass(frozen=True)
class PerceptionConfig:
    """The whole chain: camera, filter, predictor (their timing must nest inside one period), or, with
    source TRUE, the true state at the camera's frames and the predictor."""

    vision: VisionConfig = field(default_factory=VisionConfig)
    estimator: EstimatorConfig = field(default_factory=EstimatorConfig)
    predictor: PredictorConfig = field(default_factory=PredictorConfig)
    source: PerceptionSource = PerceptionSource.NOISY

    def __post_init__(self) -> None:
        T = self.vision.period
        if not (math.isclose(self.estimator.period, T) and math.isclose(self.predictor.period, T)):
            raise ConfigError(f"PerceptionConfig: estimator.period {self.estimator.period!r} and "
                              f"predictor.period {self.predictor.period!r} must equal the camera's "
                              f"vision.period {T!r}")
        if not (self.estimator.delay > 0 and self.predictor.delay > 0
                and self.estimator.delay + self.predictor.delay < T):
            raise ConfigError(
                "PerceptionConfig: estimator.delay and predictor.delay must be positive and sum to "
                f"less than one camera period ({T!r} s), got {self.estimator.delay!r} and "
                f"{self.predictor.delay!r}")
