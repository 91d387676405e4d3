"""
The mpc_node's state machine, in plain Python (no rclpy).

:class:`Navigator` takes inputs as numpy arrays with their arrival times,
runs one control cycle per call of :meth:`Navigator.cycle` (picking the
state, calling the active tracker, applying soft-hold, adaptive limits and
the final clamp) and reports what to publish. The ROS node only converts
messages and parameters. Inputs may arrive on other threads than the cycle;
a lock guards them and the tracker solve runs outside it.

States: IDLE (no goal) -> NAVIGATING -> ALIGNING (only with
``require_goal_heading``) -> GOAL_REACHED (holds zero until a new goal);
STOPPED holds zero and carries the reason. YIELDING (:mod:`.people`): a moving
obstacle's predicted crossing could not be passed safely; the robot waits out of its
way or steps aside, then navigates again.
"""

from dataclasses import dataclass, field
import enum
import math
import threading
import time
from typing import Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np

from .frames import body_to_fixed
from .geometry import wrap_angle
from .mpc_node_config import MPCNodeConfig
from .odom_delay import DelayCompensator
from .people import PeopleMonitor
from .safety_filters import AdaptiveVxLimit, clamp_command, SoftHold, SolveTimes
from .tracker_bank import default_tracker_factories, TrackerBank

# A goal closer than this (position [m] and yaw [rad]) to the current one is "the same goal".
SAME_GOAL_EPS = 1e-3
# ALIGNING falls back to NAVIGATING only beyond this multiple of the position tolerance.
ALIGN_EXIT_FACTOR = 1.5

# Diagnostic levels (same values as diagnostic_msgs/DiagnosticStatus).
OK, WARN, ERROR = 0, 1, 2


class NavState(str, enum.Enum):
    """The navigation state published on ``navigation/state``."""

    IDLE = 'IDLE'
    NAVIGATING = 'NAVIGATING'
    ALIGNING = 'ALIGNING'
    GOAL_REACHED = 'GOAL_REACHED'
    STOPPED = 'STOPPED'
    YIELDING = 'YIELDING'


def goal_heading_weight(distance_to_goal: float, align_start_dist: float,
                        q_goal_yaw: float) -> float:
    """
    Return the terminal goal-heading weight w_gpsi = beta * Q_goal_yaw (spec section 4).

    beta ramps linearly from 0, ``align_start_dist`` metres from the goal, to 1 at the goal.
    """
    beta = min(1.0, max(0.0, 1.0 - distance_to_goal / align_start_dist))
    return beta * q_goal_yaw


@dataclass
class CycleOutput:
    """What one control cycle decided; the node publishes it."""

    command: np.ndarray                       # (vx, vy, wz) body frame, safe to publish
    state: NavState
    reason: str = ''                          # why STOPPED (or what went wrong)
    level: int = OK
    result: object = None                     # tracker result when a solve ran
    prediction: Optional[np.ndarray] = None   # its x_pred, when the solve succeeded
    diagnostics: Dict[str, str] = field(default_factory=dict)
    moving_predictions: Optional[np.ndarray] = None   # (n, N+1, 3) discs given to the solve


@dataclass
class _Odom:
    time: float
    state: np.ndarray                         # [px, py, yaw, vx, vy, wz]
    frame_id: str
    child_frame_id: str
    stamp: float = math.nan                   # when the state was measured (same clock)


@dataclass
class _Plan:
    """One cycle's decision before the solve."""

    state: NavState
    reason: str = ''
    level: int = OK
    odom: Optional[_Odom] = None
    path: Optional[np.ndarray] = None
    goal: Optional[np.ndarray] = None
    obstacles: Optional[np.ndarray] = None
    distance_to_goal: float = float('nan')
    result: object = None
    prediction: Optional[np.ndarray] = None
    moving: Optional[np.ndarray] = None       # predicted moving-obstacle discs (people.py)
    moving_ids: List[str] = field(default_factory=list)


class Navigator:
    """
    State machine, safety logic and tracker calls of mpc_node.

    Input methods (``on_*``) may be called from any thread; :meth:`cycle`
    from one thread at a time. Times are seconds on one monotonic clock.
    Input methods return a warning text when they drop the input, else None.
    """

    def __init__(self, config: MPCNodeConfig, tracker_configs: Dict[str, object],
                 tracker_factories: Optional[Dict[str, Callable]] = None):
        self._lock = threading.Lock()
        self._config = config
        self._bank = TrackerBank(tracker_factories or default_tracker_factories(),
                                 tracker_configs)
        self._soft_hold = SoftHold(config.soft_hold_decay, config.soft_hold_cycles)
        self._adaptive = self._new_adaptive(config, tracker_configs[config.mpc_mode])
        self._solve_times = SolveTimes(config.diagnostics_window)
        self._mode = config.mpc_mode
        self._people = PeopleMonitor(config)    # moving-obstacle prediction and YIELD
        self._delay = DelayCompensator(config)  # odometry delay compensation
        # inputs (guarded by _lock)
        self._odom: Optional[_Odom] = None
        self._odom_invalid = False
        self._path: Optional[np.ndarray] = None
        self._path_time = -math.inf
        self._path_frame = ''
        self._goal: Optional[np.ndarray] = None
        self._goal_frame = ''
        self._goal_reached = False
        self._obstacles: Dict[str, Tuple[float, np.ndarray]] = {}
        self._refused_frames = set()
        self._estop = False
        # cycle bookkeeping (cycle thread)
        self._was_driving = False
        self._aligning = False
        self._rebuild_announced = False
        self.counters = {'solves': 0, 'solve_failures': 0, 'consecutive_failures': 0,
                         'deadline_misses': 0, 'clamped_commands': 0, 'dropped_inputs': 0}

    @staticmethod
    def _new_adaptive(cfg: MPCNodeConfig, tracker_cfg) -> AdaptiveVxLimit:
        return AdaptiveVxLimit(tracker_cfg.vx_max, cfg.adaptive_window,
                               cfg.adaptive_fail_rate_high, cfg.adaptive_fail_rate_low,
                               cfg.adaptive_vx_shrink, cfg.adaptive_vx_grow,
                               cfg.adaptive_vx_floor_ratio)

    # ------------------------------------------------------------------ configuration
    @property
    def config(self) -> MPCNodeConfig:
        """Return the current node config."""
        return self._config

    @property
    def mode(self) -> str:
        """Return the active tracker mode."""
        return self._mode

    def tracker(self, mode: Optional[str] = None):
        """Return the tracker of ``mode`` (default: the active one), built if needed."""
        return self._bank.get(mode or self._mode)

    def set_node_config(self, config: MPCNodeConfig) -> None:
        """Take a new node config; the mode and the limits change on the next cycle."""
        with self._lock:
            self._config = config

    def set_tracker_config(self, mode: str, config) -> None:
        """Take a new tracker config for ``mode`` (applied on the next cycle)."""
        self._bank.set_config(mode, config)

    def _apply_config(self) -> None:
        cfg = self._config
        self._people.config = self._delay.config = cfg
        self._soft_hold.decay, self._soft_hold.max_cycles = (cfg.soft_hold_decay,
                                                             cfg.soft_hold_cycles)
        if cfg.diagnostics_window != self._solve_times.window:
            self._solve_times = SolveTimes(cfg.diagnostics_window)
        tracker_cfg = self._bank.config(cfg.mpc_mode)
        a = self._adaptive
        if (cfg.mpc_mode != self._mode or tracker_cfg.vx_max != a.ceiling
                or cfg.adaptive_window != a.window
                or (a.high, a.low, a.shrink, a.grow, a.floor_ratio) != (
                    cfg.adaptive_fail_rate_high, cfg.adaptive_fail_rate_low,
                    cfg.adaptive_vx_shrink, cfg.adaptive_vx_grow, cfg.adaptive_vx_floor_ratio)):
            self._adaptive = self._new_adaptive(cfg, tracker_cfg)
        if cfg.mpc_mode != self._mode:
            self._mode = cfg.mpc_mode
            self._was_driving = False           # the new tracker starts cold

    # ------------------------------------------------------------------ inputs
    def on_odom(self, now: float, state6: Sequence[float], frame_id: str = '',
                child_frame_id: str = '', stamp: Optional[float] = None) -> Optional[str]:
        """
        Odometry: ``[px, py, yaw, vx, vy, wz]``, pose in ``frame_id``, twist in the body.

        ``stamp``: when it was measured, on the clock of ``now`` (default: ``now``).
        """
        state = np.asarray(state6, dtype=float).reshape(6)
        with self._lock:
            if not np.isfinite(state).all():
                self._odom_invalid = True
                self.counters['dropped_inputs'] += 1
                return 'odometry contains NaN/inf: dropped, holding zero'
            self._odom_invalid = False
            self._odom = _Odom(now, state, frame_id, child_frame_id,
                               now if stamp is None else float(stamp))
        return None

    def on_path(self, now: float, path: np.ndarray, frame_id: str = '',
                dropped: int = 0) -> Optional[str]:
        """Take the planner's path, (K, 2|3) rows in ``frame_id`` (``dropped`` non-finite)."""
        path = np.asarray(path, dtype=float)
        path = path.reshape(-1, path.shape[-1]) if path.size else np.zeros((0, 3))
        path = path[np.isfinite(path).all(axis=1)] if path.size else path
        with self._lock:
            self._path, self._path_time, self._path_frame = path, now, frame_id
            if dropped:
                self.counters['dropped_inputs'] += 1
        if dropped:
            return f'path: dropped {dropped} pose(s) with NaN/inf'
        return None

    def on_goal(self, now: float, x: float, y: float, yaw: float,
                frame_id: str = '') -> Optional[str]:
        """
        Take a new goal. Return a warning text if it is dropped.

        A goal equal to the current one is ignored (no warning, returns None).
        """
        goal = np.array([x, y, yaw], dtype=float)
        with self._lock:
            if not np.isfinite(goal).all():
                self.counters['dropped_inputs'] += 1
                return 'goal contains NaN/inf: dropped'
            if (self._goal is not None and frame_id == self._goal_frame
                    and math.hypot(*(goal[:2] - self._goal[:2])) < SAME_GOAL_EPS
                    and abs(wrap_angle(goal[2] - self._goal[2])) < SAME_GOAL_EPS):
                return None
            self._goal, self._goal_frame, self._goal_reached = goal, frame_id, False
        return None

    def cancel_goal(self) -> None:
        """Forget the goal (back to IDLE)."""
        with self._lock:
            self._goal, self._goal_reached = None, False

    def on_obstacles(self, now: float, points: np.ndarray, frame_id: str,
                     source: str = 'obstacles', dropped: int = 0) -> Optional[str]:
        """
        Obstacle points (M, 2) from ``source``, in the odometry frame or the robot frame.

        Robot-frame points (``frame_id`` == odometry ``child_frame_id``) are moved into
        the odometry frame with the current pose. Another frame is refused (the warning
        text is returned the first time only).
        """
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        pts = pts[np.isfinite(pts).all(axis=1)]
        with self._lock:
            odom = self._odom
            if dropped:
                self.counters['dropped_inputs'] += 1
            if odom is None:
                return f'{source}: no odometry yet, cannot place obstacle points'
            if frame_id == odom.child_frame_id and frame_id != odom.frame_id:
                pts = body_to_fixed(pts, odom.state[:3])
            elif frame_id and frame_id != odom.frame_id:
                if (source, frame_id) in self._refused_frames:
                    return None                 # said once already
                self._refused_frames.add((source, frame_id))
                return (f'{source}: frame "{frame_id}" is neither the odometry frame '
                        f'"{odom.frame_id}" nor the robot frame "{odom.child_frame_id}": '
                        'ignored (warned once)')
            pts = self._people.on_points(source, now, pts, odom.state[:2])   # static ones
            self._obstacles[source] = (now, pts)
        if dropped:
            return f'{source}: dropped {dropped} point(s) with NaN/inf'
        return None

    def on_static_map(self, occupied: np.ndarray, origin_xy: Sequence[float],
                      resolution: float) -> None:
        """Take the static map (bool (H, W), row 0 at the bottom): never a moving obstacle."""
        with self._lock:
            self._people.set_static_map(occupied, origin_xy, resolution)

    def on_estop(self, active: bool) -> bool:
        """E-stop: True stops the robot, False releases. Return whether it changed."""
        with self._lock:
            changed, self._estop = self._estop != bool(active), bool(active)
        return changed

    # ------------------------------------------------------------------ the cycle
    def waiting_for(self, now: float) -> List[str]:
        """Which inputs are missing or stale right now (for the 'waiting for inputs' log)."""
        cfg = self._config
        missing = []
        with self._lock:
            if self._odom is None or now - self._odom.time > cfg.odom_timeout:
                missing.append('odom')
            if self._path is None or now - self._path_time > cfg.path_timeout:
                missing.append('path')
            if self._goal is None:
                missing.append('goal')
        return missing

    def cycle(self, now: float, period_s: Optional[float] = None) -> CycleOutput:
        """
        Run one control cycle at time ``now``; return the command and status to publish.

        ``period_s`` (the loop period) enables deadline-miss counting: a solve whose
        wall time exceeds the period counts as a miss.
        """
        out = self._cycle(now, period_s)
        self._delay.record(now, out.command)        # for the odometry delay compensation
        return out

    def _cycle(self, now: float, period_s: Optional[float]) -> CycleOutput:
        with self._lock:
            self._apply_config()
            cfg = self._config
            plan = self._plan(now, cfg)
        rebuild = self._update_trackers(plan)
        if rebuild is not None:
            return rebuild
        if plan.state not in (NavState.NAVIGATING, NavState.ALIGNING):
            self._was_driving = False
            self._soft_hold.clear()
            self._aligning = False
            self._people.stop_yielding()
            return self._finish(plan, np.zeros(3))
        if plan.state is NavState.ALIGNING:
            self._was_driving = False
            self._soft_hold.clear()
            yaw_error = wrap_angle(plan.goal[2] - plan.odom.state[2])
            omega_max = self._bank.config(self._mode).omega_max
            wz = min(omega_max, max(-omega_max, cfg.align_yaw_gain * yaw_error))
            return self._finish(plan, np.array([0.0, 0.0, wz]))
        return self._finish(plan, self._drive(now, plan, cfg, period_s))

    def _drive(self, now: float, plan: _Plan, cfg: MPCNodeConfig, period_s) -> np.ndarray:
        """NAVIGATING: solve with the moving obstacles' predictions, or YIELD to them."""
        limits = self._bank.config(self._mode)
        plan.moving_ids, plan.moving = self._people.predictions(now, limits.N, limits.dt)
        scene = (plan.moving, plan.moving_ids, cfg.robot_radius,
                 (self._adaptive.value, limits.vy_max, limits.dt), plan.obstacles)
        step = self._people.keep_yielding(now, plan.odom.state, plan.path, *scene)
        if step is None:
            command = self._solve(plan, cfg, period_s, now)
            step = self._people.check(now, plan.odom.state, plan.path, plan.result, *scene)
        if step is None:
            return command
        self._was_driving = False                   # the tracker restarts cold afterwards
        self._soft_hold.clear()
        plan.state, plan.reason = NavState.YIELDING, step.reason
        return step.command

    def _update_trackers(self, plan: _Plan) -> Optional[CycleOutput]:
        """
        Apply queued tracker configs; a rebuild is announced by one zero cycle first.

        An NLP rebuild blocks this thread for seconds, so the cycle before it publishes
        zero (STOPPED, the reason names the fields) and the next cycle rebuilds.
        """
        structural = self._bank.pending_rebuilds()
        if structural and not self._rebuild_announced:
            self._rebuild_announced = True
            return self._hold(plan, 'rebuilding the tracker NLP ('
                              + ', '.join(structural) + ' changed)', WARN)
        self._rebuild_announced = False
        try:
            self._bank.apply_pending()
        except Exception as exc:    # a config the tracker refuses: hold zero, say why
            return self._hold(plan, f'tracker config refused: {exc}', ERROR)
        if structural:
            self._was_driving = False           # the rebuilt NLP starts cold
        return None

    def _hold(self, plan: _Plan, reason: str, level: int) -> CycleOutput:
        plan.state, plan.reason, plan.level = NavState.STOPPED, reason, level
        self._was_driving = False
        self._soft_hold.clear()
        return self._finish(plan, np.zeros(3))

    def _plan(self, now: float, cfg: MPCNodeConfig) -> _Plan:
        """Pick this cycle's state from the inputs (called under the lock)."""
        odom, goal, path = self._odom, self._goal, self._path
        plan = _Plan(NavState.IDLE, odom=odom, goal=goal, path=path)
        if odom is not None and goal is not None:
            plan.distance_to_goal = float(math.hypot(*(goal[:2] - odom.state[:2])))

        def stop(reason, level=WARN):
            plan.state, plan.reason, plan.level = NavState.STOPPED, reason, level
            return plan

        if self._estop:
            return stop('e-stop active')
        if goal is None:
            return plan
        if self._goal_reached:
            plan.state = NavState.GOAL_REACHED
            return plan
        if self._odom_invalid:
            return stop('odometry contains NaN/inf')
        if odom is None:
            return stop('no odometry received')
        if now - odom.time > cfg.odom_timeout:
            return stop(f'odometry stale ({now - odom.time:.2f} s > {cfg.odom_timeout:.2f} s)')
        if self._goal_frame and odom.frame_id and self._goal_frame != odom.frame_id:
            return stop(f'goal frame "{self._goal_frame}" is not the odometry frame '
                        f'"{odom.frame_id}"')
        # goal reached / aligning
        yaw_error = abs(wrap_angle(goal[2] - odom.state[2]))
        near = plan.distance_to_goal <= cfg.goal_xy_tolerance * (
            ALIGN_EXIT_FACTOR if self._aligning else 1.0)
        if near and (not cfg.require_goal_heading or yaw_error <= cfg.goal_yaw_tolerance):
            self._goal_reached, self._aligning = True, False
            plan.state = NavState.GOAL_REACHED
            return plan
        aligning = near and cfg.require_goal_heading
        # inputs needed to drive
        if path is None:
            return stop('no path received')
        if now - self._path_time > cfg.path_timeout:
            return stop(f'path stale ({now - self._path_time:.2f} s > {cfg.path_timeout:.2f} s)')
        if len(path) == 0:
            return stop('path is empty')
        if self._path_frame and odom.frame_id and self._path_frame != odom.frame_id:
            return stop(f'path frame "{self._path_frame}" is not the odometry frame '
                        f'"{odom.frame_id}"')
        fresh = [t for t, _ in self._obstacles.values()]
        if cfg.require_obstacle_data and (not fresh or now - max(fresh) > cfg.obstacle_timeout):
            return stop(f'no obstacle data for over {cfg.obstacle_timeout:.2f} s')
        clouds = [pts for _, pts in self._obstacles.values() if len(pts)]
        plan.obstacles = np.vstack(clouds) if clouds else None
        if plan.obstacles is not None:
            nearest = float(np.min(np.hypot(*(plan.obstacles - odom.state[:2]).T)))
            if nearest < cfg.robot_radius:
                return stop(f'obstacle {nearest:.2f} m from the robot centre, inside '
                            f'robot_radius {cfg.robot_radius:.2f} m', ERROR)
        self._aligning = aligning
        plan.state = NavState.ALIGNING if aligning else NavState.NAVIGATING
        return plan

    def _solve(self, plan: _Plan, cfg: MPCNodeConfig, period_s: Optional[float],
               now: float) -> np.ndarray:
        """Call the active tracker; return the raw command (soft-hold on failure)."""
        goal_yaw, goal_yaw_weight = None, 0.0
        if cfg.require_goal_heading:
            goal_yaw = float(plan.goal[2])
            goal_yaw_weight = goal_heading_weight(
                plan.distance_to_goal, cfg.goal_align_start_dist,
                float(getattr(self._bank.config(self._mode), 'Q_goal_yaw', 0.0)))
        try:
            tracker = self._bank.get(self._mode)
        except Exception as exc:            # e.g. a config the tracker refuses
            plan.reason, plan.level = f'{self._mode} tracker unavailable: {exc}', ERROR
            self.counters['solve_failures'] += 1
            return np.zeros(3)
        plan.reason, result, ok = '', None, False
        started = time.perf_counter()
        try:                                # a tracker must not raise; never let it stop us
            if not self._was_driving:
                tracker.reset()             # stale warm start after a stop or a switch
                self._was_driving = True
            tracker.update_velocity_limits(vx_max=self._adaptive.value)
            state = self._delay.predict(plan.odom.state, plan.odom.stamp, now,
                                        1e-3 * self._solve_times.percentiles((50,))[0],
                                        tracker.config.tau_v, tracker.config.tau_w)
            result = tracker.solve(state, plan.path, plan.obstacles,
                                   goal_yaw=goal_yaw, goal_yaw_weight=goal_yaw_weight,
                                   moving_obstacles=plan.moving)
            x_pred = np.asarray(result.x_pred, dtype=float)
            ok = bool(result.success) and x_pred.ndim == 2 and x_pred.shape[0] >= 2 \
                and x_pred.shape[1] >= 6 and bool(np.isfinite(x_pred).all())
            self._solve_times.add(float(result.solve_time_ms))
        except Exception as exc:
            plan.reason = f'tracker raised {type(exc).__name__}: {exc}'
        if period_s is not None and time.perf_counter() - started > period_s:
            self.counters['deadline_misses'] += 1
        self.counters['solves'] += 1
        plan.result = result
        if ok:
            self.counters['consecutive_failures'] = 0
            plan.prediction = x_pred
            command = self._soft_hold.good(x_pred[1, 3:6])
        else:
            self.counters['solve_failures'] += 1
            self.counters['consecutive_failures'] += 1
            command = self._soft_hold.failed()
            if not plan.reason:
                plan.reason = f'solve failed ({getattr(result, "status", "?")})'
            plan.level = WARN
        self._adaptive.record(ok)
        return command

    def _finish(self, plan: _Plan, command: np.ndarray) -> CycleOutput:
        limits = self._bank.config(self._mode)
        reverse = 0.0
        if plan.state is NavState.YIELDING:         # people.py: may step back out of the way
            reverse = self._config.yield_reverse_mps
        safe, clamped = clamp_command(command, self._adaptive.value, limits.vy_max,
                                      limits.omega_max, vx_min=-reverse,
                                      shape=getattr(limits, 'velocity_limits', 'box'))
        if clamped:
            self.counters['clamped_commands'] += 1
        out = CycleOutput(safe, plan.state, plan.reason, plan.level, plan.result,
                          plan.prediction, moving_predictions=plan.moving)
        out.diagnostics = self._diagnostics(plan, plan.result, safe)
        return out

    def _diagnostics(self, plan: _Plan, result, command: np.ndarray) -> Dict[str, str]:
        def num(value, fmt='.3f'):
            try:
                return format(float(value), fmt)
            except (TypeError, ValueError):
                return 'nan'

        r = result
        p50, p95 = self._solve_times.percentiles((50, 95))
        values = {
            'mode': self._mode,
            'solver': str(getattr(self._bank.built_tracker(self._mode), 'solver_summary', '')),
            'state': plan.state.value,
            'reason': plan.reason,
            'success': 'true' if plan.prediction is not None else 'false',
            'status': str(getattr(r, 'status', '')) if r is not None else '',
            'solve_ms': num(getattr(r, 'solve_time_ms', None), '.2f'),
            'solve_ms_p50': num(p50, '.2f'),
            'solve_ms_p95': num(p95, '.2f'),
            'iterations': num(getattr(r, 'iterations', 0), '.0f'),
            'cost': num(getattr(r, 'cost', None), '.4g'),
            'progress_m': num(getattr(r, 'progress_m', None)),
            'contour_error_m': num(getattr(r, 'contour_error_m', None)),
            'lag_error_m': num(getattr(r, 'lag_error_m', None)),
            'vx_max_eff': num(self._adaptive.value),
            'failure_rate': num(self._adaptive.failure_rate, '.2f'),
            'distance_to_goal_m': num(plan.distance_to_goal),
            'cmd_vx': num(command[0]), 'cmd_vy': num(command[1]), 'cmd_wz': num(command[2]),
        }
        values.update({k: str(v) for k, v in self.counters.items()})
        values.update(self._people.diagnostics(plan.moving_ids))
        return values
