"""A flight's path as knots, for reading the ball's state at any time of a predicted flight.

`BallModel.simulate(..., record=True)` returns a `FlightPath`: the flight's integration knots (time,
position, velocity at every step's end), split into pieces at each impact (the velocity jumps there).
Between two knots of a piece the state is the step's cubic Hermite interpolant (the one the event
locator uses, events.py): the position to O(h^4) of the step, the velocity its derivative. Pure numpy.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tabletennis.errors import ConfigError


@dataclass(frozen=True)
class FlightPath:
    """pieces: ((t (K,), p (K, 3), v (K, 3)), ...) in time order, each K >= 2, contiguous in time
    (a piece starts where the previous ended, after an impact)."""

    pieces: tuple[tuple[np.ndarray, np.ndarray, np.ndarray], ...]

    @property
    def t_start(self) -> float:
        return float(self.pieces[0][0][0])

    @property
    def t_end(self) -> float:
        return float(self.pieces[-1][0][-1])

    def sample(self, times) -> tuple[np.ndarray, np.ndarray]:
        """Positions and velocities (N, 3) at `times` (N,) inside [t_start, t_end]; at an impact's
        instant, the state after it."""
        times = np.atleast_1d(np.asarray(times, dtype=float))
        if times.size and (times.min() < self.t_start - 1e-12 or times.max() > self.t_end + 1e-12):
            raise ConfigError(f"FlightPath.sample: times must lie in [{self.t_start:.4f}, "
                              f"{self.t_end:.4f}] s, got {times.min():.4f} .. {times.max():.4f}")
        p_out = np.empty((times.size, 3))
        v_out = np.empty((times.size, 3))
        starts = np.array([piece[0][0] for piece in self.pieces])
        which = np.clip(np.searchsorted(starts, times, side="right") - 1, 0, len(self.pieces) - 1)
        for k, (t, p, v) in enumerate(self.pieces):
            sel = np.flatnonzero(which == k)
            if sel.size == 0:
                continue
            tt = np.clip(times[sel], t[0], t[-1])
            j = np.clip(np.searchsorted(t, tt, side="right") - 1, 0, len(t) - 2)
            h = (t[j + 1] - t[j])[:, None]
            s = ((tt - t[j])[:, None]) / h
            p0, p1, v0, v1 = p[j], p[j + 1], v[j], v[j + 1]
            s2, s3 = s * s, s * s * s
            p_out[sel] = ((2 * s3 - 3 * s2 + 1) * p0 + (s3 - 2 * s2 + s) * h * v0
                          + (-2 * s3 + 3 * s2) * p1 + (s3 - s2) * h * v1)
            v_out[sel] = ((6 * s2 - 6 * s) * p0 / h + (3 * s2 - 4 * s + 1) * v0
                          + (-6 * s2 + 6 * s) * p1 / h + (3 * s2 - 2 * s) * v1)
        return p_out, v_out
