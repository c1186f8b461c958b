"""What the learned player has learned, and the file it is kept in between trials (resumable).

`LearnedState`: the gating network's posterior (gating.GatingState), the CrKR policy's trials
(crkr.Crkr; None when the meta-parameters are analytic) and the number of learning trials behind them.
`initial_learned_state` is Algorithm 2's "Initialize": the gating prior, and CrKR fitted to the
demonstrations (their ball states, their hitting joint states and zero time offset, cost 1 / r at the
prior's reward).

The meta-parameters delta of CrKR (m = 2 D + 1): the joints' positions at the hit (D), their velocities
(D), and the hitting time's offset from the predicted crossing of the hitting plane (1, s).

Format "tabletennis.momp_state", version 1: one NumPy .npz archive, written without pickles (whole,
then renamed into place, so a trial interrupted while saving leaves the previous file), read with
allow_pickle=False by the checked reader of library.py:

    key                   dtype / shape       meaning
    format                str, ()             "tabletennis.momp_state"
    version               int, ()             1
    trials                int, ()             learning trials behind this state
    gating.means          float64, (L, 2)     posterior means of lambda_i (gating.py)
    gating.precisions     float64, (L, 2, 2)  posterior precisions V_i^-1
    gating.pruned         bool, (L,)          pruned primitives
    gating.responsibility float64, (L,)       sum of each primitive's responsibilities over trials
    gating.success        float64, (L,)       ... weighted by the trials' success (0 / 1)
    gating.reward         float64, (L,)       ... weighted by the trials' reward
    gating.trials         int, ()             gating updates
    crkr.present          bool, ()            whether the keys below are there
    crkr.states           float64, (N, n)     CrKR's trials: states, meta-parameters, costs
    crkr.deltas           float64, (N, m)
    crkr.costs            float64, (N,)
    crkr.scale            float64, (n,)       its kernel's state scaling
    crkr.output_scale     float64, (m,)       the meta-parameters' exploration scale
    crkr.keep             int, ()             leading trials never dropped (the demonstrations)
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tabletennis.errors import DataFormatError, DmpError
from tabletennis.primitives.crkr import Crkr, CrkrConfig, spread
from tabletennis.primitives.gating import GatingConfig, GatingState, initial_state
from tabletennis.primitives.library import _Reader, _read_arrays, write_npz
from tabletennis.primitives.momp import MovementLibrary

FORMAT_NAME = "tabletennis.momp_state"
FORMAT_VERSION = 1
_GATING = ("responsibility", "success", "reward")


@dataclass(frozen=True, eq=False)
class LearnedState:
    gating: GatingState
    crkr: Crkr | None = None
    trials: int = 0


def crkr_output_scale(n_dofs: int, scale: tuple[float, float, float]) -> np.ndarray:
    """The exploration scale (2 D + 1,) of delta = [q_hit, qd_hit, dt] from (rad, rad/s, s)."""
    return np.concatenate([np.full(n_dofs, scale[0]), np.full(n_dofs, scale[1]), [scale[2]]])


def initial_learned_state(library: MovementLibrary, gating: GatingConfig,
                          crkr: CrkrConfig | None = None,
                          crkr_scale: tuple[float, float, float] = (0.05, 0.3, 0.005)
                          ) -> LearnedState:
    """The prior (module docstring); CrKR only if `crkr` is given."""
    g = initial_state(library.size, gating)
    if crkr is None:
        return LearnedState(g)
    D = library.n_dofs
    deltas = np.stack([np.concatenate([p.goal_position, p.goal_velocity, [0.0]])
                       for p in library.primitives])
    costs = np.full(library.size, float(np.exp(-gating.prior_log_reward)))
    policy = Crkr(library.states, deltas, costs, spread(library.states),
                  crkr_output_scale(D, crkr_scale), crkr, keep=library.size)
    return LearnedState(g, policy)


def save_learned_state(path: str | Path, state: LearnedState) -> Path:
    path = Path(path)
    g = state.gating
    arrays = {"format": np.array(FORMAT_NAME), "version": np.array(FORMAT_VERSION, dtype=np.int64),
              "trials": np.array(int(state.trials), dtype=np.int64),
              "gating.means": g.means, "gating.precisions": g.precisions,
              "gating.pruned": np.asarray(g.pruned, dtype=bool),
              "gating.trials": np.array(int(g.trials), dtype=np.int64),
              "crkr.present": np.array(state.crkr is not None)}
    for name in _GATING:
        arrays[f"gating.{name}"] = np.asarray(getattr(g, name), dtype=np.float64)
    if state.crkr is not None:
        c = state.crkr
        arrays.update({"crkr.states": c.states, "crkr.deltas": c.deltas, "crkr.costs": c.costs,
                       "crkr.scale": c.scale, "crkr.output_scale": c.output_scale,
                       "crkr.keep": np.array(int(c.keep), dtype=np.int64)})
    write_npz(path, arrays)
    return path


def load_learned_state(path: str | Path, library: MovementLibrary,
                       crkr: CrkrConfig | None = None) -> LearnedState:
    """Reads a learned state for `library` (its size must match); the CrKR part with `crkr`'s
    constants (the file's own if None: the defaults). DataFormatError naming the file and problem."""
    path = Path(path)
    if not path.is_file():
        raise DataFormatError(f"{path}: no such learned-state file")
    r = _StateReader(path, _read_arrays(path, FORMAT_NAME))
    if r.text("format") != FORMAT_NAME:
        raise DataFormatError(f"{path}: format is {r.text('format')!r}, expected {FORMAT_NAME!r}")
    if r.integer("version") != FORMAT_VERSION:
        raise DataFormatError(f"{path}: {FORMAT_NAME} version {r.integer('version')} is not "
                              f"supported (this reader knows version {FORMAT_VERSION})")
    L = r.get("gating.means").shape[0] if r.get("gating.means").ndim == 2 else -1
    if L != library.size:
        raise DataFormatError(f"{path}: holds the gating of {L} primitives, the library has "
                              f"{library.size}")
    try:
        gating = GatingState(
            means=r.floats("gating.means", (L, 2)), precisions=r.floats("gating.precisions",
                                                                         (L, 2, 2)),
            pruned=r.flags("gating.pruned", (L,)),
            **{name: r.floats(f"gating.{name}", (L,)) for name in _GATING},
            trials=r.integer("gating.trials"))
        policy = None
        if bool(r.flags("crkr.present", ())):
            S = r.get("crkr.states")
            D = r.get("crkr.deltas")
            if S.ndim != 2 or D.ndim != 2:
                raise DataFormatError(f"{path}: crkr.states and crkr.deltas must be matrices")
            N = S.shape[0]
            policy = Crkr(r.floats("crkr.states", S.shape), r.floats("crkr.deltas", (N, D.shape[1])),
                          r.floats("crkr.costs", (N,)), r.floats("crkr.scale", (S.shape[1],)),
                          r.floats("crkr.output_scale", (D.shape[1],)), crkr or CrkrConfig(),
                          keep=r.integer("crkr.keep"))
    except DmpError as e:
        raise DataFormatError(f"{path}: {e}") from e
    return LearnedState(gating, policy, trials=r.integer("trials"))


class _StateReader(_Reader):
    def flags(self, key: str, shape: tuple) -> np.ndarray:
        a = self.get(key)
        if a.dtype.kind != "b" or a.shape != shape:
            raise DataFormatError(f"{self.path}: {key!r} must be booleans with shape {shape}, got "
                                  f"dtype {a.dtype} shape {a.shape}")
        return a
