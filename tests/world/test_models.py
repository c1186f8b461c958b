"""Physical facts of the authored models and of the scene the loader assembles.

Kinematics are checked against an independent forward-kinematics computation written here from the
standard DH table (docs/reference-data.md W1.2); masses and limits against the documented figures
(docs/reference-data.md W2, W3); scene geometry against SceneConfig's derived numbers. The W
numbers below are sections of docs/reference-data.md.
"""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.multibody.parsing import PackageMap
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlant, MultibodyPlantConfig
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import DiagramBuilder

from tabletennis.errors import ConfigError, TableTennisError
from tabletennis.frames import R_WB, SceneConfig
from tabletennis.world import models

# Documented figures (docs/reference-data.md), J1..J7 ---------------------------------------------
# Position: Barrett manual AH.00 Table 6 (W2.1); velocity: derived no-load bound at 48 V (W2.2);
# effort: MPI SL CON.u.max (W2.4); reflected rotor inertia (W2.5).
Q_LOWER = np.array([-2.6, -2.0, -2.8, -0.9, -4.76, -1.6, -3.0])
Q_UPPER = np.array([2.6, 2.0, 2.8, 3.1, 1.24, 1.6, 3.0])
V_MAX = np.array([2.39, 3.55, 5.96, 5.57, 19.8, 19.8, 38.1])
TAU_MAX = np.array([75.0, 125.0, 39.0, 30.0, 3.0, 4.0, 1.0])
AC02_MOVING_MASS = 19.455  # kg, links 1-7, AC-02 (W3.1)
RACKET_MASS = 0.17         # kg, about (W6 item 4)

# Standard DH table, 7-DoF WAM (W1.2, manual AH.00 Table 5; d7 = 0.060, the manual's value):
# (a, alpha, d).
DH = [(0.0, -np.pi / 2, 0.0), (0.0, np.pi / 2, 0.0), (0.045, -np.pi / 2, 0.55),
      (-0.045, np.pi / 2, 0.0), (0.0, -np.pi / 2, 0.30), (0.0, np.pi / 2, 0.0), (0.0, 0.0, 0.060)]
BASE_TO_SHOULDER = 0.346   # m along J1 (W1.5)

MPI_POSTURES = {  # W4.2: q [rad] and the racket centre MPI's SL kinematics give [m]
    "right": ([1.0, -0.2, -0.1, 1.8, -1.57, 0.1, 0.3], [-0.39, -0.36, -0.92]),
    "centre": ([0.0, 0.0, 0.0, 1.5, -1.75, 0.0, 0.0], [0.0, -0.64, -0.98]),
    "left": ([-1.0, 0.0, 0.0, 1.5, -1.57, 0.1, 0.3], [0.55, -0.32, -0.98]),
}


def _rot_z(t):
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def _rot_x(t):
    c, s = np.cos(t), np.sin(t)
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def _trans(x, y, z):
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T


def dh_frames_in_world(q):
    """X_W0 ... X_W7 as 4x4 arrays: the hanging base, Tz(0.346), then Rz Tz Tx Rx per link."""
    X_WB = np.eye(4)
    X_WB[:3, :3] = R_WB
    X = [X_WB @ _trans(0, 0, BASE_TO_SHOULDER)]
    for (a, alpha, d), theta in zip(DH, q):
        X.append(X[-1] @ _rot_z(theta) @ _trans(0, 0, d) @ _trans(a, 0, 0) @ _rot_x(alpha))
    return X


def random_configurations(seed, n):
    return np.random.default_rng(seed).uniform(Q_LOWER, Q_UPPER, size=(n, 7))


# Fixtures ----------------------------------------------------------------------------------------

def build_scene(scene=SceneConfig(), **kwargs):
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(MultibodyPlantConfig(time_step=0.0), builder)
    handles = models.add_scene(plant, scene, **kwargs)
    plant.Finalize()
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    return plant, scene_graph, handles, diagram, context


@pytest.fixture(scope="module")
def full():
    plant, scene_graph, handles, diagram, context = build_scene()
    return plant, scene_graph, handles, plant.GetMyMutableContextFromRoot(context)


@pytest.fixture(scope="module")
def arm_only():
    plant = MultibodyPlant(0.0)
    arm = models.add_arm_only(plant, SceneConfig())
    plant.Finalize()
    return plant, arm, plant.CreateDefaultContext()


# Loading -----------------------------------------------------------------------------------------

def test_models_are_found_through_the_package_map():
    package_map = PackageMap()
    package_map.AddPackageXml(str(models.models_dir() / "package.xml"))
    assert package_map.Contains(models.PACKAGE_NAME)
    root = package_map.GetPath(models.PACKAGE_NAME)
    for url in (models.WAM_URL, models.RACKET_URL, models.BALL_URL, models.FLOOR_URL):
        assert (models.models_dir() / url.rsplit("/", 1)[1]).is_file()
        assert url.startswith(f"package://{models.PACKAGE_NAME}/")
    assert str(models.models_dir()) == str(root).rstrip("/")


def test_loading_does_not_depend_on_the_working_directory(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    plant = MultibodyPlant(0.0)
    models.add_arm_only(plant)
    plant.Finalize()
    assert plant.num_actuators() == 7


def test_default_table_sdf_is_fresh():
    expected = models.table_sdf(SceneConfig())
    assert models.default_table_sdf_path().read_text() == expected, (
        "models/table.sdf is stale: run `python -m tabletennis.world.models`")


# The arm -----------------------------------------------------------------------------------------

def test_seven_actuated_revolute_joints_with_documented_limits(arm_only):
    plant, arm, _ = arm_only
    assert plant.num_positions() == plant.num_velocities() == 7
    assert plant.num_actuators() == 7
    joints = models.arm_joints(plant, arm.wam)
    for joint in joints:
        assert joint.type_name() == "revolute" and joint.num_positions() == 1
        np.testing.assert_array_equal(joint.revolute_axis(), [0.0, 0.0, 1.0])  # its own +z
    lower, upper = models.arm_position_limits(plant, arm.wam)
    v_max = models.arm_velocity_limits(plant, arm.wam)
    tau_max = models.arm_effort_limits(plant, arm.wam)
    for values in (lower, upper, v_max, tau_max):
        assert values.shape == (7,) and np.all(np.isfinite(values))
    np.testing.assert_array_equal(lower, Q_LOWER)
    np.testing.assert_array_equal(upper, Q_UPPER)
    np.testing.assert_array_equal(v_max, V_MAX)
    np.testing.assert_array_equal(tau_max, TAU_MAX)
    assert [j.name() for j in joints] == list(models.arm_joint_names())


def test_reflected_rotor_inertia_matches_motor_data(arm_only):
    """Diagonal of Jrotor j2mp^T j2mp from the motor table and libbarrett's j2mp (W2.5)."""
    plant, arm, context = arm_only
    j2mp = np.zeros((7, 7))
    j2mp[0, 0] = -42.0
    j2mp[1, 1:3] = (28.25, -16.8155)
    j2mp[2, 1:3] = (-28.25, -16.8155)
    j2mp[3, 3] = -18.0
    j2mp[4, 4:6] = (9.7, -9.7)
    j2mp[5, 4:6] = (9.7, 9.7)
    j2mp[6, 6] = -14.93
    rotor = np.diag([1.1631e-4, 1.1831e-4, 1.1831e-4, 1.0686e-4, 1.685e-5, 1.745e-5, 1.42e-6])
    expected = np.diag(j2mp.T @ rotor @ j2mp)

    q = random_configurations(1, 1)[0]
    plant.SetPositions(context, q)
    M = plant.CalcMassMatrix(context)
    bare = plant.CreateDefaultContext()
    plant.SetPositions(bare, q)
    for index in plant.GetJointActuatorIndices(arm.wam):
        plant.get_joint_actuator(index).SetRotorInertia(bare, 0.0)
    reflected = np.diag(M - plant.CalcMassMatrix(bare))
    np.testing.assert_allclose(reflected, expected, rtol=2e-4)


def test_moving_mass_is_ac02_plus_racket(arm_only):
    plant, arm, context = arm_only
    welded_to_world = {b.index() for b in plant.GetBodiesWeldedTo(plant.world_body())}
    link_mass = sum(plant.get_body(i).default_mass() for i in plant.GetBodyIndices(arm.wam)
                    if i not in welded_to_world)
    assert abs(link_mass - AC02_MOVING_MASS) < 1e-3
    racket_mass = plant.CalcTotalMass(context, [arm.racket_instance])
    assert abs(racket_mass - RACKET_MASS) < 5e-3
    base_mass = plant.GetBodyByName(models.WAM_BASE_BODY, arm.wam).default_mass()
    total = plant.CalcTotalMass(context, [arm.wam, arm.racket_instance])
    assert abs(total - base_mass - AC02_MOVING_MASS - racket_mass) < 1e-3


def test_link_inertias_are_physically_valid(arm_only):
    plant, arm, context = arm_only
    for instance in (arm.wam, arm.racket_instance):
        for index in plant.GetBodyIndices(instance):
            body = plant.get_body(index)
            M_BBo_B = body.CalcSpatialInertiaInBodyFrame(context)
            assert M_BBo_B.IsPhysicallyValid(), body.name()
            I_Bcm = M_BBo_B.Shift(M_BBo_B.get_com()).CalcRotationalInertia().CopyToFullMatrix3()
            moments = np.linalg.eigvalsh(I_Bcm)
            assert moments.min() > 0, body.name()
            assert 2 * moments.max() <= moments.sum() * (1 + 1e-12), body.name()  # triangle rule


def test_zero_pose_reach_is_1256_mm_along_j1(arm_only):
    plant, arm, context = arm_only
    plant.SetPositions(context, np.zeros(7))
    X_BF = arm.flange_frame.CalcPose(context, arm.base_frame)
    np.testing.assert_allclose(X_BF.translation(), [0.0, 0.0, 1.256], atol=1e-12)
    np.testing.assert_allclose(X_BF.rotation().matrix(), np.eye(3), atol=1e-12)
    # Hanging: 1.256 m straight down from the plate in the world.
    np.testing.assert_allclose(arm.flange_frame.CalcPoseInWorld(context).translation(),
                               [0.0, 0.0, -1.256], atol=1e-12)


def test_forward_kinematics_matches_standard_dh(arm_only):
    plant, arm, context = arm_only
    errors = []
    for q in np.vstack([np.zeros(7), random_configurations(2, 25)]):
        plant.SetPositions(context, q)
        X_WF = arm.flange_frame.CalcPoseInWorld(context).GetAsMatrix4()
        X_W7 = dh_frames_in_world(q)[7]
        errors.append(np.abs(X_WF - X_W7).max())
    assert max(errors) < 1e-9, max(errors)


def test_racket_frame_is_on_z7_with_normal_x7(arm_only):
    plant, arm, context = arm_only
    for q in random_configurations(3, 10):
        plant.SetPositions(context, q)
        X_W7 = dh_frames_in_world(q)[7]
        x7, y7, z7 = X_W7[:3, 0], X_W7[:3, 1], X_W7[:3, 2]
        p_Wwrist = dh_frames_in_world(q)[5][:3, 3]  # wrist centre: origin of DH frames 4-6
        X_WR = arm.racket_frame.CalcPoseInWorld(context)
        R = X_WR.rotation().matrix()
        np.testing.assert_allclose(R[:, 2], x7, atol=1e-9)         # normal = DH x7
        np.testing.assert_allclose(R[:, 0:2] @ R[:, 0:2].T,         # blade plane = span(y7, z7)
                                   np.outer(y7, y7) + np.outer(z7, z7), atol=1e-9)
        np.testing.assert_allclose(X_WR.translation(), p_Wwrist + 0.30 * z7, atol=1e-9)
        # The blade's collision cylinder is centred on the frame with its axis along the normal.
        np.testing.assert_allclose(
            arm.racket_body.EvalPoseInWorld(context).translation(), X_W7[:3, 3], atol=1e-9)


def test_racket_centre_matches_mpi_kinematics_at_ready_postures(arm_only):
    """Cross-check of base rotation + kinematics + racket offset against MPI's SL numbers."""
    plant, arm, context = arm_only
    for name, (q, p_expected) in MPI_POSTURES.items():
        plant.SetPositions(context, q)
        p = arm.racket_frame.CalcPoseInWorld(context).translation()
        np.testing.assert_allclose(p, p_expected, atol=0.01, err_msg=name)


def _pure_speed_capacity(plant, arm, context, q, u) -> float:
    """The largest racket-centre speed s along the unit vector u that joint speeds inside the
    model's box give exactly (J qd = s u, |qd| <= v_max): a linear program."""
    from scipy.optimize import linprog

    plant.SetPositions(context, q)
    J = plant.CalcJacobianTranslationalVelocity(
        context, JacobianWrtVariable.kV, arm.racket_frame, np.zeros(3), plant.world_frame(),
        plant.world_frame())
    v = models.arm_velocity_limits(plant, arm.wam)
    # variables [qd (7), s]: maximise s subject to J qd - s u = 0 and the box.
    res = linprog(np.r_[np.zeros(7), -1.0], A_eq=np.c_[J, -u], b_eq=np.zeros(3),
                  bounds=[(-vk, vk) for vk in v] + [(0.0, None)], method="highs")
    assert res.status == 0, res.message
    return float(res.x[-1])


def test_velocity_limits_admit_the_thesis_racket_speed(arm_only):
    """The thesis's arm reached 6.5 m/s (section 2.4.1): the joint-speed box allows it straight
    towards the opponent (-y) at our waiting posture READY (10.0 m/s), though not at MPI's default
    ready posture (3.2 m/s: adding every joint's best -y share there, 9.2 m/s, counts a velocity
    that is also sideways)."""
    from tabletennis.planning.strokes import READY

    plant, arm, context = arm_only
    u = np.array([0.0, -1.0, 0.0])
    ready = _pure_speed_capacity(plant, arm, context, READY, u)
    mpi = _pure_speed_capacity(plant, arm, context, MPI_POSTURES["right"][0], u)
    assert ready > 6.5 and abs(ready - 10.0) < 0.1, ready
    assert abs(mpi - 3.2) < 0.1, mpi


def test_effort_limits_hold_the_arm_at_ready_postures(arm_only):
    plant, arm, context = arm_only
    tau_max = models.arm_effort_limits(plant, arm.wam)
    for name, (q, _) in MPI_POSTURES.items():
        plant.SetPositions(context, q)
        tau_g = plant.CalcGravityGeneralizedForces(context)
        assert np.all(np.abs(tau_g) < 0.5 * tau_max), (name, tau_g)


def test_arm_only_plant_has_the_full_plants_arm_dynamics(full, arm_only):
    plant, _, handles, context = full
    control_plant, arm, control_context = arm_only
    assert not control_plant.GetFloatingBaseBodies()
    assert plant.GetFloatingBaseBodies() == {handles.ball_body.index()}
    v_index = [j.velocity_start() for j in models.arm_joints(plant, handles.wam)]
    for q in random_configurations(4, 3):
        plant.SetPositions(context, handles.wam, q)
        control_plant.SetPositions(control_context, q)
        M_full = plant.CalcMassMatrix(context)[np.ix_(v_index, v_index)]
        M_arm = control_plant.CalcMassMatrix(control_context)
        np.testing.assert_allclose(M_arm, M_full, rtol=0, atol=1e-12)
        np.testing.assert_allclose(
            control_plant.CalcGravityGeneralizedForces(control_context),
            plant.CalcGravityGeneralizedForces(context)[v_index], atol=1e-12)


# The scene ---------------------------------------------------------------------------------------

def _box_extent_in_world(plant, scene_graph, context, body, geometry_id):
    """(min corner, max corner) in W of a Box geometry on a body whose axes are W's."""
    inspector = scene_graph.model_inspector()
    shape = inspector.GetShape(geometry_id)
    X_WG = plant.EvalBodyPoseInWorld(context, body) @ inspector.GetPoseInFrame(geometry_id)
    np.testing.assert_allclose(X_WG.rotation().matrix(), np.eye(3), atol=1e-12)
    half = 0.5 * np.array([shape.width(), shape.depth(), shape.height()])
    return X_WG.translation() - half, X_WG.translation() + half


@pytest.mark.parametrize("scene", [
    SceneConfig(),
    # MPI's lab table (W5.3): end line 1.15 m out, 2.76 m long, 0.144 m net, 0.056 m thick.
    SceneConfig(table_gap=1.15, table_length=2.76, net_height=0.144, table_thickness=0.056,
                net_thickness=0.01),
    SceneConfig(table_top_below_base=0.95, table_height=0.74, table_width=1.4, net_overhang=0.0),
], ids=["default", "mpi-lab", "low"])
def test_table_net_and_floor_sit_where_scene_config_says(scene):
    plant, scene_graph, handles, diagram, root = build_scene(scene)
    context = plant.GetMyContextFromRoot(root)
    ids = models.collision_geometry_ids(plant, handles)
    lo, hi = _box_extent_in_world(plant, scene_graph, context, handles.table_body, ids["table"])
    tol = 1e-9
    assert abs(hi[2] - scene.table_top_z) < tol
    assert abs(hi[1] - scene.y_robot_end) < tol and abs(lo[1] - scene.y_opponent_end) < tol
    assert abs(hi[0] - 0.5 * scene.table_width) < tol and abs(lo[0] + 0.5 * scene.table_width) < tol
    assert abs(hi[2] - lo[2] - scene.table_thickness) < tol

    lo, hi = _box_extent_in_world(plant, scene_graph, context, handles.net_body, ids["net"])
    assert abs(hi[2] - scene.net_top_z) < tol and abs(lo[2] - scene.table_top_z) < tol
    assert abs(0.5 * (lo[1] + hi[1]) - scene.y_net) < tol
    assert abs(hi[0] - scene.net_half_length) < tol and abs(lo[0] + scene.net_half_length) < tol

    lo, hi = _box_extent_in_world(plant, scene_graph, context, handles.floor_body, ids["floor"])
    assert abs(hi[2] - scene.floor_z) < tol
    assert abs(scene.table_top_z - scene.floor_z - scene.table_height) < tol


def test_collision_geometries_are_named_and_have_proximity_properties(full):
    plant, scene_graph, handles, context = full
    inspector = scene_graph.model_inspector()
    ids = models.collision_geometry_ids(plant, handles)
    assert set(ids) == {"ball", "table", "net", "racket_blade", "floor"}
    names = {"ball": "ball_collision", "table": "table_collision", "net": "net_collision",
             "racket_blade": "blade_collision", "floor": "floor_collision"}
    for key, geometry_id in ids.items():
        assert inspector.GetName(geometry_id).split("::")[-1] == names[key]
        props = inspector.GetProximityProperties(geometry_id)
        assert props is not None
        assert props.GetProperty("material", "point_contact_stiffness") > 0
    blade = inspector.GetShape(ids["racket_blade"])
    assert type(blade).__name__ == "Cylinder"
    assert abs(blade.radius() - 0.08) < 1e-12 and abs(blade.length() - 0.010) < 1e-12
    # The blade cylinder's axis is the racket normal, its centre the racket frame's origin.
    X_WG = plant.EvalBodyPoseInWorld(context, handles.racket_body) @ inspector.GetPoseInFrame(
        ids["racket_blade"])
    X_WR = handles.racket_frame.CalcPoseInWorld(context)
    np.testing.assert_allclose(X_WG.translation(), X_WR.translation(), atol=1e-12)
    np.testing.assert_allclose(X_WG.rotation().col(2), X_WR.rotation().col(2), atol=1e-12)


def test_ball_is_a_free_hollow_sphere(full):
    plant, scene_graph, handles, context = full
    ball = handles.ball_body
    assert ball.name() == "ball" and ball.is_floating_base_body()
    shape = scene_graph.model_inspector().GetShape(
        models.collision_geometry_ids(plant, handles)["ball"])
    assert shape.radius() == 0.02
    M = ball.CalcSpatialInertiaInBodyFrame(context)
    m, r = 0.0027, 0.02
    assert M.get_mass() == pytest.approx(m, rel=1e-12)
    np.testing.assert_allclose(M.get_com(), 0.0, atol=0)
    np.testing.assert_allclose(M.CalcRotationalInertia().CopyToFullMatrix3(),
                               2.0 / 3.0 * m * r * r * np.eye(3), rtol=1e-12)


def test_collision_filters(full):
    plant, scene_graph, handles, context = full
    inspector = scene_graph.model_inspector()
    ids = models.collision_geometry_ids(plant, handles)
    arm_geometries = [g for i in plant.GetBodyIndices(handles.wam)
                      for g in plant.GetCollisionGeometriesForBody(plant.get_body(i))]
    assert len(arm_geometries) >= 8
    for a in arm_geometries:
        for b in arm_geometries:
            if a != b:
                assert inspector.CollisionFiltered(a, b)
    link7 = plant.GetBodyByName("wam_link_7", handles.wam)
    for g in plant.GetCollisionGeometriesForBody(link7):
        assert inspector.CollisionFiltered(g, ids["racket_blade"])  # welded together
    for other in ("table", "net", "floor", "racket_blade"):
        assert not inspector.CollisionFiltered(ids["ball"], ids[other]), other
    assert not inspector.CollisionFiltered(ids["racket_blade"], ids["table"])
    forearm = plant.GetBodyByName("wam_link_4", handles.wam)
    for g in plant.GetCollisionGeometriesForBody(forearm):
        assert not inspector.CollisionFiltered(g, ids["table"])  # the arm can hit the table


def test_nothing_touches_when_stretched_or_at_the_ready_postures(full):
    """At q = 0 in the default scene, and at MPI's ready postures with MPI's table distance
    (end line 1.15 m from J1, W5.3), no two geometries overlap. (With the default 0.30 m the
    MPI postures put the racket into the table: they were made for the 1.15 m lab layout.)"""
    plant, scene_graph, handles, context = full
    plant.SetPositions(context, handles.wam, np.zeros(7))
    assert plant.get_geometry_query_input_port().Eval(context).ComputePointPairPenetration() == []

    plant, _, handles, _, root = build_scene(SceneConfig(table_gap=1.15))
    context = plant.GetMyMutableContextFromRoot(root)
    for name, (q, _) in MPI_POSTURES.items():
        plant.SetPositions(context, handles.wam, q)
        query = plant.get_geometry_query_input_port().Eval(context)
        assert query.ComputePointPairPenetration() == [], name


def test_ball_rests_at_the_ball_gun_by_default(full):
    plant, _, handles, context = full
    scene = handles.scene
    fresh = plant.CreateDefaultContext()
    p = plant.EvalBodyPoseInWorld(fresh, handles.ball_body).translation()
    np.testing.assert_allclose(p, [0.0, scene.y_opponent_end - 0.2, scene.table_top_z + 0.15],
                               atol=1e-12)


def test_optional_parts_can_be_left_out():
    plant, _, handles, _, _ = build_scene(include_ball=False, include_table=False,
                                          include_floor=False)
    assert handles.ball_body is None and handles.table_body is None and handles.floor_body is None
    assert not plant.GetFloatingBaseBodies()
    assert set(models.collision_geometry_ids(plant, handles)) == {"racket_blade"}


# Errors ------------------------------------------------------------------------------------------

def test_impossible_tables_raise_config_error():
    with pytest.raises(ConfigError, match="table_thickness"):
        build_scene(SceneConfig(table_thickness=0.8))
    with pytest.raises(ConfigError, match="net_thickness"):
        models.table_sdf(SceneConfig(net_thickness=3.0))
    with pytest.raises(ConfigError, match="table_height"):
        SceneConfig(table_height=-0.76)


def test_misuse_of_the_builders_is_reported():
    plant = MultibodyPlant(0.0)
    with pytest.raises(TableTennisError, match="SceneGraph"):
        models.add_scene(plant, SceneConfig())
    finalized = MultibodyPlant(0.0)
    finalized.Finalize()
    with pytest.raises(TableTennisError, match="finalized"):
        models.add_arm_only(finalized)


def test_the_blade_and_the_arm_links_are_filtered_in_the_plant_but_not_from_the_table():
    from tabletennis.world.config import WorldConfig
    from tabletennis.world.world import World
    for mode in ("event", "compliant"):
        world = World(WorldConfig(mode=mode))
        inspector = world.scene_graph.model_inspector()
        blade = world._geometry["racket_blade"]
        links = world._arm_link_geometries()
        assert len(links) >= 8
        assert all(inspector.CollisionFiltered(blade, g) for g in links)
        assert not inspector.CollisionFiltered(blade, world._geometry["table"])
        moving = [g for g in links if "wam_base" not in inspector.GetName(g)]   # base: welded too
        assert len(moving) == len(links) - 1
        assert not any(inspector.CollisionFiltered(g, world._geometry["table"]) for g in moving)
