"""
The mpc_node's state machine, in plain Python (no rclpy).

:class:`Navigator` takes inputs as numpy arrays with their arrival times, runs one control
cycle per call of :meth:`Navigator.cycle` (picking the state, calling the active controller,
applying soft-hold, adaptive limits and the final clamp) and reports what to publish. The
ROS node only converts messages and parameters. Inputs may arrive on other threads than the
cycle; a lock guards them and the controller solve runs outside it.

States: IDLE (no goal) -> NAVIGATING -> ALIGNING (only with
``require_goal_heading``) -> GOAL_REACHED (holds zero until a goal, the same one
too); STOPPED holds zero and carries the reason; NO_PROGRESS (the progress checker,
:mod:`.progress`) holds zero until a goal, a new path or the way ahead clears;
YIELDING (:mod:`.yielding`): a moving obstacle's predicted crossing could not be passed
safely, so the robot waits out of its way or steps aside, then navigates again.
The goal reached is the path's last pose when the path ends away from the goal.
"""

import math
import threading
import time
from typing import Callable, Dict, List, Optional, Sequence

import numpy as np

from ..common.geometry import wrap_angle
from . import diagnostic_values
from .collision_monitor import CollisionMonitor, monitor_values, people_discs
from .controller_bank import ControllerBank
from .cycle_output import CycleOutput, CyclePlan, ERROR, NavState, WARN
from .monitors import SolveTimes
from .mpc import registry
from .mpc_node_config import MPCNodeConfig
from .navigator_inputs import NavigatorInputs
from .odom_delay import DelayCompensator
from .progress import (goal_heading_weight, goal_shift_text, reachable_goal,
                       StallMonitor)
from .safety import AdaptiveVxLimit, clamp_command, command_of, SoftHold
from .static_map_worker import StaticMapWorker
from .yielding import YieldBehaviour
from ..perception.people import PeopleTracks

# ALIGNING falls back to NAVIGATING only beyond this multiple of the position tolerance.
ALIGN_EXIT_FACTOR = 1.5


class Navigator:
    """
    State machine, safety logic and controller calls of mpc_node.

    Input methods (``on_*``) may be called from any thread; :meth:`cycle`
    from one thread at a time. Times are seconds on one monotonic clock.
    Input methods return a warning text when they drop the input, else None.
    """

    def __init__(self, config: MPCNodeConfig, controller_configs: Dict[str, object],
                 controller_factories: Optional[Dict[str, Callable]] = None):
        self._lock = threading.Lock()
        self._config = config
        self._bank = ControllerBank(controller_factories or registry.controller_factories(),
                                    controller_configs)
        self._soft_hold = SoftHold(config.soft_hold_decay, config.soft_hold_cycles)
        self._adaptive = self._new_adaptive(config, controller_configs[config.mpc_mode])
        self._solve_times = SolveTimes(config.diagnostics_window)
        self._mode = config.mpc_mode
        self._people, self._yield = PeopleTracks(config), YieldBehaviour(config)  # tracks, YIELD
        self._delay = DelayCompensator(config)  # odometry delay compensation
        self.counters = {'solves': 0, 'solve_failures': 0, 'consecutive_failures': 0,
                         'deadline_misses': 0, 'clamped_commands': 0, 'dropped_inputs': 0,
                         'stale_commands': 0, 'watchdog_stops': 0, 'rebuilds': 0,
                         'monitor_interventions': 0}
        self._monitor = CollisionMonitor(config)  # the last check of every command
        self._maps = StaticMapWorker(self._install_map)   # /map processing, off this thread
        # guarded by _lock: the inputs, and what they change
        self._inputs = NavigatorInputs(self.counters)
        self._goal_reached = False
        self._stall = StallMonitor()            # the progress checker and NO_PROGRESS
        self._generation = 0                    # bumped by every stop: see :attr:`generation`
        # cycle bookkeeping (cycle thread)
        self._was_driving = False
        self._aligning = False
        self._rebuild_announced = False
        self._rebuilding = False                # read by stall_output (another thread)

    @staticmethod
    def _new_adaptive(cfg: MPCNodeConfig, controller_cfg) -> AdaptiveVxLimit:
        return AdaptiveVxLimit(controller_cfg.vx_max, cfg.adaptive_window,
                               cfg.adaptive_fail_rate_high, cfg.adaptive_fail_rate_low,
                               cfg.adaptive_vx_shrink, cfg.adaptive_vx_grow,
                               cfg.adaptive_vx_floor_ratio)

    # ------------------------------------------------------------------ inputs (any thread)
    def on_odom(self, now: float, state6: Sequence[float], frame_id: str = '',
                child_frame_id: str = '', stamp_s: Optional[float] = None,
                measured_at: Optional[float] = None) -> Optional[str]:
        """
        Odometry: ``[px, py, yaw, vx, vy, wz]``, pose in ``frame_id``, twist in the body.

        ``stamp_s``: its header stamp on the ROS clock (for the age diagnostics);
        ``measured_at``: when it was measured, on the clock of ``now`` (default ``now``),
        which the delay compensation predicts forward from.
        """
        with self._lock:
            return self._inputs.on_odom(now, state6, frame_id, child_frame_id, stamp_s,
                                        measured_at)

    def on_path(self, now: float, path: np.ndarray, frame_id: str = '',
                dropped: int = 0) -> Optional[str]:
        """Take the planner's path, (K, 2|3) rows in ``frame_id`` (``dropped`` non-finite)."""
        with self._lock:
            return self._inputs.on_path(now, path, frame_id, dropped)

    def on_goal(self, now: float, x: float, y: float, yaw: float,
                frame_id: str = '') -> Optional[str]:
        """
        Take a new goal. Return a warning text if it is dropped.

        A goal equal to the current one is ignored while it is driven to (no warning,
        returns None); after GOAL_REACHED or NO_PROGRESS it starts a new run.
        """
        with self._lock:
            warning, new = self._inputs.on_goal(
                now, (x, y, yaw), frame_id, not self._goal_reached and not self._stall.stalled)
            if new:
                self._goal_reached = False
                self._stall.reset()
        return warning

    def cancel_goal(self) -> bool:
        """Forget the goal (back to IDLE, a new stop generation); return whether one was set."""
        with self._lock:
            had_goal, self._goal_reached = self._inputs.clear_goal(), False
            self._stall.reset()
            self._generation += 1
        return had_goal

    def on_obstacles(self, now: float, points: np.ndarray, frame_id: str,
                     source: str = 'obstacles', dropped: int = 0,
                     stamp_s: Optional[float] = None) -> Optional[str]:
        """
        Obstacle points (M, 2) or (M, 3) from ``source`` in ``frame_id``, stamped ``stamp_s``.

        The odometry frame, the robot frame (odometry ``child_frame_id``, moved with
        the current pose) and ``sensor_frame`` (through its mounting offset) are
        accepted; 3-D points outside the z band are dropped. Another frame is refused:
        the warning text is returned the first time, the diagnostics say it each cycle.
        """
        def keep(pts, odom):                    # (static points, people's points)
            return self._people.on_points(source, now, pts, odom.state[:2])
        with self._lock:
            return self._inputs.on_obstacles(now, points, frame_id, source, dropped, stamp_s,
                                             self._config, keep)

    def on_static_map(self, occupied: np.ndarray, origin_xy: Sequence[float],
                      resolution: float) -> None:
        """Take the static map (bool (H, W), row 0 up): built off-thread (static_map_worker)."""
        with self._lock:
            margin = self._people.static_margin_m
        self._maps.submit(occupied, origin_xy, resolution, margin)

    def _install_map(self, mask, request) -> float:
        with self._lock:                      # a mask of an older margin: the worker redoes it
            if request[3] == self._people.static_margin_m:
                self._people.install_static_mask(mask, request[:3])
            return self._people.static_margin_m

    def wait_static_map(self, timeout_s: Optional[float] = None) -> bool:
        """Block until the static maps given so far are in use; return whether they are."""
        return self._maps.wait(timeout_s)

    def set_moving_obstacle_config(self, config) -> None:
        """Take a new :class:`~.moving_obstacles.MovingObstacleConfig` for the people tracks."""
        with self._lock:
            rebuild = self._people.set_track_config(config, rebuild=False)
            static_map = self._people.static_map
        if rebuild:                           # a new static margin: off the caller's thread
            self._maps.submit(*static_map, config.static_margin_m)

    def on_estop(self, active: bool) -> bool:
        """
        E-stop: True stops the robot, False releases. Return whether it changed.

        True also starts a new stop :attr:`generation`, so that a cycle planned before
        it is not published after it.
        """
        with self._lock:
            changed = self._inputs.on_estop(active)
            if self._inputs.estop:
                self._generation += 1
        return changed

    def input_ages(self, now: float, wall_s: float, ros_s: float) -> Dict[str, str]:
        """Return the inputs' ages as diagnostics (:func:`.diagnostic_values.input_ages`)."""
        with self._lock:
            return self._inputs.ages(now, wall_s, ros_s)

    # ------------------------------------------------------------------ configuration
    @property
    def config(self) -> MPCNodeConfig:
        """Return the current node config."""
        return self._config

    @property
    def mode(self) -> str:
        """Return the active controller mode."""
        return self._mode

    def controller(self, mode: Optional[str] = None):
        """Return the controller of ``mode`` (default: the active one), built if needed."""
        return self._bank.get(mode or self._mode)

    def set_node_config(self, config: MPCNodeConfig) -> None:
        """Take a new node config; the mode and the limits change on the next cycle."""
        with self._lock:
            self._config = config

    def set_controller_config(self, mode: str, config) -> None:
        """Take a new controller config for ``mode`` (applied on the next cycle)."""
        self._bank.set_config(mode, config)

    def _apply_config(self) -> None:
        cfg = self._config
        self._stall.configure(cfg)
        self._people.config = self._yield.config = self._delay.config = self._monitor.config = cfg
        self._soft_hold.decay, self._soft_hold.max_cycles = (cfg.soft_hold_decay,
                                                             cfg.soft_hold_cycles)
        if cfg.diagnostics_window != self._solve_times.window:
            self._solve_times = SolveTimes(cfg.diagnostics_window)
        controller_cfg = self._bank.config(cfg.mpc_mode)
        a = self._adaptive
        if (cfg.mpc_mode != self._mode or controller_cfg.vx_max != a.ceiling
                or cfg.adaptive_window != a.window
                or (a.high, a.low, a.shrink, a.grow, a.floor_ratio) != (
                    cfg.adaptive_fail_rate_high, cfg.adaptive_fail_rate_low,
                    cfg.adaptive_vx_shrink, cfg.adaptive_vx_grow, cfg.adaptive_vx_floor_ratio)):
            self._adaptive = self._new_adaptive(cfg, controller_cfg)
        if cfg.mpc_mode != self._mode:
            self._mode = cfg.mpc_mode
            self._was_driving = False           # the new controller starts cold

    @property
    def generation(self) -> int:
        """
        Return the stop generation: a cycle whose output carries an older one is void.

        The node publishes a cycle's output only while ``out.generation`` equals this
        (checked under the lock it publishes zero from the e-stop and the watchdog with).
        """
        with self._lock:
            return self._generation

    def stall_output(self, reason: str) -> CycleOutput:
        """
        Return the zero command and ERROR status for a stalled cycle (the watchdog's).

        It starts a new stop generation, so the stalled cycle's output is void.
        """
        with self._lock:
            self._generation += 1
            generation = self._generation
        if self._rebuilding:
            reason += ' (rebuilding the controller NLP)'
        self.counters['watchdog_stops'] += 1
        values = {'mode': self._mode, 'state': NavState.STOPPED.value, 'reason': reason,
                  'success': 'false'}
        values.update({k: str(v) for k, v in self.counters.items()})
        return CycleOutput(np.zeros(3), NavState.STOPPED, reason, ERROR,
                           diagnostics=values, generation=generation)

    # ------------------------------------------------------------------ the cycle
    def waiting_for(self, now: float) -> List[str]:
        """Which inputs are missing or stale right now (for the 'waiting for inputs' log)."""
        cfg = self._config
        missing = []
        with self._lock:
            inputs = self._inputs
            if inputs.odom is None or now - inputs.odom.time > cfg.odom_timeout:
                missing.append('odom')
            if inputs.path is None or now - inputs.path_time > cfg.path_timeout:
                missing.append('path')
            if inputs.goal is None:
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
        started = time.perf_counter()
        with self._lock:
            self._apply_config()
            cfg = self._config
            plan = self._plan(now, cfg)
            plan.generation = self._generation
            if plan.state in (NavState.NAVIGATING, NavState.ALIGNING):   # one snapshot
                limits = self._bank.config(self._mode)
                plan.moving_ids, plan.moving = self._people.predictions(
                    now, limits.N, limits.dt, cfg.obstacle_timeout)
        plan.started = started
        rebuild = self._update_controllers(plan)
        if rebuild is not None:
            return rebuild
        if plan.state is not NavState.NAVIGATING:
            self._stall.checker.pause()         # only time NAVIGATING counts
        if plan.state not in (NavState.NAVIGATING, NavState.ALIGNING):
            self._was_driving = False
            self._soft_hold.clear()
            self._aligning = False
            self._yield.stop_yielding()
            return self._finish(plan, np.zeros(3))
        if plan.state is NavState.ALIGNING:
            self._was_driving = False
            self._soft_hold.clear()
            yaw_error = wrap_angle(plan.goal[2] - plan.odom.state[2])
            omega_max = self._bank.config(self._mode).omega_max
            wz = min(omega_max, max(-omega_max, cfg.align_yaw_gain * yaw_error))
            return self._finish(plan, np.array([0.0, 0.0, wz]))
        command = self._drive(now, plan, cfg, period_s)
        if self._stall.observe(now, plan.odom.state[:2], plan.state is NavState.NAVIGATING
                               and plan.prediction is not None, plan.path, plan.blocking):
            plan.prediction = None              # hold zero until released (see _plan)
            return self._hold(plan, self._stall.reason, ERROR, NavState.NO_PROGRESS)
        return self._finish(plan, command)

    def _drive(self, now: float, plan: CyclePlan, cfg: MPCNodeConfig, period_s) -> np.ndarray:
        """NAVIGATING: solve with the moving obstacles' predictions, or YIELD to them."""
        limits = self._bank.config(self._mode)
        scene = (plan.moving, plan.moving_ids, cfg.robot_radius, (self._adaptive.value,
                 limits.vy_max, limits.dt, limits.omega_max), plan.obstacles)
        step = self._yield.keep_yielding(now, plan.odom.state, plan.path, *scene)
        if step is None:
            command = self._solve(plan, cfg, period_s, now)
            step = self._yield.check(now, plan.odom.state, plan.path, plan.result, *scene)
        if step is None:
            return command
        self._was_driving = False                   # the controller restarts cold afterwards
        self._soft_hold.clear()
        plan.state, plan.reason = NavState.YIELDING, step.reason
        return step.command

    def _update_controllers(self, plan: CyclePlan) -> Optional[CycleOutput]:
        """
        Apply queued controller configs; a rebuild is announced by one zero cycle first.

        An NLP rebuild blocks this thread for seconds (an acados code generation and
        compile: 5-20 s, more on a small ARM board), so the cycle before it publishes zero
        (STOPPED, the reason names the fields) and the next cycle rebuilds; that cycle's
        reason says ``controller rebuilt in X s`` when it is done, and the ``rebuilds``
        counter and ``rebuild_s`` diagnostics keep it (that cycle's output is void when the
        watchdog stopped the robot meanwhile).
        """
        structural = self._bank.pending_rebuilds()
        if structural and not self._rebuild_announced:
            self._rebuild_announced = True
            return self._hold(plan, 'rebuilding the controller NLP ('
                              + ', '.join(structural) + ' changed)', WARN)
        self._rebuild_announced = False
        try:
            self._rebuilding = bool(structural)
            structural = self._bank.apply_pending()
        except Exception as exc:    # a config the controller refuses: hold zero, say why
            return self._hold(plan, f'controller config refused: {exc}', ERROR)
        finally:
            self._rebuilding = False
        if structural:
            self._was_driving = False           # the rebuilt NLP starts cold
            self.counters['rebuilds'] = self._bank.rebuilds
            rebuilt = (f'controller rebuilt in {self._bank.rebuild_s:.1f} s ('
                       + ', '.join(structural) + ' changed)')
            plan.notice = '; '.join(filter(None, (rebuilt, plan.notice)))
        return None

    def _hold(self, plan: CyclePlan, reason: str, level: int,
              state: NavState = NavState.STOPPED) -> CycleOutput:
        plan.state, plan.reason, plan.level = state, reason, level
        self._was_driving = False
        self._soft_hold.clear()
        return self._finish(plan, np.zeros(3))

    def _plan(self, now: float, cfg: MPCNodeConfig) -> CyclePlan:
        """Pick this cycle's state from the inputs (called under the lock)."""
        inputs = self._inputs
        odom, goal, path = inputs.odom, inputs.goal, inputs.path
        plan = CyclePlan(NavState.IDLE, odom=odom, goal=goal, path=path, time=now)
        plan.frame_errors = inputs.obstacles.refusals()
        if odom is not None and goal is not None:   # a path planned for this goal: its end
            target, plan.goal_shift = reachable_goal(
                goal, path if inputs.path_time >= inputs.goal_time else None,
                cfg.goal_xy_tolerance, cfg.path_end_goal_max_shift)
            plan.distance_to_goal = float(math.hypot(*(target - odom.state[:2])))

        def stop(reason, level=WARN):
            plan.state, plan.reason, plan.level = NavState.STOPPED, reason, level
            return plan

        if inputs.estop:
            return stop('e-stop active')
        if goal is None:
            return plan
        if self._goal_reached:
            plan.state = NavState.GOAL_REACHED
            return plan
        if inputs.odom_invalid:
            return stop('odometry contains NaN/inf')
        if odom is None:
            return stop('no odometry received')
        if now - odom.time > cfg.odom_timeout:
            return stop(f'odometry stale ({now - odom.time:.2f} s > {cfg.odom_timeout:.2f} s)')
        if inputs.goal_frame and odom.frame_id and inputs.goal_frame != odom.frame_id:
            return stop(f'goal frame "{inputs.goal_frame}" is not the odometry frame '
                        f'"{odom.frame_id}"', ERROR)
        # goal reached / aligning
        yaw_error = abs(wrap_angle(goal[2] - odom.state[2]))
        near = plan.distance_to_goal <= cfg.goal_xy_tolerance * (
            ALIGN_EXIT_FACTOR if self._aligning else 1.0)
        if near and (not cfg.require_goal_heading or yaw_error <= cfg.goal_yaw_tolerance):
            self._goal_reached, self._aligning = True, False
            plan.state = NavState.GOAL_REACHED
            plan.notice = goal_shift_text(plan.goal_shift, cfg, reached=True)
            return plan
        aligning = near and cfg.require_goal_heading
        # inputs needed to drive
        no_path = inputs.missing_path(now, cfg.path_timeout, cfg.path_wait_timeout)
        if no_path is not None:
            return stop(no_path[0], ERROR if no_path[1] else WARN)
        if len(path) == 0:
            return stop('path is empty')
        if inputs.path_frame and odom.frame_id and inputs.path_frame != odom.frame_id:
            return stop(f'path frame "{inputs.path_frame}" is not the odometry frame '
                        f'"{odom.frame_id}"', ERROR)
        fresh = inputs.obstacles.fresh_time()
        plan.obstacle_age = (now - fresh if fresh is not None
                             else math.inf if cfg.require_obstacle_data else 0.0)
        plan.obstacles, plan.obstacle_problems = inputs.obstacles.usable(now, cfg.obstacle_timeout)
        plan.people_points = inputs.obstacles.people(now, cfg.obstacle_timeout)
        if cfg.require_obstacle_data and (fresh is None or now - fresh > cfg.obstacle_timeout):
            return stop(f'no obstacle data for over {cfg.obstacle_timeout:.2f} s ('
                        + '; '.join(plan.obstacle_problems) + ')')
        every = np.vstack([np.zeros((0, 2)) if plan.obstacles is None else plan.obstacles,
                           plan.people_points[:, :2]])    # people's points count here too
        if len(every):
            nearest = float(np.min(np.hypot(*(every - odom.state[:2]).T)))
            if nearest < cfg.robot_radius:
                return stop(f'obstacle {nearest:.2f} m from the robot centre, inside '
                            f'robot_radius {cfg.robot_radius:.2f} m', ERROR)
        plan.blocking, released = self._stall.update(path, odom.state[:2], plan.obstacles, cfg,
                                                     self._bank.config(self._mode).obs_r)
        if self._stall.stalled:
            plan.state, plan.reason, plan.level = NavState.NO_PROGRESS, self._stall.reason, ERROR
            return plan
        plan.notice = '; '.join(filter(None, (released, goal_shift_text(plan.goal_shift, cfg))))
        self._aligning = aligning
        plan.state = NavState.ALIGNING if aligning else NavState.NAVIGATING
        return plan

    def _solve(self, plan: CyclePlan, cfg: MPCNodeConfig, period_s: Optional[float],
               now: float) -> np.ndarray:
        """Call the active controller; return the raw command (soft-hold on failure)."""
        goal_yaw, goal_yaw_weight = None, 0.0
        if cfg.require_goal_heading:
            goal_yaw = float(plan.goal[2])
            goal_yaw_weight = goal_heading_weight(
                plan.distance_to_goal, cfg.goal_align_start_dist,
                float(getattr(self._bank.config(self._mode), 'Q_goal_yaw', 0.0)))
        try:
            controller = self._bank.get(self._mode)
        except Exception as exc:            # e.g. a config the controller refuses
            plan.reason, plan.level = f'{self._mode} controller unavailable: {exc}', ERROR
            self.counters['solve_failures'] += 1
            return np.zeros(3)
        plan.reason, result, ok = '', None, False
        budget_s = cfg.solve_budget_fraction * period_s if period_s is not None else None
        started = time.perf_counter()
        try:                                # a controller must not raise; never let it stop us
            if not self._was_driving:
                controller.reset()             # stale warm start after a stop or a switch
                self._was_driving = True
            controller.update_velocity_limits(vx_max=self._adaptive.value)
            state = self._delay.predict(plan.odom.state, plan.odom.measured_at, now,
                                        1e-3 * self._solve_times.percentiles((50,))[0],
                                        controller.config.tau_v, controller.config.tau_w)
            result = controller.solve(state, plan.path, plan.obstacles,
                                      goal_yaw=goal_yaw, goal_yaw_weight=goal_yaw_weight,
                                      moving_obstacles=plan.moving, budget_s=budget_s)
            x_pred = np.asarray(result.x_pred, dtype=float)
            ok = bool(result.success) and x_pred.ndim == 2 and x_pred.shape[0] >= 2 \
                and x_pred.shape[1] >= 6 and bool(np.isfinite(x_pred).all())
            if ok:                              # the plan's command (its rule checked too)
                raw = command_of(result, cfg.command_rule)
                ok = raw.shape == (3,) and bool(np.isfinite(raw).all())
            self._solve_times.add(float(result.solve_time_ms))
        except Exception as exc:
            plan.reason = f'controller raised {type(exc).__name__}: {exc}'
        solve_s = time.perf_counter() - started
        if period_s is not None and solve_s > period_s:
            self.counters['deadline_misses'] += 1
        self.counters['solves'] += 1
        plan.result = result
        # the odometry's age when the command is ready (a rebuild in this cycle counts)
        odom_age = plan.time - plan.odom.time + time.perf_counter() - plan.started
        if odom_age > cfg.odom_timeout:
            self.counters['stale_commands'] += 1
            self._adaptive.record(ok)
            self._soft_hold.clear()
            self._was_driving = False
            plan.state, plan.level = NavState.STOPPED, WARN
            plan.reason = (f'command not published: its odometry was {odom_age:.2f} s old '
                           f'when it was ready (> odom_timeout {cfg.odom_timeout:.2f} s)')
            return np.zeros(3)
        if ok:
            self.counters['consecutive_failures'] = 0
            plan.prediction = x_pred
            command = self._soft_hold.good(raw)
        else:
            self.counters['solve_failures'] += 1
            self.counters['consecutive_failures'] += 1
            command = self._soft_hold.failed()
            if not plan.reason:
                plan.reason = f'solve failed ({getattr(result, "status", "?")})'
            plan.level = WARN
        self._adaptive.record(ok)
        return command

    def _finish(self, plan: CyclePlan, command: np.ndarray) -> CycleOutput:
        if plan.notice:
            plan.reason = f'{plan.reason}; {plan.notice}' if plan.reason else plan.notice
        driving = plan.state in (NavState.NAVIGATING, NavState.ALIGNING)
        problems = plan.obstacle_problems if driving else plan.frame_errors
        if problems:            # missing or stale while driving: WARN; a frame: ERROR always
            notice = 'obstacle data: ' + '; '.join(problems)
            plan.reason = f'{plan.reason}; {notice}' if plan.reason else notice
            plan.level = max(plan.level, ERROR if plan.frame_errors else WARN)
        plan.obstacle_problems = problems
        limits = self._bank.config(self._mode)
        reverse = 0.0
        if plan.state is NavState.YIELDING:         # yielding: may step back out of the way
            reverse = self._config.yield_reverse_mps
        safe, clamped = clamp_command(command, self._adaptive.value, limits.vy_max,
                                      limits.omega_max, vx_min=-reverse,
                                      shape=getattr(limits, 'velocity_limits', 'box'))
        if clamped:
            self.counters['clamped_commands'] += 1
        safe = self._monitored(plan, safe, limits)
        out = CycleOutput(safe, plan.state, plan.reason, plan.level, plan.result,
                          plan.prediction, generation=plan.generation,
                          moving_predictions=plan.moving)
        out.diagnostics = self._diagnostics(plan, plan.result, safe)
        return out

    def _monitored(self, plan: CyclePlan, command: np.ndarray, limits) -> np.ndarray:
        """Return the collision monitor's command (collision_monitor.py) while driving."""
        if plan.odom is None or plan.state not in (NavState.NAVIGATING, NavState.ALIGNING,
                                                   NavState.YIELDING):
            return command
        discs = people_discs(plan.people_points, plan.moving, limits.N, limits.dt)
        verdict = self._monitor.check(command, plan.odom.state, plan.obstacles, discs,
                                      limits.dt, plan.obstacle_age, limits.tau_v, limits.tau_w)
        plan.monitor = verdict
        if verdict.action not in ('ok', 'off'):
            self.counters['monitor_interventions'] += 1
            plan.reason = f'{plan.reason}; {verdict.reason}' if plan.reason else verdict.reason
            plan.level = max(plan.level, WARN)
        return verdict.command

    def _diagnostics(self, plan: CyclePlan, result, command: np.ndarray) -> Dict[str, str]:
        num = diagnostic_values.number
        p50, p95 = self._solve_times.percentiles((50, 95))
        values = {
            'mode': self._mode,
            'solver': str(getattr(self._bank.built_controller(self._mode), 'solver_summary', '')),
            'state': plan.state.value,
            'reason': plan.reason,
            'success': 'true' if plan.prediction is not None else 'false',
            **diagnostic_values.solve_values(result),
            'solve_ms_p50': num(p50, '.2f'),
            'solve_ms_p95': num(p95, '.2f'),
            'vx_max_eff': num(self._adaptive.value),
            'obstacle_data': '; '.join(plan.obstacle_problems) or 'ok',
            'failure_rate': num(self._adaptive.failure_rate, '.2f'),
            'distance_to_goal_m': num(plan.distance_to_goal),
            'goal_shift_m': num(plan.goal_shift),
            'no_progress_s': num(self._stall.checker.elapsed_s, '.1f'),
            'rebuild_s': num(self._bank.rebuild_s, '.2f'),
            'cmd_vx': num(command[0]), 'cmd_vy': num(command[1]), 'cmd_wz': num(command[2]),
        }
        controller_cfg = self._bank.config(self._mode)
        if controller_cfg.cruise_speed() is not None:      # tracking: min(v_ref, vx_max)
            values['v_ref_eff'] = num(controller_cfg.cruise_speed())
        values.update({k: str(v) for k, v in self.counters.items()})
        values.update(monitor_values(plan.monitor), static_map=self._maps.status)
        values.update(self._people.diagnostics(plan.moving_ids), **self._yield.diagnostics())
        return values
