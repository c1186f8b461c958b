"""The ball launcher: a seeded, reproducible sequence of serves onto the robot's half.

The thesis's launcher (section 2.4.1) serves "randomly ... to the work space of the robot", so that
the ball "passes the robot's end of the table in an area of approximately 2 m x 0.75 m" (the
biomimetic player's virtual hitting plane); chapter 3 (section 3.3.3) serves "equally distributed on
an area of 1.1 m x 0.3 m" and evaluates a fixed and an oscillating launcher (Fig. 3.8). This module
reproduces those serves in our world frame W (frames.py: origin at the robot base, -y towards the
opponent, z up):

  * `LauncherConfig` says where the launcher stands, which area of the robot's end plane its serves
    cross, how far before the end line they bounce, their spin (ball/spin.py) and timing;
  * `Launcher` turns it into `Serve` records: each request (the crossing of the end plane
    y = y_robot_end and the bounce's distance before it) is solved by `ball.serve.solve_serve` with the
    scenario's ball model; measured states are replayed through replay.py.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np

from tabletennis.ball.model import BallModel, BallState
from tabletennis.ball.serve import ServeChecks, ServeSolution, solve_serve
from tabletennis.ball.spin import SpinKind, spin_vector
from tabletennis.config import require_nonnegative, require_positive
from tabletennis.errors import ConfigError, ServeError
from tabletennis.world.replay import (ReplayConfig, ReplayedState, Rejected, load_measured_states,
                                      screen_state)


# The launcher's configuration ----------------------------------------------------------------------

class ServeMode(enum.Enum):
    """Where serves go: the thesis's random and fixed/oscillating launchers, or measured states."""

    RANDOM = "random"            # uniform over the target area and the bounce range (thesis 2.4.1)
    FIXED = "fixed"              # always the area's centre (thesis Fig. 3.8a)
    OSCILLATING = "oscillating"  # sweeps the area's width sinusoidally (thesis Fig. 3.8b)
    REPLAY = "replay"            # measured ball states from a file (replay.py)


class PeriodUnit(enum.Enum):
    """Unit of the oscillating launcher's period."""

    SERVES = "serves"
    SECONDS = "seconds"


@dataclass(frozen=True)
class LauncherConfig:
    """The ball launcher. Lengths in metres, times in seconds, spin in rad/s.

    Launcher position (the MPI lab's ball gun: behind the opponent's end line, low over the table,
    on the table's centre line):
      launcher_x: x of the launch point [m] (0).
      launcher_distance: how far behind the opponent's end line [m] (0.2).
      launcher_height: height of the launch point above the playing surface [m] (0.25, within the
        gun's 0.15-0.3 m).

    Where the serves go, at the robot's end plane y = y_robot_end:
      target_center: (x [m], height above the playing surface [m]) of the target area's centre,
        (0, 0.45).
      target_size: (width along x, height along z) [m] of the area; (2.0, 0.75) is the thesis's
        biomimetic player's (section 2.4.1), chapter 3 uses (1.1, 0.3) (section 3.3.3).
      bounce_distance: (min, max) distance [m] of the bounce on the robot's half before the robot's
        end line, (0.2, 0.9). The bounce makes the launch solve square (module docstring). With the
        thesis's drag and impact coefficients a serve that bounces d before the end line crosses
        it at most about 0.9 m (d = 0.5) / 0.35 m (d = 0.8) / 0.17 m (d = 1.0) high (ball centre
        above the surface), and from a launcher at x = 0 only bounces at d >= 0.76 m reach
        x = +-1 m while staying on the table, so parts of the thesis's 2 m x 0.75 m area (its
        high outer corners) cannot be served at all: random mode redraws those (see `Launcher`);
        with the defaults about one request in five is redrawn (25 in a seeded batch of 100
        serves; 8 for the chapter-3 area).

    Modes:
      mode: ServeMode (random).
      oscillation_period, oscillation_unit: period of the oscillating launcher's sweep, in serves
        or seconds (10 serves).
      replay: ReplayConfig, required in replay mode.

    Spin (module docstring for the axes; Magnus lift is switched on for the solve and the
    prediction whenever a serve has spin):
      spin: SpinKind (none); spin_rate: rad/s (0; >= 0 for top and back spin, signed for side).

    Timing and randomness:
      start_time: launch time of the first serve [s] (0.5: lets the world settle).
      serve_interval: (min, max) time [s] between launches, drawn uniformly (2-4 s: the thesis's
        "random times"; long enough for a stroke of about 1 s and the return to rest).
      seed: seeds every random draw; the same seed gives the same serves.
      max_redraws: how many unservable random requests in a row are redrawn before the launcher
        gives up with a ServeError (50).
      checks: ServeChecks, the thresholds a solved serve must meet.
    """

    mode: ServeMode = ServeMode.RANDOM
    launcher_x: float = 0.0
    launcher_distance: float = 0.2
    launcher_height: float = 0.25
    target_center: tuple[float, float] = (0.0, 0.45)
    target_size: tuple[float, float] = (2.0, 0.75)
    bounce_distance: tuple[float, float] = (0.2, 0.9)
    oscillation_period: float = 10.0
    oscillation_unit: PeriodUnit = PeriodUnit.SERVES
    spin: SpinKind = SpinKind.NONE
    spin_rate: float = 0.0
    start_time: float = 0.5
    serve_interval: tuple[float, float] = (2.0, 4.0)
    seed: int = 0
    max_redraws: int = 50
    checks: ServeChecks = field(default_factory=ServeChecks)
    replay: ReplayConfig | None = None

    def __post_init__(self) -> None:
        owner = "LauncherConfig"
        if not math.isfinite(self.launcher_x):
            raise ConfigError(f"{owner}.launcher_x must be finite, got {self.launcher_x!r}")
        require_nonnegative(owner, launcher_distance=self.launcher_distance,
                            start_time=self.start_time)
        require_positive(owner, launcher_height=self.launcher_height,
                         oscillation_period=self.oscillation_period)
        cx, cz = self.target_center
        width, height = self.target_size
        if not (math.isfinite(cx) and math.isfinite(cz)):
            raise ConfigError(f"{owner}.target_center must be finite, got {self.target_center!r}")
        require_nonnegative(owner, **{"target_size[0] (width)": width,
                                      "target_size[1] (height)": height})
        if not cz - 0.5 * height > 0.0:
            raise ConfigError(
                f"{owner}: the target area's bottom, target_center[1] - target_size[1] / 2 = "
                f"{cz - 0.5 * height:.4f} m, must lie above the playing surface (> 0)")
        lo, hi = self.bounce_distance
        require_positive(owner, **{"bounce_distance[0]": lo, "bounce_distance[1]": hi})
        if lo > hi:
            raise ConfigError(f"{owner}.bounce_distance must be (min, max) with min <= max, "
                              f"got {self.bounce_distance!r}")
        lo, hi = self.serve_interval
        require_positive(owner, **{"serve_interval[0]": lo, "serve_interval[1]": hi})
        if lo > hi:
            raise ConfigError(f"{owner}.serve_interval must be (min, max) with min <= max, "
                              f"got {self.serve_interval!r}")
        if not math.isfinite(self.spin_rate):
            raise ConfigError(f"{owner}.spin_rate must be finite, got {self.spin_rate!r}")
        if self.spin is SpinKind.NONE and self.spin_rate != 0.0:
            raise ConfigError(f"{owner}.spin_rate is {self.spin_rate!r} rad/s but spin is 'none'; "
                              "set spin to 'top', 'back' or 'side'")
        if self.spin in (SpinKind.TOP, SpinKind.BACK) and self.spin_rate < 0.0:
            raise ConfigError(f"{owner}.spin_rate must be >= 0 for {self.spin.value}spin, got "
                              f"{self.spin_rate!r} (use the other kind for the opposite spin)")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ConfigError(f"{owner}.seed must be a non-negative integer, got {self.seed!r}")
        if (isinstance(self.max_redraws, bool) or not isinstance(self.max_redraws, int)
                or self.max_redraws < 0):
            raise ConfigError(f"{owner}.max_redraws must be a non-negative integer, got "
                              f"{self.max_redraws!r}")
        if self.mode is ServeMode.REPLAY and self.replay is None:
            raise ConfigError(f"{owner}: mode 'replay' needs a replay section (ReplayConfig) "
                              "naming the file of measured ball states")


# Serves --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Serve:
    """One serve: when the ball leaves the launcher, its state then, and where it will go.

    The world sets the ball to `launch` at `t_launch`; everything else is the reference model's
    prediction, for evaluation and tests. Frame W, SI units; arrays have shape (3,).

    Attributes
    ----------
    index : int
        0, 1, 2, ... in launch order.
    t_launch : float
        Launch time [s]; equals launch.t.
    launch : BallState
        p = p_WLaunch, v = v_WLaunch, w = w_WBall at t_launch.
    mode : ServeMode
    p_WTarget : (3,) array or None
        The requested crossing of the end plane (x, y_robot_end, z); None for replayed states.
    bounce_distance : float or None
        The requested bounce, in metres before the robot's end line; None for replayed states.
    p_WBounce, t_bounce
        The predicted (first) bounce on the robot's half.
    p_WCross, v_WCross, t_cross
        The predicted crossing of the robot's end plane y = y_robot_end.
    magnus : bool
        Whether the prediction flew the spin with Magnus lift; a world without it sees the same
        launch state land elsewhere if the serve spins.
    record_id : int, str or None
        The measured state's id (replay), else None.
    redraws : int
        Unservable random requests redrawn before this one (see Launcher.rejected).
    """

    index: int
    t_launch: float
    launch: BallState
    mode: ServeMode
    p_WTarget: np.ndarray | None
    bounce_distance: float | None
    p_WBounce: np.ndarray
    t_bounce: float
    p_WCross: np.ndarray
    v_WCross: np.ndarray
    t_cross: float
    magnus: bool
    record_id: int | str | None = None
    redraws: int = 0


class Launcher:
    """A seeded ball launcher: the reproducible sequence of `Serve` records a LauncherConfig asks for.

    Serve k is launched at start_time + (sum of k intervals drawn from serve_interval). Its target:
      * random: (x, height) uniform over the target area and the bounce distance uniform over the
        part of bounce_distance from which a straight path still bounces inside the table (a wide
        target needs a bounce far from the end line); a request that cannot be served (out of reach,
        net, table) is redrawn and reported in `rejected`, so the serves are uniform over the
        servable part of the area. More than max_redraws in a row raise ServeError;
      * fixed: the area's centre, bouncing at the middle of that bounce range;
      * oscillating: x = centre + width / 2 sin(2 pi phase), phase = k / period (serves) or
        t_launch / period (seconds), the centre's height, the middle of that bounce range; an
        unservable sweep point raises ServeError;
      * replay: the measured states in file order (or a seeded shuffle), screened with the model as
        they are reached; the unseeable ones are reported in `rejected`.

    Randomness: the launch times come from one stream of the seed (each serve's interval drawn in
    turn), each random serve's target (and its redraws) from a stream of its own, Generator([seed,
    1, k]), and the replay order from a seeded permutation. So redraws never shift the launch times,
    and serve k is the same however it is asked for: `serve(k)` alone (an evaluation's worker) or
    `serves(n)[k]` (a prefix of the same sequence).

    Serves are solved at t = 0 and shifted to their launch time (the flight is time-invariant);
    solutions are cached by request, so the fixed launcher solves once.

    Parameters
    ----------
    config : LauncherConfig
    model : BallModel
        The scenario's reference ball model (the world's table, ball constants and impact laws). The
        launcher flies its serves with it, with Magnus lift switched on if the config's serves spin
        (or, in replay mode, if ReplayConfig.magnus asks for it).
    """

    def __init__(self, config: LauncherConfig, *, model: BallModel):
        if not isinstance(config, LauncherConfig):
            raise ConfigError(f"Launcher needs a LauncherConfig, got {config!r}")
        if not isinstance(model, BallModel):
            raise ConfigError(f"Launcher needs the scenario's BallModel, got {model!r}")
        self.config = config
        self.scene = model.scene
        replaying = config.mode is ServeMode.REPLAY
        magnus = model.ball.magnus or (config.replay.magnus if replaying
                                       else config.spin is not SpinKind.NONE)
        self.model = model.variant(magnus=magnus)
        s = self.scene
        self.p_WLaunch = np.array([config.launcher_x,
                                   s.y_opponent_end - config.launcher_distance,
                                   s.table_top_z + config.launcher_height])
        if not replaying:
            self._check_geometry()
        times_seed, order_seed = np.random.SeedSequence(config.seed).spawn(2)
        self._times_rng = np.random.default_rng(times_seed)
        self._order_rng = np.random.default_rng(order_seed)
        self._serves: dict[int, Serve] = {}
        self._rejected: list[Rejected] = []
        self._times = [config.start_time]
        self._cache: dict[tuple[float, float, float], ServeSolution] = {}
        if replaying:
            self._states = load_measured_states(config.replay.path)
            self._order = (self._order_rng.permutation(len(self._states)) if config.replay.shuffle
                           else np.arange(len(self._states)))
            self._screened: dict[int, ReplayedState | Rejected] = {}
            self._cursor = 0   # next position in _order

    # Public interface --------------------------------------------------------------------------
    @property
    def rejected(self) -> list[Rejected]:
        """(id, reason) of everything not served so far: replay records the robot can never see (id
        is the record's id), or unservable random requests (id is the index of the serve that was
        redrawn)."""
        return list(self._rejected)

    def serves(self, n: int) -> list[Serve]:
        """The first n serves (computed on demand, cached).

        Raises
        ------
        ServeError
            If a serve cannot be solved, or a replay file without `cycle` has fewer than n servable
            states.
        """
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
            raise ConfigError(f"Launcher.serves(n): n must be a non-negative integer, got {n!r}")
        return [self.serve(k) for k in range(n)]

    def serve(self, k: int) -> Serve:
        """Serve k (0, 1, ...), computed on demand and cached; the same as serves(k + 1)[k]. In
        replay mode the servable states before it are screened first."""
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < 0:
            raise ConfigError(f"Launcher.serve(k): k must be a non-negative integer, got {k!r}")
        k = int(k)
        if self.config.mode is ServeMode.REPLAY:
            while len(self._serves) <= k:
                self._serves[len(self._serves)] = self._make_serve(len(self._serves))
        elif k not in self._serves:
            self._serves[k] = self._make_serve(k)
        return self._serves[k]

    def __iter__(self) -> Iterator[Serve]:
        """All serves in order; endless except for a replay without `cycle`."""
        k = 0
        while True:
            try:
                yield self.serves(k + 1)[k]
            except _Exhausted:
                return
            k += 1

    # Geometry ----------------------------------------------------------------------------------
    def _check_geometry(self) -> None:
        c, s = self.config, self.scene
        half = 0.5 * s.table_length
        lo, hi = c.bounce_distance
        m = c.checks.table_margin
        if not (m < lo and hi < half - m):
            raise ConfigError(
                f"LauncherConfig.bounce_distance {c.bounce_distance!r} m must lie inside the robot's "
                f"half, between {m} and {half - m:.4f} m before its end line (table_margin "
                f"{m} m from the end line and the net)")

    def bounce_range(self, x_target: float) -> tuple[float, float] | None:
        """The part of bounce_distance from which a serve to x_target still bounces on the table.

        The serve's horizontal path is the straight line from the launcher to (x_target,
        y_robot_end) (exact without sidespin, see `_planar_guesses`); at the bounce it must lie
        table_margin inside the side lines. Returns (min, max) in metres before the end line, or None
        if no bounce distance in the range keeps it on the table.
        """
        c, s = self.config, self.scene
        x0, y0 = self.p_WLaunch[0], self.p_WLaunch[1]
        length = s.y_robot_end - y0           # launcher -> end line along y
        a = 0.5 * s.table_width - c.checks.table_margin
        dx = x_target - x0
        if abs(dx) < 1e-12:
            if abs(x0) > a:
                return None
            f_lo, f_hi = -np.inf, np.inf
        else:
            f_lo, f_hi = sorted(((-a - x0) / dx, (a - x0) / dx))
        # Fraction f of the way along the path at the bounce: d = (1 - f) length.
        lo = max(c.bounce_distance[0], (1.0 - f_hi) * length)
        hi = min(c.bounce_distance[1], (1.0 - f_lo) * length)
        return (lo, hi) if lo <= hi else None

    # Serving -----------------------------------------------------------------------------------
    def _launch_time(self, k: int) -> float:
        """Launch time of serve k, drawn once: a serve that failed and is asked again keeps it."""
        lo, hi = self.config.serve_interval
        while len(self._times) <= k:
            self._times.append(self._times[-1] + float(self._times_rng.uniform(lo, hi)))
        return self._times[k]

    def _make_serve(self, k: int) -> Serve:
        mode = self.config.mode
        if mode is ServeMode.REPLAY:
            return self._replay_serve(k)
        t = self._launch_time(k)
        c = self.config
        cx, cz = c.target_center
        width, height = c.target_size
        if mode is ServeMode.RANDOM:
            redraws = 0
            rng = np.random.default_rng([c.seed, 1, k])   # serve k's own stream
            while True:
                u = rng.uniform(size=3)
                x = cx + (u[0] - 0.5) * width
                z = cz + (u[1] - 0.5) * height
                bounce = self.bounce_range(x)
                try:
                    if bounce is None:
                        raise ServeError(self._no_bounce_message(x, z))
                    d = bounce[0] + u[2] * (bounce[1] - bounce[0])
                    return self._solved_serve(k, t, x, z, d, redraws)
                except ServeError as e:
                    self._rejected.append(Rejected(k, str(e)))
                    redraws += 1
                    if redraws > c.max_redraws:
                        raise ServeError(
                            f"serve {k}: {redraws} random requests in a row could not be served "
                            f"(max_redraws={c.max_redraws}); is the target area {c.target_size} m "
                            f"at {c.target_center} m reachable with bounce_distance "
                            f"{c.bounce_distance} m? Last: {e}") from None
        if mode is ServeMode.FIXED:
            x = cx
        else:
            unit = t if c.oscillation_unit is PeriodUnit.SECONDS else float(k)
            phase = math.fmod(unit, c.oscillation_period) / c.oscillation_period
            x = cx + 0.5 * width * math.sin(2.0 * math.pi * phase)
        rng = self.bounce_range(x)
        if rng is None:
            raise ServeError(f"serve {k}: " + self._no_bounce_message(x, cz))
        return self._solved_serve(k, t, x, cz, 0.5 * (rng[0] + rng[1]), 0)

    def _no_bounce_message(self, x: float, z: float) -> str:
        return (f"serve to the end-plane crossing (x={x:.4f}, height {z:.4f}) m: no bounce distance "
                f"in {self.config.bounce_distance} m keeps its straight path from the launcher at "
                f"x={self.p_WLaunch[0]:.4f} m on the table")

    def _solved_serve(self, k: int, t: float, x: float, height: float, d: float,
                      redraws: int) -> Serve:
        c, s = self.config, self.scene
        z = s.table_top_z + height
        key = (x, z, d)
        sol = self._cache.get(key)   # random requests never repeat: only fixed/oscillating cache
        if sol is None:
            heading = np.array([x - self.p_WLaunch[0], s.y_robot_end - self.p_WLaunch[1]])
            w = spin_vector(c.spin, c.spin_rate, heading)
            sol = solve_serve(self.p_WLaunch, (x, z), s.y_robot_end - d, w, model=self.model,
                              checks=c.checks, t0=0.0)
            if c.mode is not ServeMode.RANDOM:
                self._cache[key] = sol
        launch = sol.launch
        return Serve(index=k, t_launch=t, launch=BallState.make(t, launch.p, launch.v, launch.w),
                     mode=c.mode, p_WTarget=np.array([x, s.y_robot_end, z]), bounce_distance=d,
                     p_WBounce=sol.p_WBounce.copy(), t_bounce=t + sol.t_bounce,
                     p_WCross=sol.p_WCross.copy(), v_WCross=sol.v_WCross.copy(),
                     t_cross=t + sol.t_cross, magnus=self.model.ball.magnus, redraws=redraws)

    def _replay_serve(self, k: int) -> Serve:
        rc = self.config.replay
        n = len(self._states)
        while True:
            if self._cursor >= n and not rc.cycle:
                raise _Exhausted(
                    f"replay of {rc.path}: only {len(self._serves)} of its {n} states can be "
                    f"served ({len(self._rejected)} rejected, see Launcher.rejected); serve {k} "
                    "was asked for (set cycle to repeat them)")
            pos = int(self._order[self._cursor % n])
            first_pass = self._cursor < n
            self._cursor += 1
            out = self._screened.get(pos)
            if out is None:
                out = screen_state(self._states[pos], self.model, start_margin=rc.start_margin,
                                   horizon=rc.horizon)
                self._screened[pos] = out
            if isinstance(out, Rejected):
                if first_pass:
                    self._rejected.append(out)
                elif len(self._rejected) == n:
                    raise _Exhausted(f"replay of {rc.path}: none of its {n} states can be served")
                continue
            t = self._launch_time(k)
            launch = out.launch
            return Serve(index=k, t_launch=t, launch=BallState.make(t, launch.p, launch.v, launch.w),
                         mode=ServeMode.REPLAY, p_WTarget=None, bounce_distance=None,
                         p_WBounce=out.p_WBounce.copy(), t_bounce=t + out.t_bounce,
                         p_WCross=out.p_WCross.copy(), v_WCross=out.v_WCross.copy(),
                         t_cross=t + out.t_cross, magnus=self.model.ball.magnus,
                         record_id=out.id)


class _Exhausted(ServeError):
    """A replay without `cycle` has no further servable state."""
