"""The compiled free flight (ball/free_flight.py) and RK4 step (flight.rk4_floats): a flight through
the compiled loop ends with the same numbers, to the last bit, as the same flight stepped in Python,
for every geometry, spin, plane and record; the compiled step is its source run by Python."""

import numpy as np
import pytest

import tabletennis.ball.flight as flight
import tabletennis.ball.model as model_module
from tabletennis.ball.events import Geometry
from tabletennis.ball.model import BallModel, BallState, PlaneCrossing
from tabletennis.ball.params import BallParams, ImpactConfig
from tabletennis.frames import SceneConfig

SCENE = SceneConfig()


def _numbers(res) -> list[np.ndarray]:
    """Every number a flight's result holds, in order."""
    f = res.final
    out = [np.array([f.t]), f.p, f.v, f.w]
    for i in res.impacts:
        out += [np.array([i.t]), i.p, i.n, i.v_before, i.v_after, i.w_after]
    for c in res.crossings:
        out += [np.array([c.t]), c.p, c.v]
    if res.path is not None:
        for piece in res.path.pieces:
            out += list(piece)
    return out


def _fly(monkeypatch, model, state, fast: bool, **kw):
    monkeypatch.setattr(model_module, "_FREE_FLIGHT", fast)
    return model.simulate(state, state.t + 2.5, **kw)


@pytest.mark.parametrize("geometry", list(Geometry))
@pytest.mark.parametrize("magnus", [False, True])
def test_the_compiled_steps_give_the_python_loops_flight_bit_for_bit(monkeypatch, geometry,
                                                                     magnus):
    model = BallModel(BallParams(magnus=magnus), ImpactConfig(), SCENE, geometry=geometry)
    rng = np.random.default_rng(7)
    events = 0
    for trial in range(40):
        state = BallState(0.1 * trial,
                          np.array([rng.uniform(-0.8, 0.8), rng.uniform(-1.5, 1.5),
                                    SCENE.table_top_z + rng.uniform(0.05, 0.6)]),
                          np.array([rng.uniform(-1, 1), rng.uniform(-6, 6), rng.uniform(-3, 2)]),
                          rng.normal(0.0, 50.0, 3))
        planes = ((PlaneCrossing("hp", 1, -1.2), PlaneCrossing("z", 2, SCENE.table_top_z + 0.2))
                  if trial % 2 else ())
        kw = dict(planes=planes, stop_on=("hp",) if trial % 4 == 1 else (),
                  record=trial % 3 == 0, max_impacts=2 if trial % 5 == 0 else 6)
        if geometry is Geometry.OPEN_TABLE:
            kw["surfaces"] = ("table",)
        python, fast = (_fly(monkeypatch, model, state, f, **kw) for f in (False, True))
        a, b = _numbers(python), _numbers(fast)
        assert len(a) == len(b) and python.stopped_by == fast.stopped_by
        for x, y in zip(a, b):
            np.testing.assert_array_equal(x, y)
        events += len(python.impacts) + len(python.crossings)
    assert events > 40   # the flights met surfaces and planes, not just the air


def test_the_compiled_steps_take_the_uneventful_steps(monkeypatch):
    """A serve-like flight over the table and down to the floor (1267 RK4 steps in Python): with the
    compiled loop, Python steps only those near a surface (where the gaps at both ends are within a
    step's travel of it) and the crossing's."""
    model = BallModel(BallParams(), ImpactConfig(), SCENE)
    state = BallState.make(0.0, [0.1, 1.0, SCENE.table_top_z + 0.3], [0.0, -5.0, 0.5])
    calls = {"n": 0}
    step = flight.rk4_step

    def counted(*a, **k):
        calls["n"] += 1
        return step(*a, **k)

    monkeypatch.setattr(model_module, "rk4_step", counted)
    counts = []
    for fast in (False, True):
        calls["n"] = 0
        res = _fly(monkeypatch, model, state, fast, planes=(PlaneCrossing("hp", 1, -1.2),))
        assert [i.surface for i in res.impacts][:1] == ["table"]
        counts.append(calls["n"])
    assert counts[0] > 1000 and counts[1] < 0.05 * counts[0], counts


def test_the_compiled_rk4_step_is_its_source_run_by_python_bit_for_bit():
    """flight.rk4_floats (compiled) against the same source run by the Python interpreter
    (`py_func`): numba neither reorders nor fuses the step's floating-point operations."""
    rng = np.random.default_rng(5)
    for magnus in (False, True):
        ball = BallParams(magnus=magnus)
        for _ in range(2000):
            args = (*rng.normal(0.0, 2.0, 3), *rng.normal(0.0, 8.0, 3), *rng.normal(0.0, 100.0, 3),
                    float(rng.uniform(1e-6, 4e-3)), ball.drag_C, ball.gravity, ball.magnus_K)
            assert flight.rk4_floats(*args) == flight.rk4_floats.py_func(*args)
