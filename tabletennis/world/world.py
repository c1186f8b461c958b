"""The simulated world: one MultibodyPlant with the WAM, racket, table, net, floor and ball.

    world = World(WorldConfig(mode=ImpactMode.EVENT))
    # players add systems to world.builder and connect them to the world's ports, then:
    world.finalize()
    world.schedule_launch(serve_state)      # a BallState whose t is the launch time
    world.advance_to(3.0)
    world.impacts                            # every impact so far (table, net, racket, floor)

Ports (the same in both impact modes):
    world.arm_actuation_input   the WAM's torque command (7 joint torques, N m), through the motors'
                                torque-speed envelope (world/actuators.py) to the plant
    world.arm_state_output      the WAM's state [q (7), v (7)]
    world.ball_state_output     the ball's true state [p_WBall, v_WBall, w_WBall] (9)
    world.plant, world.scene_graph, world.handles  for players that need more (e.g. visualisation)

The impact mode (`WorldConfig.mode`) is the one switch between the two physics:
  * EVENT: discrete plant (EventConfig.time_step), no plant contact for the ball; `events.EventEngine`
    locates each impact inside its step and applies the reference impact law at that instant.
  * COMPLIANT: continuous plant with Drake's point contact between the ball and every surface,
    integrated by an error-controlled Runge-Kutta scheme; a monitor records the impacts it sees.
In both, the ball waits parked (gravity-compensated) until its launch, and once it has bounced on the
floor it is out of play and laid to rest where it landed.
"""

from __future__ import annotations

import bisect
import math

import numpy as np
from pydrake.geometry import (AddContactMaterial, CollisionFilterDeclaration, GeometrySet,
                              ProximityProperties, Role, RoleAssign, SceneGraph)
from pydrake.multibody.plant import (AddMultibodyPlant, CoulombFriction, MultibodyPlant,
                                     MultibodyPlantConfig)
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.analysis import Simulator, SimulatorConfig, ApplySimulatorConfig
from pydrake.systems.framework import DiagramBuilder, EventStatus

from tabletennis.ball.model import BallModel, BallState, Impact
from tabletennis.errors import ConfigError, TableTennisError
from tabletennis.world.actuators import MotorLimits
from tabletennis.world.aero import BallAero, HeldBallAero, add_ball_state_readout
from tabletennis.world.config import ImpactMode, WorldConfig, outside_scene
from tabletennis.world.events import EventEngine, read_ball_state, write_ball_state
from tabletennis.world.models import ArmLimits, add_scene, arm_limits, collision_geometry_ids
from tabletennis.world.racket import BladeGeometry, blade_gap


_SETTLE_CHUNK = 0.02   # s; compliant mode checks for a ball to lay to rest this often


class World:
    """The plant, its ball physics in the configured impact mode, and the serve schedule."""

    def __init__(self, config: WorldConfig | None = None, *, builder: DiagramBuilder | None = None,
                 meshcat=None, publish_period: float = 1.0 / 60.0):
        self.config = config = config or WorldConfig()
        self.builder = builder or DiagramBuilder()
        self.event_mode = config.mode is ImpactMode.EVENT
        h = config.event.time_step if self.event_mode else 0.0
        self._half_step = 0.5 * h
        plant_config = MultibodyPlantConfig(
            time_step=h,
            contact_model="point",
            stiction_tolerance=config.compliant.stiction_tolerance,
            # Ignored by the continuous (compliant) plant.
            discrete_contact_approximation=config.event.discrete_contact_approximation,
        )
        self.plant: MultibodyPlant
        self.scene_graph: SceneGraph
        self.plant, self.scene_graph = AddMultibodyPlant(plant_config, self.builder)
        self.plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, -config.ball.gravity])
        self.handles = add_scene(self.plant, config.scene)
        self.plant.Finalize()
        self._geometry = collision_geometry_ids(self.plant, self.handles)
        self._configure_contact()
        self._filter_racket_and_links()
        inspector = self.scene_graph.model_inspector()
        blade_shape = inspector.GetShape(self._geometry["racket_blade"])
        self.blade = BladeGeometry(radius=blade_shape.radius(), thickness=blade_shape.length())
        #: The WAM's joint limits, from the model file.
        self.arm_limits: ArmLimits = arm_limits(self.plant, self.handles.wam)
        # The motors' torque-speed envelope sits between whatever commands the arm and the plant:
        # no command can turn a joint faster than its limit (world/actuators.py).
        self.motors = self.builder.AddSystem(MotorLimits(self.arm_limits.tau_max,
                                                         self.arm_limits.v_max))
        self.motors.set_name("wam_motors")
        self.builder.Connect(self.plant.get_state_output_port(self.handles.wam),
                             self.motors.GetInputPort("arm_state"))
        self.builder.Connect(self.motors.GetOutputPort("torque"),
                             self.plant.get_actuation_input_port(self.handles.wam))
        # The world's one reference ball model; everything that flies the ball in a scenario with this
        # world is handed this model (or a variant of it: the same constants).
        self.ball_model = BallModel.from_world(config, max_step=max(h, 1e-3) if h else 2e-3)

        ball_instance = self.handles.ball_body.model_instance()
        self._ball_instance = ball_instance
        # The ball's generalized velocities are [w_WB, v_WB]: its force sits 3 past their start.
        nv = self.plant.num_velocities()
        f0 = self.handles.ball_body.floating_velocities_start_in_v() + 3
        ball_state = self.plant.get_state_output_port(ball_instance)
        if self.event_mode:
            self.aero = HeldBallAero(self.builder, nv, f0, config.ball, self._half_step)
        else:
            self.aero = self.builder.AddSystem(BallAero(nv, f0, config.ball))
            self.aero.set_name("ball_aero")
            self.builder.Connect(ball_state, self.aero.get_input_port())
        self.builder.Connect(self.aero.get_output_port(),
                             self.plant.get_applied_generalized_force_input_port())
        self._ball_state_port = add_ball_state_readout(
            self.builder, ball_state, self.aero.get_output_port(), nv, f0, config.ball,
            self._half_step)

        self.visualizer = None
        if meshcat is not None:
            from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams
            params = MeshcatVisualizerParams(role=Role.kIllustration, publish_period=publish_period)
            self.visualizer = MeshcatVisualizer.AddToBuilder(self.builder, self.scene_graph,
                                                             meshcat, params)

        self.impacts: list[Impact] = []
        self.launches: list[BallState] = []
        self._pending: list[BallState] = []
        self._rest_at: np.ndarray | None = None
        self._kept: list = []
        self.diagram = None
        self._engine: EventEngine | None = None
        self.simulator: Simulator | None = None
        self.ball_held = True

    def keep_alive(self, obj) -> None:
        """Holds a Python object for the world's lifetime (e.g. a control plant that a C++ block
        added to the builder points to: pydrake does not keep it alive once the block is built in)."""
        self._kept.append(obj)

    # Ports ----------------------------------------------------------------------------------------
    @property
    def arm_actuation_input(self):
        """The arm's torque command (7) [N m]; the motors (world/actuators.py) give the plant what
        their torque-speed envelope allows of it."""
        return self.motors.GetInputPort("command")

    @property
    def arm_state_output(self):
        return self.plant.get_state_output_port(self.handles.wam)

    @property
    def ball_state_output(self):
        return self._ball_state_port

    @property
    def ball_readout_step(self) -> float:
        """The sample-and-hold step [s] of `ball_state_output`: a discrete plant's readout between its
        steps t_k < t < t_k + h already shows the state of t_k + h, so a reader off that grid stamps
        what it reads at ceil(t / h) h (the camera does). 0 for a continuous plant."""
        return 2.0 * self._half_step

    # Building -------------------------------------------------------------------------------------
    def _arm_link_geometries(self) -> list:
        out = []
        for body_index in self.plant.GetBodyIndices(self.handles.wam):
            out += self.plant.GetCollisionGeometriesForBody(self.plant.get_body(body_index))
        return out

    def _filter_racket_and_links(self) -> None:
        """The blade and the arm's links never meet in the plant (their contact would be the arm's
        own stiff collision, no part of the game): in both modes. Whether a planned motion keeps the
        blade clear of the links is the planner's to check and the evaluation's to report
        (evaluation/contacts.py), not a force the plant should invent."""
        self.scene_graph.collision_filter_manager().Apply(
            CollisionFilterDeclaration().ExcludeBetween(
                GeometrySet(self._geometry["racket_blade"]),
                GeometrySet(self._arm_link_geometries())))

    def _configure_contact(self) -> None:
        g = self._geometry
        source = self.plant.get_source_id()
        if self.event_mode:
            # The ball meets nothing in the plant: the event engine resolves its impacts.
            self.scene_graph.RemoveRole(source, g["ball"], Role.kProximity)
            return
        c = self.config.compliant
        for name, material in (("ball", c.ball), ("table", c.table), ("net", c.net),
                               ("racket_blade", c.racket), ("floor", c.floor)):
            props = ProximityProperties()
            AddContactMaterial(dissipation=material.dissipation,
                               point_stiffness=material.point_stiffness,
                               friction=CoulombFriction(material.friction, material.friction),
                               properties=props)
            self.scene_graph.AssignRole(source, g[name], props, RoleAssign.kReplace)
        # The ball meets the racket's blade, never the arm's links: the same in both modes (the event
        # engine knows only the blade), and no stiff default contact for the integrator.
        self.scene_graph.collision_filter_manager().Apply(
            CollisionFilterDeclaration().ExcludeBetween(GeometrySet(g["ball"]),
                                                        GeometrySet(self._arm_link_geometries())))

    def finalize(self, q0=None, v0=None) -> None:
        """Builds the diagram and the simulator; the arm starts at (q0, v0) (the model's zero pose if
        None), the ball parked until the first launch. The arm's state is set before the simulator's
        initialization, so that systems that read it then (the stage machine) see where it is."""
        if self.diagram is not None:
            raise TableTennisError("World.finalize() was already called")
        self.diagram = self.builder.Build()
        self.diagram.set_name("table_tennis_world")
        self.simulator = Simulator(self.diagram)
        if not self.event_mode:
            c = self.config.compliant
            ApplySimulatorConfig(SimulatorConfig(integration_scheme=c.integration_scheme,
                                                 max_step_size=c.max_step, accuracy=c.accuracy,
                                                 use_error_control=True), self.simulator)
            self._monitor = ContactMonitor(self)
            self.simulator.set_monitor(self._monitor)
        root = self.simulator.get_mutable_context()
        self.plant_context = self.plant.GetMyMutableContextFromRoot(root)
        aero_system = self.aero.source if self.event_mode else self.aero
        self._aero_context = aero_system.GetMyMutableContextFromRoot(root)
        self._start(q0, v0, None)

    def reset(self, q0=None, v0=None, before_initialize=None) -> None:
        """Back to t = 0 in the same diagram: every system's default state and parameters, the arm at
        (q0, v0), the ball parked, no impacts, launches or pending serves. before_initialize(root
        context), if given, runs just before the simulator's initialization (to set per-run
        parameters, e.g. a camera's seed). A reset world runs exactly as a newly built one."""
        self._require_finalized()
        root = self.simulator.get_mutable_context()
        root.SetTime(0.0)
        self.diagram.SetDefaultContext(root)
        self._start(q0, v0, before_initialize)

    def _start(self, q0, v0, before_initialize) -> None:
        self.impacts = []
        self.launches = []
        self._pending = []
        self._rest_at = None
        self._engine = EventEngine(self) if self.event_mode else None
        if not self.event_mode:
            self._monitor.clear()
        if q0 is not None:
            self.set_arm_state(q0, v0)
        self.park_ball()
        if before_initialize is not None:
            before_initialize(self.simulator.get_mutable_context())
        self.simulator.Initialize()

    def set_arm_state(self, q: np.ndarray, v: np.ndarray | None = None) -> None:
        """Puts the arm at joint positions q (7) [rad] with velocities v (7) [rad/s] (zero if None).

        Raises ConfigError for a wrong shape, a non-finite value, or positions beyond the model's joint
        limits (never snapped silently)."""
        self._require_finalized()
        q = np.array(q, dtype=float)
        v = np.zeros(7) if v is None else np.array(v, dtype=float)
        for name, x in (("positions", q), ("velocities", v)):
            if x.shape != (7,) or not np.all(np.isfinite(x)):
                raise ConfigError(f"arm {name} must be 7 finite numbers, got {x!r}")
        lim = self.arm_limits
        beyond = np.flatnonzero((q < lim.q_lo - 1e-9) | (q > lim.q_hi + 1e-9))
        if beyond.size:
            k = int(beyond[0])
            raise ConfigError(f"arm position q[{k}] (J{k + 1}) = {q[k]:.4f} rad is beyond its limits "
                              f"[{lim.q_lo[k]:.4f}, {lim.q_hi[k]:.4f}] rad")
        self.plant.SetPositions(self.plant_context, self.handles.wam, q)
        self.plant.SetVelocities(self.plant_context, self.handles.wam, v)

    # Ball -----------------------------------------------------------------------------------------
    def park_ball(self) -> None:
        """Holds the ball at rest (gravity-compensated) at the park position."""
        self._set_held(True)
        self.write_ball_state(BallState.make(self.time, self.config.park_position, np.zeros(3)))

    def _set_held(self, held: bool) -> None:
        self.ball_held = held
        if not self.event_mode:
            self.aero.set_hold(self._aero_context, held)
        if self._engine is not None:
            self._engine.invalidate()

    def schedule_launch(self, state: BallState) -> None:
        """Launches the ball with `state` at time state.t (>= now).

        Raises ConfigError for a non-finite time or state, a launch in the past, a ball faster than
        WorldConfig.max_ball_speed, or one that starts inside the table, the net or the floor."""
        if not isinstance(state, BallState):
            raise ConfigError(f"schedule_launch needs a BallState, got {state!r}")
        if not (math.isfinite(state.t)
                and all(a.shape == (3,) and np.all(np.isfinite(a))
                        for a in (state.p, state.v, state.w))):
            raise ConfigError(f"launch state has non-finite values or wrong shapes: {state}")
        if self.simulator is not None and state.t < self.time - 1e-9:
            raise ConfigError(f"launch time {state.t:.4f} s lies in the past (now {self.time:.4f} s)")
        speed = float(np.linalg.norm(state.v))
        if speed > self.config.max_ball_speed:
            raise ConfigError(f"launch speed {speed:.2f} m/s exceeds WorldConfig.max_ball_speed "
                              f"{self.config.max_ball_speed} m/s")
        where = outside_scene(self.config.scene, self.config.ball.radius, state.p)
        if where:
            raise ConfigError(f"launch position {np.round(state.p, 4).tolist()} m is {where}")
        bisect.insort(self._pending, state, key=lambda s: s.t)

    def _launch(self, state: BallState) -> None:
        now = self.time
        self._rest_at = None
        if now > state.t + 1e-12:   # event mode: the step grid is past the launch time
            res = self.ball_model.simulate(state, now)
            self.impacts.extend(res.impacts)
            state = res.final
        self._set_held(False)
        self.write_ball_state(BallState(now, state.p, state.v, state.w))
        self.launches.append(state)

    @property
    def time(self) -> float:
        self._require_finalized()
        return self.simulator.get_context().get_time()

    def ball_state_at_now(self) -> BallState:
        return read_ball_state(self.plant, self.plant_context, self._ball_instance,
                               self.config.ball, self._half_step, self.ball_held, self.time)

    def write_ball_state(self, state: BallState) -> None:
        write_ball_state(self.plant, self.plant_context, self._ball_instance, self.config.ball,
                         0.0 if self.ball_held else self._half_step, state)
        if self._engine is not None:
            self._engine.invalidate()

    def record_impact(self, impact: Impact) -> None:
        self.impacts.append(impact)
        if impact.surface == "floor":
            # Out of play: after this bounce the ball is laid to rest where it landed (`settle`).
            self._rest_at = impact.p.copy()

    def settle(self) -> None:
        """Lays a ball that has bounced on the floor to rest there (held), in either mode."""
        if self._rest_at is None:
            return
        p = self._rest_at.copy()
        p[2] = self.config.scene.floor_z + self.config.ball.radius + 1e-3   # just clear of it
        self._rest_at = None
        self._set_held(True)
        self.write_ball_state(BallState.make(self.time, p, np.zeros(3)))

    # Racket and arm -------------------------------------------------------------------------------
    def ball_plant_state(self) -> np.ndarray:
        """The ball's raw plant state (13): [q (qw qx qy qz x y z), v (w_WB, v_WB, staggered)]."""
        return self.plant.GetPositionsAndVelocities(self.plant_context, self._ball_instance)

    def refresh_aero(self, x: np.ndarray, steps: int) -> None:
        """Event mode: sets the held drag for the next `steps` plant steps from the ball's plant
        state x (see HeldBallAero)."""
        self.aero.refresh(self._aero_context, x, self.ball_held, steps)

    def racket_pose_now(self):
        return self.handles.racket_frame.CalcPoseInWorld(self.plant_context)

    def racket_velocity_now(self):
        return self.handles.racket_frame.CalcSpatialVelocityInWorld(self.plant_context)

    def racket_point_jacobian(self, p_WC: np.ndarray):
        """Translational Jacobian (3 x 7) of the racket point at p_WC w.r.t. the arm's velocities,
        and the inverse of the arm's mass matrix (7 x 7)."""
        plant, ctx = self.plant, self.plant_context
        frame = self.handles.racket_frame
        X_WR = frame.CalcPoseInWorld(ctx)
        p_RC = X_WR.inverse().multiply(p_WC)
        J = plant.CalcJacobianTranslationalVelocity(ctx, JacobianWrtVariable.kV, frame, p_RC,
                                                    plant.world_frame(), plant.world_frame())
        idx = self._arm_velocity_indices()
        M = plant.CalcMassMatrix(ctx)[np.ix_(idx, idx)]
        return J[:, idx], np.linalg.inv(M)

    def _arm_velocity_indices(self) -> np.ndarray:
        if not hasattr(self, "_arm_v_idx"):
            sel = np.zeros(self.plant.num_velocities())
            self.plant.SetVelocitiesInArray(self.handles.wam, np.arange(1, 8, dtype=float), sel)
            order = [int(np.flatnonzero(sel == k + 1)[0]) for k in range(7)]
            self._arm_v_idx = np.array(order)
        return self._arm_v_idx

    def apply_arm_velocity_change(self, dv: np.ndarray) -> None:
        v = self.plant.GetVelocities(self.plant_context, self.handles.wam)
        self.plant.SetVelocities(self.plant_context, self.handles.wam, v + dv)

    # Time -----------------------------------------------------------------------------------------
    def advance_to(self, t: float) -> None:
        """Simulates up to time t, launching scheduled balls on the way."""
        self._require_finalized()
        if not math.isfinite(t) or t < self.time - 1e-12:
            raise ConfigError(f"advance_to({t!r}): time must be finite and not before now "
                              f"({self.time:.4f} s)")
        while True:
            t_next = self._pending[0].t if self._pending else math.inf
            if t_next > t:
                self._advance(t)
                return
            self._advance(t_next)
            self._launch(self._pending.pop(0))

    def _advance(self, t: float) -> None:
        if t <= self.time:
            return
        if self._engine is not None:
            self._engine.advance_to(t)
            return
        # Compliant: in short chunks, so that a ball that bounced on the floor is laid to rest.
        while self.time < t:
            self.simulator.AdvanceTo(min(t, self.time + _SETTLE_CHUNK))
            self.settle()

    def _require_finalized(self) -> None:
        if self.simulator is None:
            raise TableTennisError("call World.finalize() before simulating")


class ContactMonitor:
    """Compliant mode: records the impacts Drake's contact produces, as the event engine does.

    Called after every integrator step. A contact starts when the ball's gap to a surface becomes
    negative (time and position interpolated linearly between the two steps) and ends when it becomes
    positive again; the velocities at those two moments are the impact's before and after.
    """

    def __init__(self, world: World):
        self._w = world
        self._open: dict[str, tuple] = {}
        self._last: tuple[float, np.ndarray, dict] | None = None

    def clear(self) -> None:
        """Forget any open contact (the world was reset)."""
        self._open.clear()
        self._last = None

    def _gaps(self, state: BallState) -> dict[str, tuple[float, np.ndarray]]:
        w = self._w
        out = {s: w.ball_model.gap(s, state.p) for s in ("table", "net", "floor")}
        X = w.racket_pose_now()
        g, n_R = blade_gap(X.inverse().multiply(state.p), w.blade, w.config.ball.radius)
        out["racket"] = (g, X.rotation().multiply(n_R))
        return out

    def __call__(self, root_context):
        w = self._w
        if w.ball_held:
            self._last = None
            self._open.clear()
            return EventStatus.Succeeded()
        state = w.ball_state_at_now()
        gaps = self._gaps(state)
        if self._last is not None:
            t_prev, v_prev, p_prev, gaps_prev = self._last
            for name, (g, n) in gaps.items():
                g_prev = gaps_prev[name][0]
                if name not in self._open and g < 0.0 <= g_prev:
                    s = g_prev / (g_prev - g)
                    t_c = t_prev + s * (state.t - t_prev)
                    p_c = p_prev + s * (state.p - p_prev)
                    v_c = v_prev + s * (state.v - v_prev)
                    racket = name == "racket"
                    v_s = w.racket_velocity_now().translational() if racket else np.zeros(3)
                    p_r = w.racket_pose_now().translation().copy() if racket else None
                    self._open[name] = (t_c, p_c, n, v_c, state.w.copy(), v_s, p_r)
                elif name in self._open and g >= 0.0:
                    t_c, p_c, n_c, v_c, w_c, v_s, p_r = self._open.pop(name)
                    w.record_impact(Impact(t_c, name, p_c, n_c, v_c, state.v.copy(), w_c,
                                           state.w.copy(), v_surface=v_s, p_WRacket=p_r))
        self._last = (state.t, state.v.copy(), state.p.copy(), gaps)
        return EventStatus.Succeeded()
