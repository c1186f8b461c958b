"""Typed configs of the simulated world: the impact mode switch and each mode's numerical settings."""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

import numpy as np

from tabletennis.ball.params import BallParams, ImpactConfig
from tabletennis.config import require_nonnegative, require_positive
from tabletennis.errors import ConfigError
from tabletennis.frames import SceneConfig


class ImpactMode(enum.Enum):
    """How the ball's impacts are resolved. One switch; nothing outside world/ knows which runs."""

    EVENT = "event"          # discrete plant, impacts located inside each step and applied exactly
    COMPLIANT = "compliant"  # continuous plant, Drake's point contact resolves every impact


@dataclass(frozen=True)
class ContactMaterial:
    """Drake point-contact material of one geometry (compliant mode)."""

    point_stiffness: float      # N/m
    dissipation: float          # Hunt-Crossley dissipation [s/m]
    friction: float             # static = dynamic Coulomb coefficient

    def __post_init__(self) -> None:
        require_positive("ContactMaterial", point_stiffness=self.point_stiffness)
        require_nonnegative("ContactMaterial", dissipation=self.dissipation,
                            friction=self.friction)


@dataclass(frozen=True)
class CompliantConfig:
    """Compliant-mode settings: continuous plant integrated by an error-controlled Runge-Kutta 3.

    Defaults from the continuous-mode set of docs/reference-data.md D1: stiffness 5.4e4 N/m on
    every geometry (2.7e4 combined, ~0.7 mm penetration for this ball); Hunt-Crossley dissipation
    chosen so that e = 0.92 for a 2.4 m/s drop on the table and e = 0.78 at 3 m/s on the racket;
    friction 0.1875 for the 0.73 tangential ratio at a 35-degree bounce. Hunt-Crossley restitution
    falls with impact speed: the racket holds 0.78 +- 0.03 only from about 2.4 to 3.6 m/s (0.58 at
    8 m/s), the table 0.92 +- 0.02 from about 1.8 to 2.9 m/s.
    Combination rules (Drake): k = k1 k2 / (k1 + k2), d = (k2 d1 + k1 d2) / (k1 + k2).
    """

    integration_scheme: str = "runge_kutta3"
    accuracy: float = 1e-4
    max_step: float = 1e-3      # s; larger steps let fast balls tunnel through the racket
    # Slip speed [m/s] below which friction is regularised. Drake's 1e-4 default makes a ball pushed
    # along the blade stiff enough to cut the integrator's steps to 1e-8 s.
    stiction_tolerance: float = 1e-2
    ball: ContactMaterial = field(default_factory=lambda: ContactMaterial(5.4e4, 0.0, 0.1875))
    table: ContactMaterial = field(default_factory=lambda: ContactMaterial(5.4e4, 0.1065, 0.1875))
    # 0.24 (not the prototype's 0.2795): the blade here sits on the controlled arm, which gives a
    # little; measured e = 0.779 at 3 m/s (benchmarks/contact_coefficients.py).
    racket: ContactMaterial = field(default_factory=lambda: ContactMaterial(5.4e4, 0.24, 0.1875))
    net: ContactMaterial = field(default_factory=lambda: ContactMaterial(5.4e4, 20.0, 0.3))
    floor: ContactMaterial = field(default_factory=lambda: ContactMaterial(5.4e4, 0.3, 0.3))

    def __post_init__(self) -> None:
        require_positive("CompliantConfig", accuracy=self.accuracy, max_step=self.max_step,
                         stiction_tolerance=self.stiction_tolerance)
        if self.integration_scheme not in ("runge_kutta3", "runge_kutta5", "implicit_euler",
                                           "radau3", "bogacki_shampine3"):
            raise ConfigError(
                f"CompliantConfig.integration_scheme {self.integration_scheme!r} is not an "
                "error-controlled scheme this world supports")


@dataclass(frozen=True)
class EventConfig:
    """Event-mode settings.

    time_step: the discrete plant's step (1-2 ms; the event-mode prototype ran 25-47x real time at
        2 ms, docs/reference-data.md D2).
    racket_impulse_on_arm: also apply the ball's impulse to the arm (M^-1 J^T P), and share the
        impulse with the racket's effective mass along its normal (about 0.25 kg,
        docs/reference-data.md D2).
    max_racket_acceleration: an upper bound [m/s^2] of how fast the speed of the blade's fastest
        point (centre speed + |w| (radius + ball radius)) grows; with the speed now it bounds the
        racket's reach over a skip more tightly than max_racket_speed alone. The thesis's arm reached
        234.6 m/s^2 (section 2.4.1); the engine checks the bound at every skip's end and raises if the
        racket beat it.
    max_racket_speed: an upper bound of the racket's speed [m/s] used to skip the racket check on
        steps where no hit is possible; the world verifies the bound every step it looks and raises if
        the racket moves faster.
    """

    time_step: float = 0.002
    # Drag is recomputed every drag_hold_steps plant steps and held, time-centred (world/aero.py);
    # 1 = every step. 5 (10 ms) costs about 2e-5 m over a 0.35 s flight, a third of the step time less.
    drag_hold_steps: int = 5
    racket_impulse_on_arm: bool = False
    max_racket_speed: float = 20.0
    max_racket_acceleration: float = 1000.0
    # Both are solved by SAP, which enforces joint and effort limits; "lagged" was 1.7x faster for
    # the actuated arm (24x against 14x real time, arm held by the controller, 2 ms).
    discrete_contact_approximation: str = "lagged"

    def __post_init__(self) -> None:
        require_positive("EventConfig", time_step=self.time_step,
                         max_racket_speed=self.max_racket_speed,
                         max_racket_acceleration=self.max_racket_acceleration)
        if not 1 <= self.drag_hold_steps <= 50:
            raise ConfigError(f"EventConfig.drag_hold_steps must lie in [1, 50], got "
                              f"{self.drag_hold_steps!r}")
        if self.discrete_contact_approximation not in ("lagged", "sap", "similar"):
            raise ConfigError("EventConfig.discrete_contact_approximation must be 'lagged', 'sap' or "
                              f"'similar', got {self.discrete_contact_approximation!r}")
        if self.time_step > 0.005:
            raise ConfigError(f"EventConfig.time_step {self.time_step} s is too coarse for the arm; "
                              "use at most 5 ms (1-2 ms recommended)")


@dataclass(frozen=True)
class WorldConfig:
    """Everything that defines the simulated world."""

    mode: ImpactMode = ImpactMode.EVENT
    scene: SceneConfig = field(default_factory=SceneConfig)
    ball: BallParams = field(default_factory=BallParams)
    impacts: ImpactConfig = field(default_factory=ImpactConfig)
    event: EventConfig = field(default_factory=EventConfig)
    compliant: CompliantConfig = field(default_factory=CompliantConfig)
    # Where the ball waits (gravity-compensated, at rest) before a serve: beside the opponent's end.
    park_position: tuple[float, float, float] = (1.5, -3.5, 0.0)
    # The fastest ball the world accepts [m/s]: table tennis's fastest measured smashes are about
    # 30 m/s; a launch beyond this is a bad input, not a serve.
    max_ball_speed: float = 50.0

    def __post_init__(self) -> None:
        p = self.park_position
        if not all(isinstance(c, (int, float)) and math.isfinite(c) for c in p):
            raise ConfigError(f"WorldConfig.park_position must be 3 finite numbers [m], got {p!r}")
        require_positive("WorldConfig", max_ball_speed=self.max_ball_speed)
        where = outside_scene(self.scene, self.ball.radius, np.asarray(p, dtype=float))
        if where:
            raise ConfigError(f"WorldConfig.park_position {p!r} m is {where}")


def outside_scene(scene: SceneConfig, radius: float, p: np.ndarray) -> str:
    """'' if a ball centred at p is clear of the floor, the table and the net, else where it is."""
    if p[2] < scene.floor_z + radius:
        return f"below the floor (z >= {scene.floor_z + radius:.4f} m needed)"
    half = 0.5 * scene.table_width + radius
    if (abs(p[0]) <= half and scene.y_opponent_end - radius <= p[1] <= scene.y_robot_end + radius
            and scene.table_top_z - scene.table_thickness - radius <= p[2]
            <= scene.table_top_z + radius):
        return "inside the table top"
    if (abs(p[0]) <= scene.net_half_length + radius
            and abs(p[1] - scene.y_net) <= 0.5 * scene.net_thickness + radius
            and scene.table_top_z <= p[2] <= scene.net_top_z + radius):
        return "inside the net"
    return ""
