"""The project's one shooting solver: Newton-type iterations on a flight's initial velocity.

A shooting problem asks for the velocity x (3) that makes a ball flight meet three conditions, r(x) = 0,
where each evaluation of the residual r flies the ball model. The launcher's serve solve (serve.py: the
bounce's y and the end-plane crossing's x and z as functions of the launch velocity) and the hitting
point's return solve (planning/hitting_point.py: the landing point's x and y and the height over the
net as functions of the outgoing velocity) are both such problems, and both call `shoot`.

    x_{k+1} = x_k - J_k^-1 r(x_k)

with the Jacobian J from forward differences at the start (or given by the caller) and then, per
`JacobianUpdate`:
  * BROYDEN: Broyden's rank-one update from each step (no further flights);
  * REFRESH_WHEN_SLOW: forward differences again whenever a step reduces max |r| by less than the
    factor `refresh_ratio` (Newton where it is slow, chord steps where it is fast);
  * CHORD: the first Jacobian throughout (a coarse model's Jacobian steering a finer model's residual).
A singular Jacobian is solved in the least-squares sense. Each iterate is evaluated before it is tested:
the result is the last evaluated iterate, converged when max |r| < tolerance.

A residual returns None where the flight is degenerate (it never reaches what the residual measures);
shooting then stops with `ShootingError` naming the velocity. A residual may raise its own error (the
serve solve's validation does); that passes through.
"""

from __future__ import annotations

import enum
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from tabletennis.errors import ShootingError


class JacobianUpdate(enum.Enum):
    BROYDEN = "broyden"
    REFRESH_WHEN_SLOW = "refresh_when_slow"
    CHORD = "chord"


@dataclass(frozen=True)
class ShootingResult:
    """x (3): the last evaluated iterate; residual (3) there; steps taken; jacobian (3, 3) last used;
    evaluations: residual evaluations spent (finite differences included)."""

    x: np.ndarray
    residual: np.ndarray
    steps: int
    jacobian: np.ndarray
    converged: bool
    evaluations: int


Residual = Callable[[np.ndarray], "np.ndarray | None"]


def forward_difference_jacobian(residual: Residual, x: np.ndarray, r0: np.ndarray,
                                step: float) -> np.ndarray:
    """J[:, k] = (r(x + step e_k) - r0) / step, shape (3, 3); ShootingError if a flight degenerates."""
    n = x.size
    jac = np.empty((r0.size, n))
    for k in range(n):
        dx = np.zeros(n)
        dx[k] = step
        rk = residual(x + dx)
        if rk is None:
            raise ShootingError(f"the flight from {np.round(x + dx, 6).tolist()} is degenerate "
                                "(finite-difference Jacobian)")
        jac[:, k] = (np.asarray(rk, dtype=float) - r0) / step
    return jac


def newton_step(jac: np.ndarray, r: np.ndarray) -> np.ndarray:
    """J^-1 r, in the least-squares sense when J is singular."""
    try:
        return np.linalg.solve(jac, r)
    except np.linalg.LinAlgError:
        return np.linalg.lstsq(jac, r, rcond=None)[0]


def shoot(residual: Residual, x0, *, tolerance: float, max_steps: int,
          update: JacobianUpdate = JacobianUpdate.BROYDEN, jacobian: np.ndarray | None = None,
          fd_step: float = 1e-6, refresh_ratio: float = 0.1) -> ShootingResult:
    """Solves residual(x) = 0 from x0 (module docstring). Raises ShootingError on a degenerate flight."""
    x = np.array(x0, dtype=float)
    evaluations = 0

    def evaluate(x_k):
        nonlocal evaluations
        evaluations += 1
        r_k = residual(x_k)
        if r_k is None:
            raise ShootingError(f"the flight from {np.round(x_k, 6).tolist()} is degenerate")
        return np.asarray(r_k, dtype=float)

    def jacobian_at(x_k, r_k):
        nonlocal evaluations
        evaluations += x_k.size
        return forward_difference_jacobian(residual, x_k, r_k, fd_step)

    r = evaluate(x)
    jac = jacobian_at(x, r) if jacobian is None else np.array(jacobian, dtype=float)
    steps = 0
    while True:
        miss = float(np.max(np.abs(r)))
        if miss < tolerance:
            return ShootingResult(x, r, steps, jac, True, evaluations)
        if steps >= max_steps:
            return ShootingResult(x, r, steps, jac, False, evaluations)
        step = -newton_step(jac, r)
        x_new = x + step
        r_new = evaluate(x_new)
        steps += 1
        if update is JacobianUpdate.BROYDEN:
            jac = jac + np.outer(r_new - r - jac @ step, step) / float(step @ step)
        elif update is JacobianUpdate.REFRESH_WHEN_SLOW:
            if float(np.max(np.abs(r_new))) > refresh_ratio * miss:
                jac = jacobian_at(x_new, r_new)
        x, r = x_new, r_new
