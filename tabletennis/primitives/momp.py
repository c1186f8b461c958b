"""The Mixture of Motor Primitives' movement (thesis Section 3.2.1, Eq. 3.1, Algorithm 3), pure numpy:
a `MovementLibrary` of L hitting primitives with their augmented states, and the motion a mixture of
them makes towards one hitting state.

Eq. 3.1 averages the L primitives' outputs with the gating's responsibilities c_i (gating.py). Every
primitive of the mixture runs on the one canonical system from the same start towards the same goal
(the meta-parameters delta: the joints' position and velocity at the hit, and the time to it), so

    y(t) = sum_i c_i y_i(t),   each y_i the Eq. 3.8 system of primitive i from (y_0, 0, 0) at t = 0
                               to (g_f, g-dot_f) at t = T,

which is what `DmpSource` plays for the library with `mixture_weights` = c, stacked or combined
(`combine_primitives`: the one primitive that moves as the weighted average does; primitives with
c_i = 0 add nothing).

Where the mixture starts, and how long it takes, come from the primitives too:

  * duration T = sum_i c_i T_i, the demonstrations' hitting durations mixed (the learned player
    shortens it when its stroke would leave the arm's limits: planning/momp.py, StrokeDuration);
  * start: the demonstrations' start postures mixed, y_0 = sum_i c_i y_0i (a teacher's strokes, and
    the analytical players' from their waiting posture, start where the arm waits); or relative to
    the hit, y_0 = g_f - sum_i c_i a_i, a_i = g_i - y_0i the demonstration's amplitude, where each
    primitive meets its own amplitude (its eta of Eq. 3.8 is 1 when c_i = 1) and so reproduces its
    demonstration's shape moved to the new hitting posture (MompConfig.start).

Shapes: L primitives, D joints; rad, rad/s, s.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from tabletennis.errors import DmpError
from tabletennis.primitives.config import AmplitudeScaling, Formulation
from tabletennis.primitives.formulations import amplitude_scaling
from tabletennis.primitives.gating import library_spread
from tabletennis.primitives.integration import Rollout, initial_state, rollout
from tabletennis.primitives.library import LibraryEntry
from tabletennis.primitives.primitive import DmpPrimitive, as_vector, stack_primitives


def combine_primitives(primitives, c, start_position, goal_position) -> DmpPrimitive:
    """The one primitive (D joints) whose motion from start_position to goal_position (D,) is the
    c-weighted average of the L primitives' motions from the same start to the same goal (Eq. 3.1),
    with c (L,) fixed.

    All L transformed systems share the phase, the moving target (it depends only on the shared
    start, goal and duration) and the spring-damper, and are linear in (y, y-dot); so the average
    y = sum_i c_i y_i obeys the same system with the forcing sum_i c_i eta_i f_i(z), and f_i is linear
    in its weights: the combined primitive has weights sum_i c_i eta_i w_i and an eta of 1. For the
    MUELLING form eta_i depends on the goal (Eq. 3.8), so a new goal needs a new combination; the
    combined primitive's own amplitude is the span goal - start, which makes its eta 1 exactly (both
    AmplitudeScaling rules; the LITERAL rule's pole at a span of -1 rad is refused). For KOBER and
    IJSPEERT eta = g_f - y_0 is the same for all, and the weights are simply averaged."""
    primitives = list(primitives)
    stack_primitives(primitives)   # same formulation, config and joints, or DmpError
    first = primitives[0]
    D = first.n_dofs
    c = np.asarray(c, dtype=float)
    if c.shape != (len(primitives),) or not np.all(np.isfinite(c)) or np.any(c < 0) or c.sum() <= 0:
        raise DmpError(f"mixture weights must be {len(primitives)} finite non-negative numbers, not "
                       f"all zero, got {c!r}")
    c = c / c.sum()
    y0 = as_vector("start_position", start_position, D)
    g = as_vector("goal_position", goal_position, D)
    W = np.stack([p.weights for p in primitives])                      # (L, D, N)
    if first.formulation is Formulation.MUELLING:
        if (first.config.amplitude_scaling is AmplitudeScaling.LITERAL
                and np.any(np.abs(g - y0 + 1.0) < 1e-9)):
            raise DmpError("a combined primitive cannot represent a span of -1 rad under the "
                           "LITERAL amplitude scaling (its eta has a pole there)")
        eta = np.stack([amplitude_scaling(p, g, y0) for p in primitives])   # (L, D)
        weights = np.einsum("l,ld,ldn->dn", c, eta, W)
        start, goal = y0, g
    else:
        weights = np.einsum("l,ldn->dn", c, W)
        start, goal = first.start_position, first.goal_position
    return DmpPrimitive(formulation=first.formulation, config=first.config, weights=weights,
                        start_position=start, start_velocity=np.zeros(D),
                        start_acceleration=np.zeros(D), goal_position=goal,
                        goal_velocity=first.goal_velocity,
                        duration=float(c @ np.array([p.duration for p in primitives])))


@dataclass(frozen=True, eq=False)
class MovementLibrary:
    """L primitives of D joints sharing one formulation and DmpConfig, each with its augmented state
    (L, S), S >= 1, and its name."""

    primitives: tuple[DmpPrimitive, ...]
    states: np.ndarray
    names: tuple[str, ...]

    def __post_init__(self) -> None:
        if not self.primitives:
            raise DmpError("a movement library needs at least one primitive")
        stack_primitives(self.primitives)   # same formulation, config and joints, or DmpError
        s = np.asarray(self.states, dtype=float)
        if s.ndim != 2 or s.shape[0] != len(self.primitives) or s.shape[1] < 1:
            raise DmpError(f"a movement library's augmented states must have shape "
                           f"({len(self.primitives)}, S >= 1), got {s.shape}")
        if not np.all(np.isfinite(s)):
            raise DmpError("a movement library's augmented states must be finite")
        s.setflags(write=False)
        object.__setattr__(self, "states", s)
        if len(self.names) != len(self.primitives):
            raise DmpError(f"{len(self.names)} names for {len(self.primitives)} primitives")

    @classmethod
    def from_entries(cls, entries: Sequence[LibraryEntry]) -> "MovementLibrary":
        """From library-file entries; each must carry an augmented state of the same size."""
        entries = list(entries)
        if not entries:
            raise DmpError("a movement library needs at least one primitive")
        sizes = {e.augmented_state.shape for e in entries}
        if len(sizes) != 1 or entries[0].augmented_state.shape[0] < 1:
            raise DmpError(f"every primitive of a movement library needs an augmented state of one "
                           f"size (S >= 1); the entries have shapes {sorted(sizes)}")
        return cls(tuple(e.primitive for e in entries),
                   np.stack([e.augmented_state for e in entries]),
                   tuple(e.name for e in entries))

    @property
    def size(self) -> int:
        return len(self.primitives)

    @property
    def n_dofs(self) -> int:
        return self.primitives[0].n_dofs

    @functools.cached_property
    def spread(self) -> np.ndarray:
        """sigma (S,): the spread of the augmented states per component (gating.library_spread)."""
        return library_spread(self.states)

    @functools.cached_property
    def durations(self) -> np.ndarray:
        """T_i (L,), s."""
        return np.array([p.duration for p in self.primitives])

    @functools.cached_property
    def amplitudes(self) -> np.ndarray:
        """a_i = g_i - y_0i (L, D), rad."""
        return np.stack([p.amplitude for p in self.primitives])

    @functools.cached_property
    def stacked(self) -> DmpPrimitive:
        """All L primitives as one of L*D joints (what DmpSource runs)."""
        return stack_primitives(self.primitives)

    def weights(self, c) -> np.ndarray:
        """c (L,) checked: finite, non-negative, summing to 1 (normalised here)."""
        c = np.asarray(c, dtype=float)
        if c.shape != (self.size,) or not np.all(np.isfinite(c)) or np.any(c < 0.0) or c.sum() <= 0:
            raise DmpError(f"mixture weights must be {self.size} finite non-negative numbers, not "
                           f"all zero, got shape {c.shape}")
        return c / c.sum()

    def one_hot(self, i: int) -> np.ndarray:
        """The weights of primitive i alone."""
        if isinstance(i, bool) or not isinstance(i, (int, np.integer)) or not 0 <= i < self.size:
            raise DmpError(f"primitive index must be an integer in 0..{self.size - 1}, got {i!r}")
        c = np.zeros(self.size)
        c[i] = 1.0
        return c

    # The mixture's motion --------------------------------------------------------------------------
    def duration(self, c) -> float:
        """T = sum_i c_i T_i, s."""
        return float(self.weights(c) @ self.durations)

    @functools.cached_property
    def starts(self) -> np.ndarray:
        """y_0i (L, D), the demonstrations' start postures, rad."""
        return np.stack([p.start_position for p in self.primitives])

    def start(self, c, goal_position, *, relative: bool = False) -> np.ndarray:
        """Where the mixture starts (D,): the demonstrations' start postures mixed, sum_i c_i y_0i,
        or relative to the goal, y_0 = g_f - sum_i c_i a_i (module docstring)."""
        g = np.asarray(goal_position, dtype=float)
        if g.shape != (self.n_dofs,):
            raise DmpError(f"goal_position must have shape ({self.n_dofs},), got {g.shape}")
        c = self.weights(c)
        return g - c @ self.amplitudes if relative else c @ self.starts

    def combined(self, c, start_position, goal_position) -> DmpPrimitive:
        """The mixture with weights c (L,) as one primitive from start_position towards
        goal_position (D,) (combine_primitives, over the primitives with c_i > 0)."""
        c = self.weights(c)
        active = np.flatnonzero(c > 0.0)
        return combine_primitives([self.primitives[i] for i in active], c[active],
                                  start_position, goal_position)

    def rollout(self, c, start_position, goal_position, goal_velocity, duration: float, *,
                dt: float | None = None, t_end: float | None = None) -> Rollout:
        """The mixture's motion (Eq. 3.1): every primitive with c_i > 0 from rest at start_position
        towards (goal_position, goal_velocity) (D,) over `duration` s, sampled every dt (default
        the primitives' time step) until t_end (default: the duration): their c-weighted average,
        run as the one combined primitive. The same numbers as DmpSource for these inputs."""
        model = self.combined(c, start_position, goal_position)
        rest = np.zeros(self.n_dofs)
        state = initial_state(model, start_position=start_position, start_velocity=rest,
                              start_acceleration=rest, goal_position=goal_position,
                              goal_velocity=goal_velocity, duration=duration)
        return rollout(model, state, t_end=t_end if t_end is not None else duration, dt=dt)


@dataclass(frozen=True, eq=False)
class SampledMotion:
    """A Rollout as a trajectory over [t0, t0 + its span] (the `t0`, `t1`, `at(t)`, `sample(ts)`,
    `end()` that planning/limits.py's Feasibility and the stage machines use): linear
    interpolation between samples, held at both ends. anchor: whatever the maker keeps with it (the
    learned player: how it was run)."""

    t0: float
    run: Rollout
    anchor: tuple | None = None

    def __deepcopy__(self, memo) -> "SampledMotion":
        return self   # immutable by convention

    @property
    def t1(self) -> float:
        return self.t0 + float(self.run.t[-1])

    def sample(self, ts) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Positions, velocities, accelerations (N, D) at the absolute times ts (N,)."""
        u = np.clip(np.asarray(ts, dtype=float) - self.t0, 0.0, self.run.t[-1])
        k = np.clip(np.searchsorted(self.run.t, u) - 1, 0, self.run.t.shape[0] - 2)
        t_a, t_b = self.run.t[k], self.run.t[k + 1]
        f = ((u - t_a) / (t_b - t_a))[:, None]
        lerp = lambda a: (1.0 - f) * a[k] + f * a[k + 1]  # noqa: E731
        return lerp(self.run.position), lerp(self.run.velocity), lerp(self.run.acceleration)

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """`sample` at one time, on floats (the control loop's call: the same operations on the
        same numbers, without the arrays of one sample)."""
        run = self.run
        ts = run.t
        u = min(max(float(t) - self.t0, 0.0), float(ts[-1]))
        k = min(max(int(np.searchsorted(ts, u)) - 1, 0), ts.shape[0] - 2)
        t_a = float(ts[k])
        f = (u - t_a) / (float(ts[k + 1]) - t_a)
        g = 1.0 - f
        return (g * run.position[k] + f * run.position[k + 1],
                g * run.velocity[k] + f * run.velocity[k + 1],
                g * run.acceleration[k] + f * run.acceleration[k + 1])

    def end(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return self.run.position[-1], self.run.velocity[-1], self.run.acceleration[-1]
