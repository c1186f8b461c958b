"""A learned primitive (`DmpPrimitive`: formulation, constants, weights (D, N), the demonstration's
boundary values), `stack_primitives` for running a mixture on one canonical system, and the input
checks the DMP modules share.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from tabletennis.errors import DmpError
from tabletennis.primitives.canonical import basis_centers, basis_widths
from tabletennis.primitives.config import DmpConfig, Formulation


# Input checks -------------------------------------------------------------------------------------

def as_vector(name: str, value, n: int | None = None) -> np.ndarray:
    """`value` as a finite float vector (n,) (a copy); raises DmpError naming `name` otherwise."""
    a = np.array(value, dtype=float, copy=True)
    if a.ndim != 1 or (n is not None and a.shape[0] != n):
        want = f"({n},)" if n is not None else "(D,)"
        raise DmpError(f"{name} must have shape {want}, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise DmpError(f"{name} must be finite, got {a}")
    return a


def as_duration(name: str, value) -> float:
    """`value` as a positive finite float (s); raises DmpError naming `name` otherwise."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise DmpError(f"{name} must be a number of seconds, got {value!r}") from None
    if not (math.isfinite(v) and v > 0.0):
        raise DmpError(f"{name} must be a positive finite number of seconds, got {value!r}")
    return v


# The learned primitive ----------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class DmpPrimitive:
    """A learned primitive: its formulation, constants, weights and the demonstration's boundary values.

    weights: (D, N); start_position / start_velocity / start_acceleration: the demonstration's values at
    t = 0, (D,); goal_position / goal_velocity: at T_f (the g_f, g-dot_f it was learned with), (D,);
    duration: the demonstration's T_f, s.
    """

    formulation: Formulation
    config: DmpConfig
    weights: np.ndarray
    start_position: np.ndarray
    start_velocity: np.ndarray
    start_acceleration: np.ndarray
    goal_position: np.ndarray
    goal_velocity: np.ndarray
    duration: float

    def __post_init__(self) -> None:
        if not isinstance(self.formulation, Formulation):
            raise DmpError(f"formulation must be a Formulation, got {self.formulation!r}")
        if not isinstance(self.config, DmpConfig):
            raise DmpError(f"config must be a DmpConfig, got {self.config!r}")
        w = np.array(self.weights, dtype=float)
        if w.ndim != 2 or w.shape[1] != self.config.n_basis:
            raise DmpError(f"weights must have shape (D, {self.config.n_basis}), got {w.shape}")
        if not np.all(np.isfinite(w)):
            raise DmpError("weights must be finite")
        w.setflags(write=False)
        object.__setattr__(self, "weights", w)
        for name in ("start_position", "start_velocity", "start_acceleration", "goal_position",
                     "goal_velocity"):
            v = as_vector(name, getattr(self, name), w.shape[0])
            v.setflags(write=False)
            object.__setattr__(self, name, v)
        object.__setattr__(self, "duration", as_duration("duration", self.duration))

    @property
    def n_dofs(self) -> int:
        return self.weights.shape[0]

    @property
    def amplitude(self) -> np.ndarray:
        """The demonstration's amplitude a = g_f - y_0 (D,), rad."""
        return self.goal_position - self.start_position

    @functools.cached_property
    def centers(self) -> np.ndarray:
        return basis_centers(self.config.n_basis, self.config.alpha_z)

    @functools.cached_property
    def widths(self) -> np.ndarray:
        return basis_widths(self.centers, self.config.basis_overlap)

    def replace(self, **changes) -> "DmpPrimitive":
        return dataclasses.replace(self, **changes)


def stack_primitives(primitives: Sequence[DmpPrimitive]) -> DmpPrimitive:
    """L primitives of D joints as one primitive of L*D joints (primitive-major), sharing one canonical
    system: how a mixture of primitives is run. They must share formulation and config; the stacked
    duration is the mean of theirs (one canonical system has one tau)."""
    primitives = list(primitives)
    if not primitives:
        raise DmpError("stack_primitives needs at least one primitive")
    first = primitives[0]
    for i, p in enumerate(primitives):
        if p.formulation is not first.formulation or p.config != first.config:
            raise DmpError(f"primitive {i} has formulation {p.formulation.value} / config {p.config}, "
                           f"primitive 0 has {first.formulation.value} / {first.config}")
        if p.n_dofs != first.n_dofs:
            raise DmpError(f"primitive {i} has {p.n_dofs} joints, primitive 0 has {first.n_dofs}")
    if len(primitives) == 1:
        return first
    cat = lambda name: np.concatenate([getattr(p, name) for p in primitives])  # noqa: E731
    return DmpPrimitive(
        formulation=first.formulation, config=first.config,
        weights=np.concatenate([p.weights for p in primitives], axis=0),
        start_position=cat("start_position"), start_velocity=cat("start_velocity"),
        start_acceleration=cat("start_acceleration"), goal_position=cat("goal_position"),
        goal_velocity=cat("goal_velocity"), duration=float(np.mean([p.duration for p in primitives])))
