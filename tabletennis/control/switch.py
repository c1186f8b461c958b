"""ReferenceSwitch: passes one of two joint references on to the controller, chosen by an input.

The learned player's stage machine plans the motions between strokes (quintic segments) and a
DmpSource plays the strokes themselves; the switch hands the controller the source's reference while
the stage machine's `use_b` output says so, and the stage machine's own otherwise. No state: every
output feeds straight through from the inputs of the moment.

Input ports:
    a_desired_state (2n), a_desired_acceleration (n)   reference a (the stage machine's)
    b_desired_state (2n), b_desired_acceleration (n)   reference b (the DmpSource's)
    use_b (1)                                          >= 0.5 selects b
Output ports:
    desired_state (2n), desired_acceleration (n)
"""

from __future__ import annotations

from pydrake.systems.framework import BasicVector, Context, LeafSystem

from tabletennis.errors import ConfigError


class ReferenceSwitch(LeafSystem):
    """The switch of the module docstring for n joints."""

    def __init__(self, n: int = 7):
        super().__init__()
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise ConfigError(f"ReferenceSwitch needs a positive number of joints, got {n!r}")
        self._ports = {}
        for side in ("a", "b"):
            self._ports[side] = (self.DeclareVectorInputPort(f"{side}_desired_state", 2 * n),
                                 self.DeclareVectorInputPort(f"{side}_desired_acceleration", n))
        self._use_b = self.DeclareVectorInputPort("use_b", 1)
        self.desired_state_output = self.DeclareVectorOutputPort(
            "desired_state", 2 * n, lambda c, o: o.SetFromVector(self._pick(c)[0].Eval(c)))
        self.desired_acceleration_output = self.DeclareVectorOutputPort(
            "desired_acceleration", n, lambda c, o: o.SetFromVector(self._pick(c)[1].Eval(c)))

    def _pick(self, context: Context):
        return self._ports["b" if self._use_b.Eval(context)[0] >= 0.5 else "a"]
