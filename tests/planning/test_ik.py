import numpy as np
import pytest

from tabletennis.errors import ConfigError
from tabletennis.frames import SceneConfig
from tabletennis.planning.ik import HittingIK, IKConfig
from tabletennis.planning.strokes import stroke_for


@pytest.fixture(scope="module")
def ik():
    return HittingIK(IKConfig(), scene=SceneConfig())


def _unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


def test_reaches_the_hitting_pose_across_the_plane(ik):
    n = _unit([0.1, -1.0, 0.2])
    for x in (-0.7, -0.2, 0.3, 0.7):
        for z in (-0.75, -0.45, -0.25):
            p = np.array([x, -0.15, z])
            s = stroke_for(p)
            r = ik.solve(p, n, s.comfort)
            assert r.success, r.reason
            p_WR, z_WR = ik.racket_pose(r.q)
            assert np.max(np.abs(p_WR - p)) <= 1.01e-3
            assert np.arccos(np.clip(z_WR @ n, -1, 1)) <= 1.01 * ik.config.normal_tolerance
            assert np.all(r.q >= ik.q_lo - 1e-9) and np.all(r.q <= ik.q_hi + 1e-9)
            assert ik.table_violation(r.q) == ""


def test_comfort_cost_settles_the_free_rotation(ik):
    # Among IK solutions from many random starts, the comfort-started one is (near) the cheapest.
    p, n = np.array([0.0, -0.15, -0.5]), _unit([0.0, -1.0, 0.15])
    s = stroke_for(p)
    ours = ik.solve(p, n, s.comfort)
    assert ours.success
    cost = lambda q: (q - s.comfort) @ ik.W @ (q - s.comfort)
    rng = np.random.default_rng(0)
    others = [ik.solve(p, n, s.comfort, rng.uniform(ik.q_lo, ik.q_hi)) for _ in range(10)]
    best_other = min(cost(r.q) for r in others if r.success)
    assert cost(ours.q) <= best_other + 1e-3


def test_warm_start_from_the_previous_solution_tracks_a_moving_point(ik):
    p, n = np.array([0.2, -0.15, -0.4]), _unit([0.0, -1.0, 0.1])
    s = stroke_for(p)
    r0 = ik.solve(p, n, s.comfort)
    r1 = ik.solve(p + [0.01, 0.0, -0.01], n, s.comfort, r0.q)
    assert r0.success and r1.success
    assert np.max(np.abs(r1.q - r0.q)) < 0.2     # a small move of the point, a small move of q


def test_jacobian_matches_finite_differences(ik):
    q = stroke_for(np.zeros(3)).comfort
    J = ik.racket_jacobian(q)
    h = 1e-6
    for k in range(7):
        dq = np.zeros(7)
        dq[k] = h
        fd = (ik.racket_pose(q + dq)[0] - ik.racket_pose(q - dq)[0]) / (2 * h)
        np.testing.assert_allclose(J[:, k], fd, atol=1e-6)


def test_joint_velocities_realise_the_racket_velocity_with_least_weighted_speed(ik):
    q = stroke_for(np.zeros(3)).comfort
    v = np.array([0.3, -1.5, 0.4])
    qd = ik.joint_velocities(q, v)
    J = ik.racket_jacobian(q)
    np.testing.assert_allclose(J @ qd, v, atol=1e-10)
    # adding any null-space motion costs more weighted speed
    _, _, Vt = np.linalg.svd(J)
    for z in Vt[3:]:
        for a in (-0.1, 0.1):
            alt = qd + a * z
            assert alt @ ik.W_v @ alt > qd @ ik.W_v @ qd


def test_refuses_unreachable_and_too_fast(ik):
    n = _unit([0.0, -1.0, 0.1])
    far = ik.solve(np.array([2.0, -0.15, -0.5]), n, stroke_for(np.zeros(3)).comfort)
    assert not far.success and far.reason
    p = np.array([0.0, -0.15, -0.5])
    fast = ik.solve(p, n, stroke_for(p).comfort, v_WRacket=60.0 * n)
    assert not fast.success and "speed" in fast.reason
    with pytest.raises(ConfigError):
        ik.solve(np.array([np.nan, 0, 0]), n, stroke_for(p).comfort)


def test_the_reach_bound_holds_for_every_posture_and_refuses_beyond_it_without_a_solve(ik):
    # The bound (rigid distances between joint origins) is never exceeded and nearly attained.
    rng = np.random.default_rng(3)
    d = [np.linalg.norm(ik.racket_pose(rng.uniform(ik.q_lo, ik.q_hi))[0] - ik.p_WJ1)
         for _ in range(3000)]
    assert max(d) <= ik.reach + 1e-9
    assert max(d) >= ik.reach - 0.02
    # The arm stretched out (every joint at 0 but the shoulder's lift): a pose just inside is
    # solved, one 1 cm beyond the bound is refused by the bound, before SNOPT runs.
    q = np.array([0.0, 1.2, 0.0, 0.0, 0.0, 0.0, 0.0])
    p_WR, z_WR = ik.racket_pose(q)
    u = _unit(p_WR - ik.p_WJ1)
    inside = ik.solve(ik.p_WJ1 + (ik.reach - 0.01) * u, z_WR, q, q_guess=q)
    assert inside.success, inside.reason
    beyond = ik.solve(ik.p_WJ1 + (ik.reach + 0.01) * u, z_WR, q, q_guess=q)
    assert not beyond.success and "beyond the arm's reach" in beyond.reason
    assert np.array_equal(beyond.q, np.clip(q, ik.q_lo, ik.q_hi))   # the guess: nothing solved
    assert ik.beyond_reach(ik.p_WJ1 + (ik.reach + 0.01) * u, slack=0.02) == ""


def test_table_check_flags_a_blade_inside_the_table(ik):
    rng = np.random.default_rng(1)
    s = ik.scene
    found = 0
    for _ in range(400):
        q = rng.uniform(ik.q_lo, ik.q_hi)
        p, _ = ik.racket_pose(q)
        inside = (abs(p[0]) < 0.5 * s.table_width and s.y_opponent_end < p[1] < s.y_robot_end - 0.05
                  and p[2] < s.table_top_z)
        if inside:
            found += 1
            assert ik.table_violation(q) != ""
    assert found > 0


def test_config_rejects_bad_weights():
    with pytest.raises(ConfigError, match="weights"):
        IKConfig(weights=(1.0,) * 6)
    with pytest.raises(ConfigError, match="weights\\[2\\]"):
        IKConfig(weights=(1.0, 1.0, -1.0, 1.0, 1.0, 1.0, 1.0))


def test_config_rejects_an_unknown_solver_and_bad_iterations():
    with pytest.raises(ConfigError, match="solver.*'newton'"):
        IKConfig(solver="newton")
    with pytest.raises(ConfigError, match="iterations"):
        IKConfig(iterations=0)


def test_the_thesis_iteration_from_a_near_start_meets_the_constraints_at_the_comfort_optimum(ik):
    # A re-plan: the last hit's posture (SNOPT's) as the start of a hit moved by 4 mm and 0.01 rad.
    snopt = HittingIK(IKConfig(solver="snopt"), scene=SceneConfig())
    rng = np.random.default_rng(3)
    W = ik.W
    for x, z in ((-0.6, -0.6), (-0.1, -0.4), (0.3, -0.7), (0.7, -0.3)):
        p, n = np.array([x, -0.15, z]), _unit([0.1 * x, -1.0, 0.2])
        s = stroke_for(p)
        last = snopt.solve(p, n, s.comfort)
        assert last.success, last.reason
        p2, n2 = p + rng.normal(size=3) * 0.004, _unit(n + rng.normal(size=3) * 0.01)
        q = ik.iterate(p2, n2, W, s.comfort, last.q, ik.q_lo, ik.q_hi)
        if np.any(np.minimum(last.q - ik.q_lo, ik.q_hi - last.q) < 1e-6):
            # A joint at its bound (J6 for x = 0.3): the unbounded iteration passes it and
            # leaves the hit to SNOPT.
            assert q is None
            continue
        assert q is not None
        p_WR, z_WR = ik.racket_pose(q)
        assert np.max(np.abs(p_WR - p2)) < 0.1 * ik.config.position_tolerance
        assert np.arccos(np.clip(z_WR @ n2, -1, 1)) < 0.1 * ik.config.normal_tolerance
        # Lagrange: the cost's gradient W (q - q_com) lies in the span of the constraints'
        # gradients: the racket centre's Jacobian and the normal's two tilts across n2.
        J = ik.racket_jacobian(q)
        eps = 1e-6
        dz = np.array([(ik.racket_pose(q + eps * e)[1] - z_WR) / eps for e in np.eye(7)]).T
        A = np.vstack([J, dz])
        g = W @ (q - s.comfort)
        lam = np.linalg.lstsq(A.T, g, rcond=None)[0]
        assert np.linalg.norm(A.T @ lam - g) < 0.01 * np.linalg.norm(g)
        # SNOPT from the same start is cheaper only by what its tolerances' slack is worth to first
        # order (the multipliers 2 lam of the cost's gradient times the slack, 50 % to spare).
        other = snopt.solve(p2, n2, s.comfort, last.q)
        cost = lambda qq: (qq - s.comfort) @ W @ (qq - s.comfort)   # noqa: E731
        slack = 2 * (np.abs(lam[:3]).sum() * ik.config.position_tolerance
                     + np.abs(lam[3:]).sum() * ik.config.normal_tolerance * np.sqrt(2))
        assert cost(other.q) - 1.5 * slack <= cost(q) <= cost(other.q) + 1.5 * slack


def test_the_thesis_iteration_leaves_a_far_start_to_snopt(ik):
    p, n = np.array([0.0, -0.15, -0.5]), _unit([0.0, -1.0, 0.15])
    s = stroke_for(p)
    assert ik.iterate(p, n, ik.W, s.comfort, s.comfort + 0.5, ik.q_lo, ik.q_hi) is None
    r = ik.solve(p, n, s.comfort, s.comfort + 0.5)   # SNOPT then
    assert r.success, r.reason


def test_a_program_solved_again_gives_its_answer_without_snopt(monkeypatch):
    """The same inputs again (a repeated search) take the remembered answer: SNOPT runs once, and a
    caller changing its q does not change what the next caller gets."""
    ik = HittingIK(IKConfig(), scene=SceneConfig())
    p, n = np.array([0.0, -0.15, -0.5]), _unit([0.0, -1.0, 0.15])
    s = stroke_for(p)
    solves = []
    snopt = ik._solver.Solve
    monkeypatch.setattr(ik, "_solver", type("Counted", (), {
        "Solve": lambda self, *a: solves.append(1) or snopt(*a)})())
    first = ik.solve(p, n, s.comfort, s.comfort + 0.5)   # a far start: SNOPT's
    assert first.success and len(solves) == 1
    q = first.q.copy()
    first.q[:] = 0.0
    again = ik.solve(p, n, s.comfort, s.comfort + 0.5)
    assert len(solves) == 1
    np.testing.assert_array_equal(again.q, q)
    other = ik.solve(p + np.array([0.01, 0.0, 0.0]), n, s.comfort, s.comfort + 0.5)
    assert other.success and len(solves) == 2 and not np.array_equal(other.q, q)


def test_solve_from_tries_the_guesses_in_turn(ik):
    p, n = np.array([0.15, -0.15, -0.85]), _unit([0.0, -1.0, 0.2])
    s = stroke_for(p)
    from tabletennis.planning.planner import restart_guesses

    r = ik.solve_from(p, n, s.comfort, restart_guesses(s.kind))
    assert r.success, r.reason
    far = ik.solve_from(np.array([2.0, -0.15, -0.5]), n, s.comfort, restart_guesses(s.kind))
    assert not far.success
    with pytest.raises(ConfigError, match="guess"):
        ik.solve_from(p, n, s.comfort, [])


# A hit of the adaptive player (serve 1 of the default run, the travel-weighted IK): without the
# runway check the IK put J6 at its bound while the hit swings it away at 4 rad/s, a state no motion
# inside the limits reaches.
_LOW_HIT = dict(
    p=[0.18297379, -0.15892953, -0.68333584], n=[-0.17741125, -0.96654907, 0.1852246],
    comfort=[0.16, -0.12, -0.03, 2.26, -2.6, -0.6, -0.53],
    v=[-0.2776618, -1.51272118, 0.28989028],
    weights=[0.17506696, 0.07934934, 0.02815189, 0.03223217, 0.00255076, 0.00255076, 0.00068889])


def test_the_hitting_posture_leaves_each_joint_room_to_gather_its_speed():
    h = _LOW_HIT
    args = (h["p"], _unit(np.array(h["n"])), h["comfort"], h["comfort"])
    bare = HittingIK(IKConfig(runway_time=0.0), scene=SceneConfig())
    r0 = bare.solve(*args, v_WRacket=h["v"], weights=h["weights"])
    assert r0.success
    # at its bound, moving away from it
    assert r0.q[5] == pytest.approx(bare.q_lo[5], abs=1e-4) and r0.qd[5] > 3.0
    ik = HittingIK(IKConfig(), scene=SceneConfig())
    r = ik.solve(*args, v_WRacket=h["v"], weights=h["weights"])
    assert r.success, r.reason
    need = 0.5 * ik.config.runway_time * np.abs(r.qd)
    room = np.where(r.qd > 0.0, r.q - ik.q_lo, ik.q_hi - r.q)
    assert np.all(room >= need - 1e-6)
    p_WR, z_WR = ik.racket_pose(r.q)
    assert np.max(np.abs(p_WR - h["p"])) <= 1.01 * ik.config.position_tolerance
    # the bounds of that solve are not left behind: a plain solve has the whole range again
    r2 = ik.solve(*args)
    assert r2.success
    assert ik._program.box.evaluator().lower_bound() == pytest.approx(ik.q_lo)


def test_snopt_with_its_print_levels_at_zero_gives_the_same_answers_to_the_bit():
    """The IK's SNOPT options only silence its iteration log: from cold starts, the answers and
    the failures are those of SNOPT's defaults, bit for bit."""
    from pydrake.solvers import SolverOptions

    ik = HittingIK(IKConfig(solver="snopt"), scene=SceneConfig())
    rng = np.random.default_rng(3)
    q_com = stroke_for(np.array([0.0, -0.15, -0.5])).comfort
    prog = ik._program
    outcomes = []
    for _ in range(40):
        q = np.clip(q_com + rng.normal(scale=0.4, size=7), ik.q_lo, ik.q_hi)
        p, n = ik.racket_pose(q)
        p = p + rng.normal(scale=0.03, size=3)
        quiet = prog._solve(p, n, ik.W, q_com, q_com, ik.q_lo, ik.q_hi)
        options, ik._options = ik._options, SolverOptions()
        loud = prog._solve(p, n, ik.W, q_com, q_com, ik.q_lo, ik.q_hi)
        ik._options = options
        np.testing.assert_array_equal(quiet[0].view(np.int64), loud[0].view(np.int64))
        assert quiet[1] == loud[1]
        outcomes.append(quiet[1] == "")
    assert 10 <= sum(outcomes)   # mostly solved: the comparison is about real answers
