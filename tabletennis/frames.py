"""The world frame convention and the scene's geometry, written down once.

World frame W (thesis section 3.3.1 and Fig. 2.3):
  * origin at the robot base: the WAM's mounting plate, on the J1 axis;
  * x parallel to the net (the table's width), y along the table's long side, with -y pointing
    towards the opponent, z up (gravity is -z).

The WAM hangs from the ceiling: its base frame B has z pointing down, x pointing towards the net
(world -y) and y pointing to world -x (the robot's right as it faces the net); this is the MPI lab's
mounting (docs/reference-data.md W5.3). So R_WB has columns x_B = (0, -1, 0), y_B = (-1, 0, 0),
z_B = (0, 0, -1).

The table's playing surface lies `table_top_below_base` under the base plate (0.90 m, the MPI lab's
setup, docs/reference-data.md W5.3), its robot-side end line `table_gap` in front of the base
(0.30 m, the thesis's simulation, section 3.3.1), centred laterally (x = 0). Everything else about
the table follows the ITTF laws (docs/reference-data.md W5.1).

Poses use Drake's monogram notation: X_WB is the pose of frame B in W, p_WBall the ball's position in W.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tabletennis.config import require_nonnegative, require_positive
from tabletennis.errors import ConfigError

#: Rotation of the WAM base frame B in the world frame W (columns are B's axes in W).
R_WB = np.array([[0.0, -1.0, 0.0],
                 [-1.0, 0.0, 0.0],
                 [0.0, 0.0, -1.0]])

#: The world's up axis z_W (the normal of the table, the floor and every horizontal surface).
UP_W = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class SceneConfig:
    """Table, net, floor and their placement relative to the robot base. Units: metres.

    Defaults: ITTF laws for the table, net and ball (docs/reference-data.md W5.1); the thesis's
    simulated table distance (30 cm, section 3.3.1); the MPI lab's base height over the table
    (0.90 m, docs/reference-data.md W5.3).
    """

    table_length: float = 2.74          # ITTF 2.1.2, along y
    table_width: float = 1.525          # ITTF 2.1.2, along x
    table_height: float = 0.76          # ITTF 2.1.2: playing surface above the floor
    table_thickness: float = 0.025      # top board; only its upper face matters for play
    table_gap: float = 0.30             # horizontal distance base (J1 axis) -> robot-side end line
    table_top_below_base: float = 0.90  # base plate above the playing surface (MPI lab)
    net_height: float = 0.1525          # ITTF 2.2.3: top of the net above the playing surface
    net_overhang: float = 0.1525        # ITTF 2.2.2: net supports outside the side lines
    net_thickness: float = 0.005        # modelling choice: a thin plate

    def __post_init__(self) -> None:
        require_positive("SceneConfig", table_length=self.table_length,
                         table_width=self.table_width, table_height=self.table_height,
                         table_thickness=self.table_thickness,
                         table_top_below_base=self.table_top_below_base,
                         net_height=self.net_height, net_thickness=self.net_thickness)
        require_nonnegative("SceneConfig", table_gap=self.table_gap,
                            net_overhang=self.net_overhang)

    # Derived geometry in the world frame ---------------------------------------------------------
    @property
    def table_top_z(self) -> float:
        """z of the playing surface."""
        return -self.table_top_below_base

    @property
    def floor_z(self) -> float:
        return self.table_top_z - self.table_height

    @property
    def y_robot_end(self) -> float:
        """y of the robot-side end line (the robot's end of the table)."""
        return -self.table_gap

    @property
    def y_opponent_end(self) -> float:
        return -self.table_gap - self.table_length

    @property
    def y_net(self) -> float:
        return -self.table_gap - 0.5 * self.table_length

    @property
    def net_half_length(self) -> float:
        """Half the net's length along x (it overhangs the side lines)."""
        return 0.5 * self.table_width + self.net_overhang

    @property
    def net_top_z(self) -> float:
        return self.table_top_z + self.net_height

    @property
    def p_WTable(self) -> np.ndarray:
        """Centre of the playing surface."""
        return np.array([0.0, self.y_net, self.table_top_z])

    def on_table(self, p_W: np.ndarray, margin: float = 0.0) -> bool:
        """Whether the point's (x, y) lies over the playing surface (shrunk by `margin`)."""
        return (abs(p_W[0]) <= 0.5 * self.table_width - margin
                and self.y_opponent_end + margin <= p_W[1] <= self.y_robot_end - margin)

    def on_robot_half(self, p_W: np.ndarray, margin: float = 0.0) -> bool:
        return self.on_table(p_W, margin) and p_W[1] >= self.y_net + margin

    def on_opponent_half(self, p_W: np.ndarray, margin: float = 0.0) -> bool:
        return self.on_table(p_W, margin) and p_W[1] <= self.y_net - margin


@dataclass(frozen=True)
class HittingPlaneConfig:
    """The robot's virtual hitting plane y = y (thesis section 2.3.1, Fig. 2.3): where the predictor
    says the ball will cross and the planner meets it. Units: metres, world frame.

    y: the plane's position, between the robot's base (y = 0) and the robot-side end line
        (SceneConfig.y_robot_end = -0.30): -0.15 puts it 15 cm behind the end line, inside the arm's
        reach with the arm clear of the table (the READY posture's racket is at y = -0.07).
    x_range, z_range: the part of the plane the planner accepts: the thesis's simulated one, 2 m x
        0.75 m (section 2.4.1: the serves pass the robot's end of the table "in an area of
        approximately 2 m x 0.75 m. This area serves as the virtual hitting plane"; its real robot
        covered 1.8 m), from 5 cm above the table's top (z in the world frame; the top is at
        -0.90). It was 1.8 m x 0.7 m (x +-0.9, z up to -0.15) until biomimetic serves of seed 0
        that crossed just outside it (156 of 1000) showed 19 of 42 returnable within the limits.
    """

    y: float = -0.15
    x_range: tuple[float, float] = (-1.0, 1.0)
    z_range: tuple[float, float] = (-0.85, -0.10)

    def __post_init__(self) -> None:
        for name, (lo, hi) in (("x_range", self.x_range), ("z_range", self.z_range)):
            if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
                raise ConfigError(f"HittingPlaneConfig.{name} must be (min, max) with min < max, "
                                  f"got {(lo, hi)!r}")
        if not np.isfinite(self.y):
            raise ConfigError(f"HittingPlaneConfig.y must be finite, got {self.y!r}")

    def contains(self, p_W: np.ndarray) -> bool:
        return (self.x_range[0] <= p_W[0] <= self.x_range[1]
                and self.z_range[0] <= p_W[2] <= self.z_range[1])
