"""Loads the project's models into a MultibodyPlant: the hanging WAM with its racket, the ball, the
table with its net, and the floor.

The models live in `models/` beside the `tabletennis` package, a ROS-style package named
`tabletennis_models` (models/package.xml); they are always found through Drake's PackageMap as
`package://tabletennis_models/...`, never through the working directory. models/README.md gives the
source of every number in them.

The table and its net are generated here from `SceneConfig` (`table_sdf`), so that every valid
SceneConfig yields a consistent table; `models/table.sdf` is that text for the default SceneConfig,
kept for viewers and checked fresh by the tests (`python -m tabletennis.world.models` rewrites it).

    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(MultibodyPlantConfig(time_step=0.0), builder)
    handles = add_scene(plant, SceneConfig())
    plant.Finalize()
    ids = collision_geometry_ids(plant, handles)   # {"ball": ..., "table": ..., ...}

    control_plant = MultibodyPlant(0.0)              # e.g. for InverseDynamicsController
    arm = add_arm_only(control_plant)
    control_plant.Finalize()

Names (model instance :: body / frame):
    wam7::wam_base, wam7::wam_link_1 ... wam_link_7, joints wam_joint_1 ... wam_joint_7,
    wam7::wam_flange (DH frame 7, 0.06 m past the wrist centre);
    racket::racket_body (its frame is the mounting face, welded onto the flange),
    racket::racket (blade centre, +z = racket normal = DH x7, the red face);
    ball::ball; table::table (frame at the centre of the playing surface), table::net; floor::floor.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.geometry import GeometryId
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame, Joint, ModelInstanceIndex, RigidBody

from tabletennis.errors import ConfigError, TableTennisError
from tabletennis.frames import R_WB, SceneConfig

PACKAGE_NAME = "tabletennis_models"
WAM_URL = f"package://{PACKAGE_NAME}/wam7.sdf"
RACKET_URL = f"package://{PACKAGE_NAME}/racket.sdf"
BALL_URL = f"package://{PACKAGE_NAME}/ball.sdf"
FLOOR_URL = f"package://{PACKAGE_NAME}/floor.sdf"

WAM_BASE_BODY = "wam_base"
FLANGE_FRAME = "wam_flange"
RACKET_BODY = "racket_body"
RACKET_FRAME = "racket"
BALL_BODY = "ball"
TABLE_BODY = "table"
NET_BODY = "net"
FLOOR_BODY = "floor"

#: Where the ball rests by default: at the MPI lab's ball gun, 0.2 m beyond the opponent's end line
#: and 0.15 m above the playing surface (docs/reference-data.md W5.3). Offsets from
#: (y_opponent_end, table_top_z).
BALL_GUN_OFFSET_Y = -0.20
BALL_GUN_HEIGHT = 0.15

# Default proximity properties of the generated table and net (models/README.md): the compliant
# point-contact set measured for continuous mode (docs/reference-data.md D1); the net very
# dissipative (MPI net restitution 0.05, docs/reference-data.md W5.3). The contact engineer
# reassigns these by GeometryId.
_TABLE_CONTACT = dict(stiffness=5.4e4, dissipation=0.1065, mu=0.1875)
_NET_CONTACT = dict(stiffness=5.4e4, dissipation=2.0, mu=0.5)


def arm_joint_names() -> tuple[str, ...]:
    """The WAM's seven joint names, J1 (base yaw) to J7 (wrist roll), in kinematic order."""
    return tuple(f"wam_joint_{i}" for i in range(1, 8))


# Locating the models ---------------------------------------------------------------------------

def models_dir() -> Path:
    """The `models/` folder beside the `tabletennis` package (repository layout, editable install)."""
    path = Path(__file__).resolve().parents[2] / "models"
    if not (path / "package.xml").is_file():
        raise TableTennisError(
            f"the model package {PACKAGE_NAME!r} was not found: expected {path / 'package.xml'} "
            "(models/ must sit beside the tabletennis/ package; install the repository with "
            "`pip install -e .` rather than copying the package alone)")
    return path


def make_parser(plant: MultibodyPlant) -> Parser:
    """A strict Parser on `plant` whose package map knows `tabletennis_models`."""
    parser = Parser(plant)
    parser.package_map().AddPackageXml(str(models_dir() / "package.xml"))
    parser.SetStrictParsing()
    return parser


def X_WBase() -> RigidTransform:
    """Pose of the WAM's base plate frame in the world: rotation frames.R_WB, origin at W's origin."""
    return RigidTransform(RotationMatrix(R_WB), np.zeros(3))


# Handles ---------------------------------------------------------------------------------------

@dataclass(frozen=True)
class ArmHandles:
    """What `add_arm_only` registered: the WAM and the racket welded to its flange."""

    wam: ModelInstanceIndex
    racket_instance: ModelInstanceIndex
    base_frame: Frame       # the base plate, on the J1 axis; z along J1 (pointing down in W)
    flange_frame: Frame     # DH frame 7
    racket_body: RigidBody  # body frame = the mounting face, coincident with the flange
    racket_frame: Frame     # blade centre; +z = racket normal (DH x7, red face)


@dataclass(frozen=True)
class SceneHandles:
    """What `add_scene` registered. Bodies and instances of parts left out are None."""

    scene: SceneConfig
    wam: ModelInstanceIndex
    racket_instance: ModelInstanceIndex
    base_frame: Frame
    flange_frame: Frame
    racket_body: RigidBody
    racket_frame: Frame
    ball_instance: ModelInstanceIndex | None
    ball_body: RigidBody | None    # a free body
    table_instance: ModelInstanceIndex | None  # holds both the table and the net
    table_body: RigidBody | None   # body frame at the centre of the playing surface, axes of W
    net_body: RigidBody | None     # body frame on the playing surface below the net's centre
    floor_instance: ModelInstanceIndex | None
    floor_body: RigidBody | None   # body frame on the floor's upper face

    @property
    def arm(self) -> ArmHandles:
        return ArmHandles(self.wam, self.racket_instance, self.base_frame, self.flange_frame,
                          self.racket_body, self.racket_frame)


# Building --------------------------------------------------------------------------------------

def add_arm_only(plant: MultibodyPlant, scene: SceneConfig | None = None) -> ArmHandles:
    """Adds the WAM, base welded at `X_WBase()`, with the racket welded to its flange.

    For the control plant (e.g. InverseDynamicsController, which rejects floating bodies): no ball,
    no table; the racket's mass is part of the model. `scene` is accepted so that both builders share
    one call shape; the mounting does not depend on it (frames.py fixes the base at W's origin).
    The plant need not be registered with a SceneGraph.
    """
    _require_unfinalized(plant, "add_arm_only")
    if scene is not None:
        check_scene(scene)
    return _add_arm(plant, make_parser(plant))


def add_scene(plant: MultibodyPlant, scene: SceneConfig, *, include_ball: bool = True,
              include_table: bool = True, include_floor: bool = True) -> SceneHandles:
    """Registers the whole scene into a not-yet-finalized `plant` registered with a SceneGraph.

    * the WAM hanging from the ceiling, base at `X_WBase()`, racket welded to the flange;
    * the ball, a free body, by default at the ball gun beyond the opponent's end line;
    * the table, its playing surface at `scene.table_top_z`, robot-side end line at
      `scene.y_robot_end`, the net at `scene.y_net` (generated from `scene`, see `table_sdf`);
    * the floor, its upper face at `scene.floor_z`.
    Raises ConfigError when `scene` describes an impossible table (see `check_scene`).
    """
    _require_unfinalized(plant, "add_scene")
    if not plant.geometry_source_is_registered():
        raise TableTennisError(
            "add_scene needs a plant registered with a SceneGraph (build it with "
            "AddMultibodyPlant or plant.RegisterAsSourceForSceneGraph) so that the collision "
            "geometries exist")
    check_scene(scene)
    parser = make_parser(plant)
    arm = _add_arm(plant, parser)

    ball_instance = ball_body = None
    if include_ball:
        (ball_instance,) = parser.AddModelsFromUrl(BALL_URL)
        ball_body = plant.GetBodyByName(BALL_BODY, ball_instance)
        plant.SetDefaultFloatingBaseBodyPose(ball_body, RigidTransform(
            [0.0, scene.y_opponent_end + BALL_GUN_OFFSET_Y, scene.table_top_z + BALL_GUN_HEIGHT]))

    table_instance = table_body = net_body = None
    if include_table:
        (table_instance,) = parser.AddModelsFromString(table_sdf(scene), "sdf")
        table_body = plant.GetBodyByName(TABLE_BODY, table_instance)
        net_body = plant.GetBodyByName(NET_BODY, table_instance)
        plant.WeldFrames(plant.world_frame(), table_body.body_frame(),
                         RigidTransform(scene.p_WTable))

    floor_instance = floor_body = None
    if include_floor:
        (floor_instance,) = parser.AddModelsFromUrl(FLOOR_URL)
        floor_body = plant.GetBodyByName(FLOOR_BODY, floor_instance)
        plant.WeldFrames(plant.world_frame(), floor_body.body_frame(),
                         RigidTransform([0.0, 0.0, scene.floor_z]))

    return SceneHandles(scene=scene, wam=arm.wam, racket_instance=arm.racket_instance,
                        base_frame=arm.base_frame, flange_frame=arm.flange_frame,
                        racket_body=arm.racket_body, racket_frame=arm.racket_frame,
                        ball_instance=ball_instance, ball_body=ball_body,
                        table_instance=table_instance, table_body=table_body, net_body=net_body,
                        floor_instance=floor_instance, floor_body=floor_body)


def _add_arm(plant: MultibodyPlant, parser: Parser) -> ArmHandles:
    (wam,) = parser.AddModelsFromUrl(WAM_URL)
    (racket_instance,) = parser.AddModelsFromUrl(RACKET_URL)
    base_frame = plant.GetFrameByName(WAM_BASE_BODY, wam)
    flange_frame = plant.GetFrameByName(FLANGE_FRAME, wam)
    racket_body = plant.GetBodyByName(RACKET_BODY, racket_instance)
    plant.WeldFrames(plant.world_frame(), base_frame, X_WBase())
    plant.WeldFrames(flange_frame, racket_body.body_frame(), RigidTransform())
    return ArmHandles(wam=wam, racket_instance=racket_instance, base_frame=base_frame,
                      flange_frame=flange_frame, racket_body=racket_body,
                      racket_frame=plant.GetFrameByName(RACKET_FRAME, racket_instance))


def _require_unfinalized(plant: MultibodyPlant, who: str) -> None:
    if plant.is_finalized():
        raise TableTennisError(f"{who} needs a plant that is not finalized yet")


# Collision geometries --------------------------------------------------------------------------

def collision_geometry_ids(plant: MultibodyPlant, handles: SceneHandles) -> dict[str, GeometryId]:
    """GeometryIds of the scene's collision geometries, keyed "ball", "table", "net",
    "racket_blade", "floor" (parts left out of the scene are absent).

    Each of those bodies carries exactly one collision geometry (ball_collision, table_collision,
    net_collision, blade_collision, floor_collision); reassign their proximity properties with
    SceneGraph.AssignRole(source_id, id, props, RoleAssign.kReplace).
    """
    bodies = {"ball": handles.ball_body, "table": handles.table_body, "net": handles.net_body,
              "racket_blade": handles.racket_body, "floor": handles.floor_body}
    ids = {}
    for key, body in bodies.items():
        if body is None:
            continue
        found = plant.GetCollisionGeometriesForBody(body)
        if len(found) != 1:
            raise TableTennisError(
                f"body {body.name()!r} should carry exactly one collision geometry "
                f"({key}), found {len(found)}")
        ids[key] = found[0]
    return ids


# Joint limits ----------------------------------------------------------------------------------

def arm_joints(plant: MultibodyPlant, wam: ModelInstanceIndex) -> list[Joint]:
    """The seven revolute joints J1..J7 of the WAM instance `wam`, in kinematic order."""
    return [plant.GetJointByName(name, wam) for name in arm_joint_names()]


def arm_position_limits(plant: MultibodyPlant,
                        wam: ModelInstanceIndex) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) joint position limits [rad], each shape (7,), J1..J7."""
    joints = arm_joints(plant, wam)
    lower = np.array([j.position_lower_limits()[0] for j in joints])
    upper = np.array([j.position_upper_limits()[0] for j in joints])
    return lower, upper


def arm_velocity_limits(plant: MultibodyPlant, wam: ModelInstanceIndex) -> np.ndarray:
    """Symmetric joint speed limits [rad/s], shape (7,), J1..J7: |qdot_i| <= v_i."""
    joints = arm_joints(plant, wam)
    upper = np.array([j.velocity_upper_limits()[0] for j in joints])
    lower = np.array([j.velocity_lower_limits()[0] for j in joints])
    if not np.allclose(-lower, upper):
        raise TableTennisError(f"asymmetric velocity limits on the WAM: {lower} .. {upper}")
    return upper


def arm_effort_limits(plant: MultibodyPlant, wam: ModelInstanceIndex) -> np.ndarray:
    """Joint torque limits [N m], shape (7,), J1..J7, from each joint's actuator."""
    by_joint = {}
    for index in plant.GetJointActuatorIndices(wam):
        actuator = plant.get_joint_actuator(index)
        by_joint[actuator.joint().name()] = actuator.effort_limit()
    missing = [n for n in arm_joint_names() if n not in by_joint]
    if missing:
        raise TableTennisError(f"WAM joints without an actuator: {missing}")
    return np.array([by_joint[n] for n in arm_joint_names()])


@dataclass(frozen=True)
class ArmLimits:
    """The WAM's joint limits, J1..J7, read from the model file (each shape (7,)).

    q_lo, q_hi: position limits [rad]; v_max: symmetric speed limits [rad/s]; tau_max: effort
    limits [N m].
    """

    q_lo: np.ndarray
    q_hi: np.ndarray
    v_max: np.ndarray
    tau_max: np.ndarray

    def shrunk(self, margin: float) -> "ArmLimits":
        """The same limits with the position range shrunk by `margin` [rad] at both ends."""
        return ArmLimits(self.q_lo + margin, self.q_hi - margin, self.v_max, self.tau_max)


def arm_limits(plant: MultibodyPlant, wam: ModelInstanceIndex) -> ArmLimits:
    """The WAM instance's limits from its joints and actuators."""
    lo, hi = arm_position_limits(plant, wam)
    return ArmLimits(lo, hi, arm_velocity_limits(plant, wam), arm_effort_limits(plant, wam))


# The generated table ---------------------------------------------------------------------------

def check_scene(scene: SceneConfig) -> None:
    """Raises ConfigError if `scene`'s table cannot be built (SceneConfig checks each value alone)."""
    if not scene.table_thickness < scene.table_height:
        raise ConfigError(
            f"SceneConfig.table_thickness ({scene.table_thickness} m) must be smaller than "
            f"table_height ({scene.table_height} m): the table top would reach the floor")
    if not scene.net_thickness < scene.table_length:
        raise ConfigError(
            f"SceneConfig.net_thickness ({scene.net_thickness} m) must be smaller than "
            f"table_length ({scene.table_length} m)")


def _f(x: float) -> str:
    return format(float(x), ".12g")


def _xyz(*v: float) -> str:
    return " ".join(_f(x) for x in v)


def _box(name: str, kind: str, p: tuple[float, float, float], size: tuple[float, float, float],
         extra: str) -> str:
    return (f'      <{kind} name="{name}">\n'
            f'        <pose>{_xyz(*p)} 0 0 0</pose>\n'
            f'        <geometry><box><size>{_xyz(*size)}</size></box></geometry>\n'
            f'{extra}'
            f'      </{kind}>\n')


def _material(rgba: str) -> str:
    return f'        <material><diffuse>{rgba}</diffuse></material>\n'


def _proximity(stiffness: float, dissipation: float, mu: float) -> str:
    return ('        <drake:proximity_properties>\n'
            f'          <drake:point_contact_stiffness>{_f(stiffness)}</drake:point_contact_stiffness>\n'
            f'          <drake:hunt_crossley_dissipation>{_f(dissipation)}</drake:hunt_crossley_dissipation>\n'
            f'          <drake:mu_static>{_f(mu)}</drake:mu_static>\n'
            f'          <drake:mu_dynamic>{_f(mu)}</drake:mu_dynamic>\n'
            '        </drake:proximity_properties>\n')


def table_sdf(scene: SceneConfig) -> str:
    """SDFormat text of the table (top, lines, legs) and its net, sized from `scene`.

    Frames: link `table` at the centre of the playing surface, x across the table, y along it,
    z up; the top is a box whose upper face is z = 0 (`table_collision`). Link `net`, welded to
    `table` at the same origin, is a thin box standing on the surface, `net_height` tall and
    2 * `net_half_length` long (`net_collision`). Lines and legs are visuals only.
    """
    check_scene(scene)
    L, W, H, T = scene.table_length, scene.table_width, scene.table_height, scene.table_thickness
    line_w, centre_w, line_t = 0.02, 0.003, 0.001   # ITTF 2.1.4 / 2.1.5: 2 cm lines, 3 mm centre
    line_z = 0.5 * line_t - 0.0003                   # lines stand 0.7 mm proud, visuals only
    white = "0.95 0.95 0.95 1"
    leg, leg_in_x, leg_in_y = 0.05, 0.10, 0.25       # our choice: 5 cm square legs, inset
    leg_h = H - T
    table_contact = _proximity(_TABLE_CONTACT["stiffness"], _TABLE_CONTACT["dissipation"],
                               _TABLE_CONTACT["mu"])
    net_contact = _proximity(_NET_CONTACT["stiffness"], _NET_CONTACT["dissipation"],
                             _NET_CONTACT["mu"])
    net_len = 2.0 * scene.net_half_length

    parts = []
    parts.append(_box("table_visual", "visual", (0, 0, -0.5 * T), (W, L, T),
                      _material("0.05 0.20 0.45 1")))
    parts.append(_box("table_collision", "collision", (0, 0, -0.5 * T), (W, L, T), table_contact))
    for i, x in enumerate((-0.5 * W + 0.5 * line_w, 0.5 * W - 0.5 * line_w)):
        parts.append(_box(f"side_line_{i}_visual", "visual", (x, 0, line_z), (line_w, L, line_t),
                          _material(white)))
    for i, y in enumerate((-0.5 * L + 0.5 * line_w, 0.5 * L - 0.5 * line_w)):
        parts.append(_box(f"end_line_{i}_visual", "visual", (0, y, line_z), (W, line_w, line_t),
                          _material(white)))
    parts.append(_box("centre_line_visual", "visual", (0, 0, line_z), (centre_w, L, line_t),
                      _material(white)))
    for i, (sx, sy) in enumerate(((-1, -1), (1, -1), (-1, 1), (1, 1))):
        x = sx * (0.5 * W - leg_in_x)
        y = sy * (0.5 * L - leg_in_y)
        parts.append(_box(f"leg_{i}_visual", "visual", (x, y, -T - 0.5 * leg_h),
                          (leg, leg, leg_h), _material("0.2 0.2 0.2 1")))
    table_link = "".join(parts)

    net_parts = [
        _box("net_visual", "visual", (0, 0, 0.5 * scene.net_height),
             (net_len, scene.net_thickness, scene.net_height), _material("0.9 0.9 0.9 0.6")),
        _box("net_collision", "collision", (0, 0, 0.5 * scene.net_height),
             (net_len, scene.net_thickness, scene.net_height), net_contact),
    ]
    for i, x in enumerate((-0.5 * net_len, 0.5 * net_len)):
        net_parts.append(
            f'      <visual name="net_post_{i}_visual">\n'
            f'        <pose>{_xyz(x, 0, 0.5 * scene.net_height)} 0 0 0</pose>\n'
            f'        <geometry><cylinder><radius>0.01</radius>'
            f'<length>{_f(scene.net_height)}</length></cylinder></geometry>\n'
            f'{_material("0.1 0.1 0.1 1")}'
            f'      </visual>\n')
    net_link = "".join(net_parts)

    return f"""<?xml version="1.0"?>
<!--
  GENERATED by tabletennis.world.models.table_sdf() from a SceneConfig; do not edit by hand.
  models/table.sdf is the text for the default SceneConfig (ITTF table and net); the loader
  generates the table for whatever SceneConfig it is given. Sources: models/README.md.
  table {_f(L)} m x {_f(W)} m, top {_f(T)} m thick, playing surface {_f(H)} m above the floor;
  net {_f(scene.net_height)} m tall, {_f(net_len)} m long, {_f(scene.net_thickness)} m thick.
-->
<sdf xmlns:drake="http://drake.mit.edu" version="1.9">
  <model name="table">
    <link name="{TABLE_BODY}">
{table_link}    </link>
    <link name="{NET_BODY}">
      <pose relative_to="{TABLE_BODY}">0 0 0 0 0 0</pose>
{net_link}    </link>
    <joint name="table_welds_to_net" type="fixed">
      <parent>{TABLE_BODY}</parent>
      <child>{NET_BODY}</child>
    </joint>
  </model>
</sdf>
"""


def default_table_sdf_path() -> Path:
    return models_dir() / "table.sdf"


def main(argv: list[str] | None = None) -> None:
    """Rewrites models/table.sdf from the default SceneConfig."""
    argparse.ArgumentParser(description=main.__doc__).parse_args(argv)
    path = default_table_sdf_path()
    path.write_text(table_sdf(SceneConfig()))
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
