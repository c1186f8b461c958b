import numpy as np

from tabletennis.frames import HittingPlaneConfig
from tabletennis.world.launcher import Launcher, LauncherConfig
from tabletennis.planning.oracle import OraclePredictor, predict_crossing

from ..support import thesis_model


def test_outputs_the_reference_crossing_inside_its_window_only():
    model, plane = thesis_model(), HittingPlaneConfig()
    launch = Launcher(LauncherConfig(seed=2), model=model).serves(1)[0].launch
    w = predict_crossing(launch, model, plane)
    assert w is not None
    assert abs(w.p_WHit[1] - plane.y) < 1e-9 and w.v_WHit[1] > 0
    assert model.scene.on_robot_half(w.p_WBounce)
    # the crossing is where the model's ball is at t_hit
    res = model.simulate(launch, w.t_hit)
    np.testing.assert_allclose(res.final.p, w.p_WHit, atol=1e-6)
    oracle = OraclePredictor([w])
    ctx = oracle.CreateDefaultContext()
    port = lambda name: oracle.GetOutputPort(name).Eval(ctx)
    for t, shown in ((launch.t - 0.1, False), (launch.t, True), (w.t_hit, True), (w.t_hit + 0.3, False)):
        ctx.SetTime(t)
        assert port("valid")[0] == float(shown)
        assert port("status")[0] == (0.0 if shown else 1.0)
        if shown:
            assert port("t_hit")[0] == w.t_hit
            np.testing.assert_array_equal(port("p_WHit"), w.p_WHit)
            np.testing.assert_array_equal(port("v_WHit"), w.v_WHit)
