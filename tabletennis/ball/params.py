"""The ball's physical constants and its impact coefficients: one typed config each.

Defaults are the thesis's (section 2.4.1): c_w = 0.47, rho = 1.293 kg/m^3, A = 0.0013 m^2,
m = 0.0027 kg, and the restitution / friction factors e_R = 0.78, e_Tx = e_Ty = 0.73, e_Tz = 0.92.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

from tabletennis.config import require_in_range, require_nonnegative, require_positive
from tabletennis.errors import ConfigError


@dataclass(frozen=True)
class BallParams:
    """Flight constants of the ball. SI units."""

    radius: float = 0.02          # m, ITTF 40 mm ball
    mass: float = 0.0027          # kg, ITTF / thesis 2.4.1
    drag_coefficient: float = 0.47   # c_w, thesis 2.4.1 (estimated from real trajectories)
    air_density: float = 1.293    # rho [kg/m^3], thesis 2.4.1
    area: float = 0.0013          # A [m^2], thesis 2.4.1 (pi r^2 = 0.00126)
    # Magnus lift a_M = K_M (w x v), K_M = c_L rho A r / (2 m). c_L = 0.6 is the lift coefficient of
    # Nakashima et al. (2010) for a table tennis ball; off by default: the thesis's world has no spin.
    lift_coefficient: float = 0.6
    magnus: bool = False
    gravity: float = 9.81         # m/s^2
    # Moment of inertia as a fraction of m r^2: a thin hollow shell is 2/3.
    inertia_ratio: float = 2.0 / 3.0

    def __post_init__(self) -> None:
        require_positive("BallParams", radius=self.radius, mass=self.mass, area=self.area,
                         air_density=self.air_density, gravity=self.gravity,
                         inertia_ratio=self.inertia_ratio)
        require_nonnegative("BallParams", drag_coefficient=self.drag_coefficient,
                            lift_coefficient=self.lift_coefficient)

    @property
    def drag_C(self) -> float:
        """C = c_w rho A / (2 m) of Eq. (2.1) [1/m]: a_drag = -C |v| v."""
        return self.drag_coefficient * self.air_density * self.area / (2.0 * self.mass)

    @property
    def magnus_K(self) -> float:
        """K_M [1/rad]: a_Magnus = K_M (w x v); zero when Magnus is switched off."""
        if not self.magnus:
            return 0.0
        return self.lift_coefficient * self.air_density * self.area * self.radius / (2.0 * self.mass)


class ImpactLaw(enum.Enum):
    THESIS = "thesis"              # velocity factors per direction (thesis 2.3.2), spin untouched
    RIGID_SPHERE = "rigid_sphere"  # restitution + Coulomb friction with spin coupling


@dataclass(frozen=True)
class SurfaceCoefficients:
    """Coefficients of one surface.

    normal_restitution: -v_n'/v_n. tangential_factor: v_t'/v_t under the thesis law.
    friction: Coulomb coefficient under the rigid-sphere law.
    """

    normal_restitution: float
    tangential_factor: float
    friction: float

    def __post_init__(self) -> None:
        require_in_range("SurfaceCoefficients", "normal_restitution", self.normal_restitution, 0, 1)
        require_in_range("SurfaceCoefficients", "tangential_factor", self.tangential_factor, 0, 1)
        require_nonnegative("SurfaceCoefficients", friction=self.friction)


@dataclass(frozen=True)
class ImpactConfig:
    """Impact laws and coefficients for every surface the ball meets."""

    law: ImpactLaw = ImpactLaw.THESIS
    # Table: e_Tz = 0.92, e_Tx = e_Ty = 0.73 (thesis 2.4.1). The friction 0.1875 is the value that gave
    # a 0.73 tangential ratio at a typical oblique bounce in Drake's compliant contact
    # (docs/reference-data.md D1).
    table: SurfaceCoefficients = field(
        default_factory=lambda: SurfaceCoefficients(0.92, 0.73, 0.1875))
    # Racket: e_R = 0.78 (thesis 2.4.1); the thesis keeps the tangential relative velocity (factor 1).
    racket: SurfaceCoefficients = field(
        default_factory=lambda: SurfaceCoefficients(0.78, 1.0, 0.1875))
    # Net: a cloth that absorbs nearly everything; 0.05 as in the MPI lab code
    # (docs/reference-data.md W5.3).
    net: SurfaceCoefficients = field(
        default_factory=lambda: SurfaceCoefficients(0.05, 0.5, 0.3))
    # Floor: our choice; the ball is out of play once it touches the floor.
    floor: SurfaceCoefficients = field(
        default_factory=lambda: SurfaceCoefficients(0.8, 0.8, 0.3))

    def for_surface(self, name: str) -> SurfaceCoefficients:
        try:
            return getattr(self, name)
        except AttributeError:
            raise ConfigError(
                f"no impact coefficients for surface {name!r}; known: table, racket, net, floor"
            ) from None
