"""How far the arm and the racket's blade stay from the table, for postures and for planned segments.

Measured on the model's own collision geometry (the WAM's link shapes and the blade's cylinder, from
the model files, against the table's and the net's boxes) by SceneGraph signed distances, on a plant
of its own with the blade and the links filtered from each other. The blade must keep `blade_margin`
from the table, each link `link_margin`. The IK's old check of a few frame origins missed what the
shapes themselves do: a tilted blade whose rim is 8 cm below its centre, a blade slicing the table's
corner while its lowest point is off the table, link surfaces 5 cm outside their frames' origins; in
the closed loop a return to rest drove the rim 59 mm into the table while every checked point was
clear.

`TableClearance.proximity(q)`: the least signed distance minus its margin over the arm's shapes (m;
< 0: too close; `cap` when nothing is within `cap`); `distance(q)`: the least signed distance itself
(the safety stop's measure); `violation(q)`: '' or which shape is too close; `segment_violation(
trajectory)`: the same along a planned trajectory; `lift(q)`: a nearby posture with the blade
`rise` higher and further back (a via posture for a return to rest that would otherwise sweep the
blade through the table).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.geometry import CollisionFilterDeclaration, GeometrySet
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import DiagramBuilder

from tabletennis.config import require_integer, require_nonnegative, require_positive
from tabletennis.errors import ConfigError
from tabletennis.frames import SceneConfig
from tabletennis.world.models import (add_scene, arm_joints, arm_limits,
                                      collision_geometry_ids)

#: The blade: models/racket.sdf's blade_collision cylinder (radius, length) [m]
#: (tests/planning/test_clearance.py checks both against the model file).
BLADE_RADIUS = 0.08
BLADE_THICKNESS = 0.010

@dataclass(frozen=True)
class ClearanceConfig:
    """link_margin, blade_margin [m]: how far the links' and the blade's shapes must stay from the
    table and the net in a plan; self_margin [m]: how far the blade must stay from links 1-6 (it is
    welded to link 7); samples: postures checked along a planned segment at first, sample_step
    [s]: how finely it is refined where the arm comes near an obstacle (`segment_violation`; at a
    fixed 45 ms spacing a return to rest that dipped 6 cm into the table passed); rise [m]: how much
    higher `lift` puts the blade; cap [m]: distances beyond this are not computed."""

    link_margin: float = 0.01
    blade_margin: float = 0.01
    self_margin: float = 0.01
    samples: int = 9
    sample_step: float = 0.005
    rise: float = 0.15
    cap: float = 0.25

    def __post_init__(self) -> None:
        require_nonnegative("ClearanceConfig", link_margin=self.link_margin,
                            blade_margin=self.blade_margin, self_margin=self.self_margin)
        require_positive("ClearanceConfig", rise=self.rise, sample_step=self.sample_step,
                         cap=self.cap)
        require_integer("ClearanceConfig", "samples", self.samples, 2)


class TableClearance:
    """The checks of the module docstring on a plant and SceneGraph of their own."""

    def __init__(self, config: ClearanceConfig, *, scene: SceneConfig):
        if not isinstance(config, ClearanceConfig) or not isinstance(scene, SceneConfig):
            raise ConfigError(f"TableClearance needs a ClearanceConfig and a SceneConfig, got "
                              f"{config!r}, {scene!r}")
        self.config = config
        self.scene = scene
        builder = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlant(MultibodyPlantConfig(time_step=0.0), builder)
        arm = add_scene(plant, scene, include_ball=False, include_floor=False)
        plant.Finalize()
        g = collision_geometry_ids(plant, arm)
        link7 = plant.GetCollisionGeometriesForBody(plant.GetBodyByName("wam_link_7", arm.wam))
        scene_graph.collision_filter_manager().Apply(
            CollisionFilterDeclaration().ExcludeBetween(GeometrySet(g["racket_blade"]),
                                                        GeometrySet(link7)))
        self._diagram = builder.Build()
        self.plant, self.arm = plant, arm
        self._context = plant.GetMyMutableContextFromRoot(self._diagram.CreateDefaultContext())
        self._inspector = scene_graph.model_inspector()
        self._last_pairs = None   # ((posture bytes, cap), pairs) of the posture last set (_query)
        self._blade = g["racket_blade"]
        self._obstacles = {g["table"], g["net"]}
        self.limits = arm_limits(plant, arm.wam)
        self.reach = self._reach()
        # proximity's quick path (`_least_distance`): every shape keeps the same margin (the
        # defaults), and every pair the query can return is one the margins are about.
        self._one_margin = (config.link_margin == config.blade_margin == config.self_margin
                            and len(self._pairs(np.zeros(7), 100.0))
                            == len(self._query(np.zeros(7), 100.0)))

    def _reach(self) -> np.ndarray:
        """(7,): per joint, a bound on any point of the arm's shapes' distance from that joint's
        axis: the (rigid) distances between the following joints' origins, then to the farthest
        point of the blade (its rim, 8 cm off the racket frame's centre)."""
        ctx = self._context
        self.plant.SetPositions(ctx, self.arm.wam, np.zeros(7))
        origins = [j.frame_on_child().CalcPoseInWorld(ctx).translation()
                   for j in arm_joints(self.plant, self.arm.wam)]
        centre = self.arm.racket_frame.CalcPoseInWorld(ctx).translation()
        tail = float(np.linalg.norm(centre - origins[-1])) + BLADE_RADIUS
        steps = [float(np.linalg.norm(b - a)) for a, b in zip(origins, origins[1:])] + [tail]
        return np.cumsum(steps[::-1])[::-1]

    def _query(self, q, cap: float) -> list:
        """SceneGraph's signed-distance pairs within `cap` at posture q (the links among themselves
        are filtered by the model file, the blade from link 7 here), memoised for the posture last
        set: the same posture again (an arm at rest) reuses its context and its pairs."""
        q = np.asarray(q, dtype=float)
        key = (q.tobytes(), cap)
        if self._last_pairs is not None and self._last_pairs[0] == key:
            return self._last_pairs[1]
        self._set(q)
        query = self.plant.get_geometry_query_input_port().Eval(self._context)
        raw = query.ComputeSignedDistancePairwiseClosestPoints(cap)
        self._last_pairs = (key, raw)
        return raw

    def _pairs(self, q, cap: float) -> list[tuple[float, float, object, object]]:
        """(signed distance, margin, arm shape id, other id) of each arm shape within `cap` of
        the table or the net, and of the blade within cap of a link."""
        c = self.config
        obstacles, blade = self._obstacles, self._blade
        out = []
        for pair in self._query(q, cap):
            a, b = pair.id_A, pair.id_B
            if a in obstacles:
                out.append((pair.distance, c.blade_margin if b == blade else c.link_margin, b, a))
            elif b in obstacles:
                out.append((pair.distance, c.blade_margin if a == blade else c.link_margin, a, b))
            elif a == blade or b == blade:
                out.append((pair.distance, c.self_margin, blade, b if a == blade else a))
        return out

    def _least_distance(self, q, cap: float) -> float:
        """min over the pairs within cap of their signed distance; inf if none. Every pair the
        query returns is one the margins are about (the filters leave no other), so no pair needs
        naming: each named pair costs ~12 us of Python against ~1 us for its distance alone."""
        return min((pair.distance for pair in self._query(q, cap)), default=np.inf)

    def _set(self, q) -> None:
        """Sets the posture of this object's context (every setter goes through here, so that the
        memo of the last posture's pairs, which leaves that posture set, stays true)."""
        self._last_pairs = None
        self.plant.SetPositions(self._context, self.arm.wam, q)

    def _under(self) -> float:
        """How far below the playing surface the blade's centre is while over the table's outline
        (at the posture last set; <= 0 when it is not): no contact, but reachable only through the
        table."""
        s = self.scene
        c = self.arm.racket_frame.CalcPoseInWorld(self._context).translation()
        if abs(c[0]) <= 0.5 * s.table_width and s.y_opponent_end <= c[1] <= s.y_robot_end:
            return s.table_top_z - c[2]
        return 0.0

    def proximity(self, q) -> float:
        """min over the arm's shapes of (signed distance to the table or net, or the blade's to a
        link, - its margin) [m], `cap` if none is within cap: < 0 is a violation (as is the blade
        under the table: minus its depth there)."""
        c = self.config
        if self._one_margin:   # the defaults: every shape keeps the same margin
            d = self._least_distance(q, c.cap)
            f = c.cap if d == np.inf else d - c.link_margin
        else:
            f = min((d - m for d, m, _, _ in self._pairs(q, c.cap)), default=c.cap)
        under = self._under()
        return min(f, -under) if under > 0.0 else f

    def distance(self, q, within: float | None = None) -> float:
        """The least signed distance of an arm shape to the table or the net, or of the blade to a
        link [m]; inf if none is within `within` (`cap` if None: a smaller one is quicker)."""
        cap = self.config.cap if within is None else within
        return self._least_distance(q, cap)

    def violation(self, q) -> str:
        """'' if every arm shape keeps its margin from the table and the net, and the blade from
        the links, else the closest."""
        c = self.config
        if (self._one_margin and self._least_distance(q, c.cap) >= c.link_margin
                and self._under() <= 0.0):
            return ""   # clear: no pair needs naming (the quick path of `_least_distance`)
        pairs = self._pairs(q, self.config.cap)
        under = self._under()
        if under > 0.0:
            return f"the blade is {1000 * under:.0f} mm under the table's top, over the table"
        if not pairs:
            return ""
        d, m, mine, other = min(pairs, key=lambda p: p[0] - p[1])
        if d >= m:
            return ""
        name = self._inspector.GetName
        what = (f"{name(mine)} (from the table)" if other in self._obstacles
                else f"the blade (from {name(other)})")
        where = f"{1000 * -d:.0f} mm inside" if d < 0 else f"{1000 * d:.0f} mm, inside its margin"
        return f"{what}: {where} ({1000 * m:.0f} mm)"

    def segment_violation(self, trajectory) -> str:
        """'' if `violation` holds along [t0, t1], else the first failing posture, with its time.

        Checked at `samples` postures and then, between two of them, wherever the points' motion
        could have reached the table: an interval [a, b] is clear when (f(a) + f(b) - L (b - a)) / 2
        >= 0 (f: `proximity`), with L a bound on the points' speed there (`reach` times the joint
        speeds, the largest of the trajectory's speeds sampled every few ms around the interval,
        plus 10 %); else it is halved, down to `sample_step`."""
        c = self.config
        t0, t1 = trajectory.t0, trajectory.t1
        n_dense = max(41, int(np.ceil((t1 - t0) / 0.005)) + 1)
        dense = np.linspace(t0, t1, n_dense)
        if hasattr(trajectory, "sample"):
            qd = trajectory.sample(dense)[1]
        else:
            qd = np.array([trajectory.at(float(t))[1] for t in dense])
        point_speed = 1.1 * (np.abs(qd) @ self.reach)
        h = dense[1] - dense[0]

        def f_at(t):
            return self.proximity(trajectory.at(float(t))[0])

        ts = np.linspace(t0, t1, c.samples)
        vals = [f_at(t) for t in ts]
        for t, f in zip(ts, vals):
            if f < 0.0:
                return f"{self.violation(trajectory.at(float(t))[0])} at t = {t:.3f} s"
        stack = list(zip(ts[:-1], vals[:-1], ts[1:], vals[1:]))[::-1]
        while stack:
            ta, fa, tb, fb = stack.pop()
            dt = tb - ta
            k0 = max(0, int((ta - t0) / h) - 1)
            k1 = min(n_dense, int((tb - t0) / h) + 2)
            L = float(np.max(point_speed[k0:k1]))
            if 0.5 * (fa + fb - L * dt) >= 0.0 or dt <= c.sample_step:
                continue
            tm = 0.5 * (ta + tb)
            fm = f_at(tm)
            if fm < 0.0:
                return f"{self.violation(trajectory.at(float(tm))[0])} at t = {tm:.3f} s"
            stack += [(tm, fm, tb, fb), (ta, fa, tm, fm)]
        return ""

    def lift(self, q, rise: float | None = None) -> np.ndarray:
        """A posture near q with the blade's centre `rise` higher (ClearanceConfig.rise) and as
        much further back from the table (+y): Gauss-Newton steps on the racket frame's position
        by the least joint motion (the shoulder and the elbow do most of it), the blade's
        orientation free, inside the position limits."""
        rise = self.config.rise if rise is None else rise
        q = np.asarray(q, dtype=float).copy()
        goal = self._centre(q) + np.array([0.0, rise, rise])
        for _ in range(5):
            err = goal - self._centre(q)
            if np.max(np.abs(err)) < 0.005:
                break
            self._set(q)
            J = self.plant.CalcJacobianTranslationalVelocity(
                self._context, JacobianWrtVariable.kV, self.arm.racket_frame, np.zeros(3),
                self.plant.world_frame(), self.plant.world_frame())
            dq = J.T @ np.linalg.solve(J @ J.T + 1e-6 * np.eye(3), err)
            q = np.clip(q + dq, self.limits.q_lo, self.limits.q_hi)
        return q

    def _centre(self, q) -> np.ndarray:
        self._set(np.asarray(q, dtype=float))
        return self.arm.racket_frame.CalcPoseInWorld(self._context).translation().copy()
