"""ReferenceSwitch alone: it passes the selected reference on, unchanged."""

import numpy as np
import pytest

from tabletennis.control.switch import ReferenceSwitch
from tabletennis.errors import ConfigError


def test_it_passes_the_selected_reference_on():
    s = ReferenceSwitch(7)
    ctx = s.CreateDefaultContext()
    a, b = np.arange(14.0), -np.arange(14.0)
    s.GetInputPort("a_desired_state").FixValue(ctx, a)
    s.GetInputPort("a_desired_acceleration").FixValue(ctx, a[:7] + 100)
    s.GetInputPort("b_desired_state").FixValue(ctx, b)
    s.GetInputPort("b_desired_acceleration").FixValue(ctx, b[:7] - 100)
    use_b = s.GetInputPort("use_b").FixValue(ctx, [0.0])
    np.testing.assert_array_equal(s.desired_state_output.Eval(ctx), a)
    np.testing.assert_array_equal(s.desired_acceleration_output.Eval(ctx), a[:7] + 100)
    use_b.GetMutableData().set_value(np.array([1.0]))
    np.testing.assert_array_equal(s.desired_state_output.Eval(ctx), b)
    np.testing.assert_array_equal(s.desired_acceleration_output.Eval(ctx), b[:7] - 100)
    assert s.HasAnyDirectFeedthrough()
    with pytest.raises(ConfigError, match="joints"):
        ReferenceSwitch(0)
