"""MixtureGating alone, its input fixed: the weights for an augmented state, the learned state and
the single-primitive switch as parameters of the Context; and the learned-state file."""

from dataclasses import replace

import numpy as np
import pytest

from tabletennis.errors import DataFormatError, DmpError
from tabletennis.primitives.crkr import CrkrConfig
from tabletennis.primitives.gating import (GatingConfig, initial_state, responsibilities,
                                           reward_of, update)
from tabletennis.primitives.gating_system import MixtureGating
from tabletennis.primitives.learned_state import (initial_learned_state, load_learned_state,
                                                  save_learned_state)
from tests.primitives.test_momp import library  # noqa: F401  (the fixture)

CFG = GatingConfig()


def test_the_weights_are_the_gating_networks_for_the_fixed_augmented_state(library):  # noqa: F811
    g = MixtureGating(library, CFG)
    ctx = g.CreateDefaultContext()
    port = g.GetInputPort("augmented_state").FixValue(ctx, np.full(6, 1.0))
    w = g.GetOutputPort("mixture_weights").Eval(ctx)
    expected = responsibilities(initial_state(library.size, CFG), np.full(6, 1.0), library.states,
                                library.spread, CFG)
    np.testing.assert_allclose(w, expected)
    assert np.argmax(w) == 1 and w.sum() == pytest.approx(1.0)
    port.GetMutableData().set_value(np.full(6, 3.0))
    assert np.argmax(g.GetOutputPort("mixture_weights").Eval(ctx)) == 3
    assert g.HasAnyDirectFeedthrough()   # the weights follow the input at once


def test_learned_state_and_a_single_primitive_are_parameters(library):  # noqa: F811
    g = MixtureGating(library, CFG)
    ctx = g.CreateDefaultContext()
    g.GetInputPort("augmented_state").FixValue(ctx, np.full(6, 1.0))
    state = initial_state(library.size, CFG)
    for _ in range(3):   # three misses at the state, then primitive 1 pruned (test_gating.py)
        c = responsibilities(state, np.full(6, 1.0), library.states, library.spread, CFG)
        state = update(state, np.full(6, 1.0), c, reward_of(None, CFG), False, library.states,
                       library.spread, CFG)
    state = replace(state, pruned=np.array([False, True, False, False]))
    g.set_gating_state(ctx, state)
    w = g.GetOutputPort("mixture_weights").Eval(ctx)
    assert state.pruned[1] and w[1] == 0.0
    g.set_only(ctx, 2)
    np.testing.assert_array_equal(g.GetOutputPort("mixture_weights").Eval(ctx), [0, 0, 1, 0])
    g.set_only(ctx, None)
    assert g.GetOutputPort("mixture_weights").Eval(ctx)[1] == 0.0
    with pytest.raises(DmpError, match="primitive index"):
        g.set_only(ctx, 9)
    with pytest.raises(DmpError, match="gating state"):
        g.set_gating_state(ctx, initial_state(2, CFG))


def test_the_learned_state_file_round_trips_and_names_its_problems(library, tmp_path):  # noqa
    s = initial_learned_state(library, CFG, CrkrConfig())
    c = responsibilities(s.gating, np.full(6, 1.0), library.states, library.spread, CFG)
    g = update(s.gating, np.full(6, 1.0), c, 0.7, True, library.states, library.spread, CFG)
    crkr = s.crkr.add(np.full(6, 1.0), np.zeros(15), 0.7)
    from tabletennis.primitives.learned_state import LearnedState
    path = save_learned_state(tmp_path / "s.npz", LearnedState(g, crkr, trials=1))
    back = load_learned_state(path, library)
    assert back.trials == 1 and back.gating.trials == 1
    np.testing.assert_array_equal(back.gating.means, g.means)
    np.testing.assert_array_equal(back.crkr.deltas, crkr.deltas)
    assert back.crkr.keep == library.size
    from tabletennis.primitives.momp import MovementLibrary
    other = MovementLibrary(library.primitives[:2], library.states[:2], library.names[:2])
    with pytest.raises(DataFormatError, match="4 primitives, the library has 2"):
        load_learned_state(path, other)
    cut = tmp_path / "cut.npz"
    cut.write_bytes(path.read_bytes()[:100])
    with pytest.raises(DataFormatError, match="cut.npz"):
        load_learned_state(cut, library)
