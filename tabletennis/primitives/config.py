"""The DMP's constants and choices: which transformed system, which regression, how eta reads the
amplitudes, and the numbers of `DmpConfig` (thesis Section 3.2.3 gives the equations, not the values;
each field says where its default comes from).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

from tabletennis.config import require_in_range, require_integer, require_positive
from tabletennis.errors import ConfigError


class Formulation(enum.Enum):
    """Which transformed system a primitive uses (the three of primitives/formulations.py)."""

    IJSPEERT = "ijspeert"
    KOBER = "kober"
    MUELLING = "muelling"


class Regression(enum.Enum):
    """How imitation learning fits the weights."""

    LWR = "lwr"                      # locally weighted regression per basis, Eq. 3.12 / Algorithm 4
    LEAST_SQUARES = "least_squares"  # one global least-squares fit of Eq. 3.7 (for comparison)


class AmplitudeScaling(enum.Enum):
    """How MUELLING's eta reads the amplitudes (see primitives/formulations.py)."""

    DEMO_DIRECTION = "demo_direction"
    LITERAL = "literal"


@dataclass(frozen=True)
class DmpConfig:
    """The DMP's constants. Loadable with tabletennis.config.from_dict / load_yaml."""

    # Canonical system decay (Eq. 3.5), dimensionless: z(T_f) = exp(-alpha_z) ~ 0.05. The thesis gives no
    # value; 3 is the usual choice that lets z (and with it f) nearly vanish at the end (Ijspeert 2002).
    alpha_z: float = 3.0
    # Spring-damper gains of the transformed systems, dimensionless. beta_y = alpha_y / 4 makes them
    # critically damped, as the thesis requires ("chosen such that the system is critically damped");
    # 25 / 6.25 are Ijspeert et al.'s (2013) and Kober et al.'s (2010) values.
    alpha_y: float = 25.0
    beta_y: float = 6.25
    # Number of Gaussian basis functions per joint (Eq. 3.7); centres equally spaced in time over
    # [0, T_f]. The thesis gives no number. LWR's fitting error falls roughly as 1 / N^2; with 50 (and
    # the overlap below) the synthetic 0.5 s strokes of demos.py are reproduced to ~0.1 mrad RMSE and
    # ~5 mrad/s at T_f (benchmarks/dmp_accuracy.py prints the figures).
    n_basis: int = 50
    # Width rule: each basis function falls to this value at its neighbour's centre,
    # rho_n = ln(1 / basis_overlap) / (mu_{n+1} - mu_n)^2 (the last one copies its neighbour's width).
    # LWR fits each basis alone, so narrower bases (smaller overlap) fit better: 0.3 halves the error
    # at T_f of 0.5 without visible ripple in the acceleration.
    basis_overlap: float = 0.3
    # Integration step of rollouts and the DmpSource's update period, s: 1 ms (1 kHz), within the
    # 500 Hz - 1 kHz update rate wanted for the arm's joint reference.
    time_step: float = 0.001
    regression: Regression = Regression.LWR
    amplitude_scaling: AmplitudeScaling = AmplitudeScaling.DEMO_DIRECTION

    def __post_init__(self) -> None:
        require_positive("DmpConfig", alpha_z=self.alpha_z, alpha_y=self.alpha_y, beta_y=self.beta_y,
                         time_step=self.time_step)
        require_integer("DmpConfig", "n_basis", self.n_basis, 2)
        require_in_range("DmpConfig", "basis_overlap", self.basis_overlap, 0.0, 1.0)
        if not 0.0 < self.basis_overlap < 1.0:
            raise ConfigError(
                f"DmpConfig.basis_overlap must lie strictly inside (0, 1), got {self.basis_overlap!r}")
        if self.time_step > 0.1:
            raise ConfigError(f"DmpConfig.time_step must be at most 0.1 s, got {self.time_step!r}")
        if not isinstance(self.regression, Regression):
            raise ConfigError(f"DmpConfig.regression must be a Regression, got {self.regression!r}")
        if not isinstance(self.amplitude_scaling, AmplitudeScaling):
            raise ConfigError(
                f"DmpConfig.amplitude_scaling must be an AmplitudeScaling, "
                f"got {self.amplitude_scaling!r}")
