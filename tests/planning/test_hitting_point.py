import numpy as np
import pytest

from tabletennis.frames import SceneConfig
from tabletennis.ball.impact import surface_impact
from tabletennis.ball.model import BallModel, BallState, Crossing, PlaneCrossing
from tabletennis.ball.params import ImpactLaw
from tabletennis.errors import TableTennisError
from tabletennis.planning import hitting_point
from tabletennis.planning.hitting_point import (NoHitSolution, ballistic_outgoing_velocity,
                                                racket_for_rebound, solve_hit)
from tabletennis.planning.strategy import StrategyConfig, Target, UniformStrategy

from ..support import thesis_model

MODEL = thesis_model()


def _cases(n, seed=11):
    rng = np.random.default_rng(seed)
    strategy = UniformStrategy(StrategyConfig(seed=seed), scene=SceneConfig())
    for k in range(n):
        p = np.array([rng.uniform(-0.8, 0.8), -0.15, rng.uniform(-0.8, -0.2)])
        i = np.array([rng.uniform(-0.5, 0.5), rng.uniform(3.5, 5.5), rng.uniform(-1.5, 0.5)])
        yield p, i, strategy.choose(k)


def test_full_model_flight_lands_on_target_and_crosses_net_at_height():
    scene = MODEL.scene
    for p, i, target in _cases(6):
        sol = solve_hit(p, i, target, MODEL)
        # An independent flight with the reference model, table and net as surfaces.
        res = MODEL.simulate(BallState.make(0.0, p, sol.v_WOut), 2.0, surfaces=("table", "net"),
                             planes=(PlaneCrossing("net", 1, scene.y_net),), max_impacts=1)
        assert res.impacts[0].surface == "table"
        land = res.impacts[0].p
        assert np.linalg.norm(land[:2] - target.p_WTarget[:2]) < 0.01
        assert abs(res.crossings[0].p[2] - target.z_net) < 0.01
        assert sol.landing_error < 0.01 and sol.net_error < 0.01


def test_racket_velocity_turns_incoming_into_outgoing_under_the_thesis_law():
    for p, i, target in _cases(4, seed=12):
        sol = solve_hit(p, i, target, MODEL)
        n = sol.n_WRacket
        assert abs(np.linalg.norm(n) - 1.0) < 1e-12
        d = sol.v_WOut - i
        assert np.linalg.norm(np.cross(d, n)) < 1e-9 * np.linalg.norm(d)   # Eq. 2.2
        v_after, _ = surface_impact(i, np.zeros(3), n, MODEL.impacts.racket, ImpactLaw.THESIS,
                                    MODEL.ball, v_surface=sol.v_WRacket)
        np.testing.assert_allclose(v_after, sol.v_WOut, atol=1e-9)


def test_ballistic_system_solution_satisfies_its_equations():
    p0 = np.array([0.1, -0.15, -0.5])
    land = np.array([0.3, -2.5, MODEL.scene.table_top_z + MODEL.ball.radius])
    o, t_net, t_tab = ballistic_outgoing_velocity(p0, land, -0.55, MODEL.scene.y_net, MODEL)
    C, g = MODEL.ball.drag_C, MODEL.ball.gravity

    def at(t):
        return p0 + o * t - 0.5 * (C * np.linalg.norm(o) * o + [0, 0, g]) * t * t

    np.testing.assert_allclose(at(t_tab), land, atol=1e-6)
    assert abs(at(t_net)[1] - MODEL.scene.y_net) < 1e-6
    assert abs(at(t_net)[2] + 0.55) < 1e-6
    assert 0 < t_net < t_tab


def test_the_ballistic_solve_starts_from_the_drag_free_flight_and_converges_in_few_steps(
        monkeypatch):
    import dataclasses

    import scipy.optimize

    import tabletennis.planning.hitting_point as hp

    evaluations = []

    def counted(*args, **kwargs):
        sol = scipy.optimize.root(*args, **kwargs)
        evaluations.append(sol.nfev)
        return sol

    monkeypatch.setattr(hp, "root", counted)
    scene = MODEL.scene
    z_land = scene.table_top_z + MODEL.ball.radius
    # Without drag the start is the flight itself: t_tab from the net's height in closed form.
    still = BallModel(dataclasses.replace(MODEL.ball, drag_coefficient=0.0), MODEL.impacts,
                      MODEL.scene)
    p0, land, z_net = np.array([0.2, -0.1, -0.45]), np.array([-0.4, -2.4, z_land]), -0.6
    o, t_net, t_tab = ballistic_outgoing_velocity(p0, land, z_net, scene.y_net, still)
    r = (scene.y_net - p0[1]) / (land[1] - p0[1])
    g = MODEL.ball.gravity
    t_closed = np.sqrt(2 * (z_net - p0[2] - r * (land[2] - p0[2])) / (g * r * (1 - r)))
    assert t_tab == pytest.approx(t_closed, rel=1e-9) and t_net == pytest.approx(r * t_closed)
    assert evaluations[-1] <= 5
    # With drag, hits across the plane to targets across the court: a handful of evaluations.
    evaluations.clear()
    for p, _, target in _cases(12):
        land = np.array([*target.p_WTarget[:2], z_land])
        ballistic_outgoing_velocity(p, land, target.z_net, scene.y_net, MODEL)
    assert max(evaluations) <= 25, evaluations


def test_no_solution_is_reported():
    p, i = np.array([0.0, -0.15, -0.5]), np.array([0.0, 4.5, -0.5])
    scene = MODEL.scene
    with pytest.raises(NoHitSolution, match="net"):       # target on the robot's own half
        solve_hit(p, i, Target(np.array([0.0, -1.0, scene.table_top_z]), -0.55), MODEL)
    with pytest.raises(NoHitSolution, match="clear the net"):
        solve_hit(p, i, Target(np.array([0.0, -2.5, scene.table_top_z]), -0.76), MODEL)
    with pytest.raises(NoHitSolution):
        racket_for_rebound(i, i, 0.78)
    assert issubclass(NoHitSolution, TableTennisError)


def test_the_validating_flight_is_skipped_only_where_it_cannot_change_the_answer(monkeypatch):
    """Over random hits (those below the table's top past its end find no return), solving with
    the shooting's own flight standing in for the validating one gives the same outgoing velocity,
    net height and refusals as always flying it; the landing points agree to 1e-9 m."""
    rng = np.random.default_rng(5)
    strategy = UniformStrategy(StrategyConfig(seed=5), scene=SceneConfig())
    top = MODEL.scene.table_top_z
    skipped, compared = [], 0
    quick = hitting_point._surfaces_cannot_matter

    def recording(model, p0, crossing):
        skipped.append(quick(model, p0, crossing))
        return skipped[-1]

    for k in range(60):
        p = np.array([rng.uniform(-0.8, 0.8), rng.uniform(-0.4, 0.3), top + rng.uniform(-0.3, 0.5)])
        i = np.array([rng.uniform(-1.0, 1.0), rng.uniform(2.0, 6.0), rng.uniform(-3.0, 2.0)])
        target = strategy.choose(k)
        answers = []
        for check in (recording, lambda *a: False):
            monkeypatch.setattr(hitting_point, "_surfaces_cannot_matter", check)
            try:
                answers.append(solve_hit(p, i, target, MODEL))
            except NoHitSolution as e:
                answers.append(str(e))
        a, b = answers
        if isinstance(a, str) or isinstance(b, str):
            assert a == b
            continue
        compared += 1
        assert np.array_equal(a.v_WOut, b.v_WOut) and a.z_net_flown == b.z_net_flown
        assert np.max(np.abs(a.p_WLand - b.p_WLand)) < 1e-9
    assert compared >= 20 and sum(skipped) >= 10


def test_a_hit_below_the_table_top_or_a_net_skimming_return_is_validated():
    """The two cases where the table or the net could touch the return before it lands."""
    scene, r = MODEL.scene, MODEL.ball.radius
    high = np.array([0.0, 0.2, scene.table_top_z + 0.2])

    def crossing(z, v):
        return Crossing(0.3, "net", np.array([0.0, scene.y_net, z]), np.array(v, dtype=float))

    clear = crossing(scene.net_top_z + r + 0.05, [0.0, -6.0, -1.0])
    assert hitting_point._surfaces_cannot_matter(MODEL, high, clear)
    low = np.array([0.0, 0.2, scene.table_top_z + r - 0.01])      # below the contact height
    assert not hitting_point._surfaces_cannot_matter(MODEL, low, clear)
    skim = crossing(scene.net_top_z + r + 0.001, [0.0, -6.0, -1.0])   # within 1 mm + descent
    assert not hitting_point._surfaces_cannot_matter(MODEL, high, skim)
    steep = crossing(scene.net_top_z + r + 0.004, [0.0, -1.0, -2.0])  # descends 4.5 cm/y-cm
    assert not hitting_point._surfaces_cannot_matter(MODEL, high, steep)
