"""MixtureGating: the MoMP's gating network as a LeafSystem, a thin adapter around primitives/gating.py.

It maps the augmented state s~ the stroke is planned for to the responsibilities c_i of the library's
L primitives (thesis Eqs. 3.1-3.2), which a DmpSource of the stacked library plays as its
`mixture_weights` and the learned player's stage machine reads to plan the mixture's motion.

The learned gating state (the posterior of every lambda_i and the pruned flags: a `GatingState`) is
an abstract parameter of the Context, set between trials by whoever learns it (`set_gating_state`),
never held in the system. A second parameter makes one primitive play alone (`set_only`): the
single-primitive evaluations of thesis Section 3.3.3.

Input ports:
    augmented_state   (S)   s~: the ball's position and velocity at the planned hit [m, m/s]
Output ports:
    mixture_weights   (L)   c_i >= 0, summing to 1 (0 for pruned primitives and those below
                            GatingConfig.min_weight)
Parameters: the GatingState (abstract); only (numeric, 1): -1 for the mixture, else the index of the
    one primitive that plays.

Drake recomputes the output whenever the upstream stage machine rewrites its state (every update),
though the augmented state it reads changes once per ball; the system therefore remembers its last
result with the inputs and parameters it came from (the same objects and values), a cache of a pure
function that changes no result.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, Context, LeafSystem

from tabletennis.errors import ConfigError, DmpError
from tabletennis.primitives.gating import GatingConfig, GatingState, initial_state, responsibilities
from tabletennis.primitives.momp import MovementLibrary


class MixtureGating(LeafSystem):
    """The gating network (module docstring)."""

    def __init__(self, library: MovementLibrary, config: GatingConfig,
                 default_state: GatingState | None = None):
        super().__init__()
        if not isinstance(library, MovementLibrary):
            raise ConfigError(f"MixtureGating needs a MovementLibrary, got {library!r}")
        if not isinstance(config, GatingConfig):
            raise ConfigError(f"MixtureGating needs a GatingConfig, got {config!r}")
        self.library = library
        self.config = config
        default = default_state if default_state is not None else initial_state(library.size,
                                                                                 config)
        self._check(default)
        self._state_index = self.DeclareAbstractParameter(AbstractValue.Make(default))
        self._only_index = self.DeclareNumericParameter(BasicVector([-1.0]))
        self._last = (None, None, None, None)   # (s bytes, GatingState, only, weights): see above
        S, L = library.states.shape[1], library.size
        self.augmented_state_input = self.DeclareVectorInputPort("augmented_state", S)
        self.mixture_weights_output = self.DeclareVectorOutputPort(
            "mixture_weights", L, self._calc_weights,
            prerequisites_of_calc={self.augmented_state_input.ticket(),
                                   self.all_parameters_ticket()})

    def _check(self, state: GatingState) -> None:
        if not isinstance(state, GatingState) or state.size != self.library.size:
            raise DmpError(f"a gating state for this library must be a GatingState of "
                           f"{self.library.size} primitives, got {state!r}")

    # Parameters ----------------------------------------------------------------------------------
    def gating_state(self, context: Context) -> GatingState:
        return context.get_abstract_parameter(self._state_index).get_value()

    def set_gating_state(self, context: Context, state: GatingState) -> None:
        """Sets the learned gating state in this system's context."""
        self._check(state)
        context.get_mutable_abstract_parameter(self._state_index).set_value(state)

    def set_only(self, context: Context, index: int | None) -> None:
        """Makes primitive `index` play alone (None: the mixture)."""
        if index is not None:
            self.library.one_hot(index)   # checks the index
        context.get_mutable_numeric_parameter(self._only_index).SetAtIndex(
            0, -1.0 if index is None else float(index))

    def only(self, context: Context) -> int | None:
        i = int(context.get_numeric_parameter(self._only_index).GetAtIndex(0))
        return None if i < 0 else i

    # Output --------------------------------------------------------------------------------------
    def weights(self, context: Context, s: np.ndarray) -> np.ndarray:
        """The responsibilities (L,) in augmented state s (S,) with this context's parameters."""
        only = self.only(context)
        if only is not None:
            return self.library.one_hot(only)
        return responsibilities(self.gating_state(context), s, self.library.states,
                                self.library.spread, self.config)

    def _calc_weights(self, context: Context, output: BasicVector) -> None:
        s = np.asarray(self.augmented_state_input.Eval(context), dtype=float)
        key, state, only = s.tobytes(), self.gating_state(context), self.only(context)
        last_key, last_state, last_only, last_w = self._last
        if key == last_key and state is last_state and only == last_only:
            output.SetFromVector(last_w)
            return
        w = self.weights(context, s)
        self._last = (key, state, only, w)
        output.SetFromVector(w)
