"""
mpc_node's control cycle, in plain Python (no rclpy): a pipeline of small stages.

:class:`Navigator` takes the inputs as numpy arrays with their arrival times (``on_*``,
any thread), runs one control cycle per :meth:`Navigator.cycle` and returns what to
publish (:class:`~.cycle_output.CycleOutput`). The ROS node only converts messages and
parameters. A cycle is:

1. **choose the state** (:class:`~.states.StateSelector`) from the inputs;
2. **one command source** for it (:mod:`.command_sources`): NAVIGATING the MPC
   (contouring or tracking), YIELDING the YIELD behaviour (:mod:`.yielding`), ALIGNING
   the in-place turn; every other state proposes zero;
3. **the filters, in order** (:mod:`.filters`): soft-hold, the clamp with the adaptive
   vx_max, the collision monitor, the e-stop. Each can only make the command safer.

Threads and locks (docs/DEVELOPING.md draws them):

- ``_lock`` (the input lock) guards the inputs and the state selector, held for a few
  assignments by the input methods and while the cycle chooses the state. A scan is
  placed and tracked outside it (``_take_in``: on the perception thread in mpc_node,
  :mod:`.perception_worker`), under the perception lock, which only scans take; the
  cycle reads the copy of the tracks that each scan publishes
  (:class:`~..perception.people.PeopleTracks`), so no input and no cycle waits on a scan.
- The stop latch (:class:`~.stops.StopLatch`: the e-stop sources, their latches and
  heartbeats) has its own lock, held for a few assignments only: :meth:`on_estop`,
  :meth:`check_stops`, :meth:`reset_estop`, :meth:`cancel_goal`'s new generation and
  :meth:`stall_output` (the watchdog's) take no other lock, so they never wait on
  perception, a solve or a controller rebuild.
- The controllers (:class:`~.controller_bank.ControllerBank`, its own lock for queued
  configs) are solved and rebuilt on the cycle thread, outside every lock.
- The static map's mask is built on its worker thread (:mod:`.static_map_worker`), which
  takes the input lock only to install it.
- Lock order: the input lock, then the stop latch's, never the other way; the perception
  lock is never held with another.
"""

import threading
import time
from typing import Callable, Collection, Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np

from ..common.stamps import measured_time
from . import diagnostic_values
from .collision_monitor import monitor_values
from .command_sources import AlignSource, MpcSource, Proposal, YieldSource
from .controller_bank import ControllerBank
from .cycle_output import CycleOutput, CyclePlan, ERROR, NavState, WARN
from .filters import EStopFilter, FILTER_ORDER, LimitFilter, MonitorFilter, SoftHoldFilter
from .mpc import registry
from .mpc_node_config import MPCNodeConfig
from .navigator_inputs import NavigatorInputs
from .obstacle_sources import ObstacleSource, ObstacleSourceConfig, resolve_sources
from .odom_delay import DelayCompensator
from .perception_worker import PerceptionWorker
from .states import StateSelector
from .static_map_worker import StaticMapWorker
from .stops import LONE_PUBLISHER, parse_stop_sources, StopLatch, StopSource
from .yielding import YieldBehaviour
from ..perception.people import PeopleTracks
from ..perception.sensor_points import place_points

DRIVING = (NavState.NAVIGATING, NavState.ALIGNING)


class Navigator:
    """
    The control cycle of mpc_node: state, command source, filters.

    Input methods (``on_*``) may be called from any thread; :meth:`cycle`
    from one thread at a time. Times are seconds on one monotonic clock.
    Input methods return a warning text when they drop the input, else None.
    """

    def __init__(self, config: MPCNodeConfig, controller_configs: Dict[str, object],
                 controller_factories: Optional[Dict[str, Callable]] = None,
                 perception_thread: bool = False,
                 on_perception_warning: Optional[Callable[[str, str], None]] = None,
                 obstacle_sources: Optional[Dict[str, ObstacleSourceConfig]] = None,
                 on_solver_warning: Optional[Callable[[object, str], None]] = None):
        self._lock = threading.Lock()             # the input lock (see the module docstring)
        self._perception_lock = threading.Lock()  # the tracks' update, one scan at a time
        self._stops = StopLatch(parse_stop_sources(config.estop_sources, config.estop_topic))
        self._config = config
        self._mode = config.mpc_mode
        self.counters = {'solves': 0, 'solve_failures': 0, 'consecutive_failures': 0,
                         'deadline_misses': 0, 'clamped_commands': 0, 'dropped_inputs': 0,
                         'stale_commands': 0, 'watchdog_stops': 0, 'rebuilds': 0,
                         'monitor_interventions': 0, 'solver_refused_answers': 0,
                         'solver_qp_failures': 0, 'solver_console_lines': 0}
        self._bank = ControllerBank(controller_factories or registry.controller_factories(),
                                    controller_configs)
        self._people = PeopleTracks(config.people, config.moving)   # the tracks, predictions
        self._maps = StaticMapWorker(self._install_map)   # /map processing, off this thread
        self._inputs = NavigatorInputs(self.counters)
        self._named_sources = dict(obstacle_sources or {})
        self._inputs.obstacles.set_sources(*resolve_sources(config, self._named_sources))
        self._states = StateSelector()
        # the command sources
        self._delay = DelayCompensator(config.delay)    # odometry delay compensation
        self._mpc = MpcSource(self._bank, self._delay, config.diagnostics_window,
                              self.counters, on_solver_warning)
        self._yield = YieldSource(YieldBehaviour(config.yielding))
        self._align = AlignSource()
        # the filters, in FILTER_ORDER
        self._limits = LimitFilter(config.adaptive, controller_configs[config.mpc_mode],
                                   config.yielding.reverse_mps, self.counters)
        self._monitor = MonitorFilter(config.collision_monitor, config.robot_radius,
                                      config.mpc_rate_hz, self.counters)
        self._soft_hold = SoftHoldFilter(config.soft_hold)
        self._filters = (self._soft_hold, self._limits, self._monitor, EStopFilter(self._stops))
        assert tuple(f.name for f in self._filters) == FILTER_ORDER
        self._rebuild_announced = False
        self._perception = (PerceptionWorker(self._take_in, on_perception_warning)
                            if perception_thread else None)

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
                dropped: int = 0, stamp_s: Optional[float] = None) -> Optional[str]:
        """
        Take the planner's path, (K, 2|3) rows in ``frame_id`` (``dropped`` non-finite).

        ``stamp_s``: its header stamp (the cycles' diagnostics name the path they used).
        """
        with self._lock:
            return self._inputs.on_path(now, path, frame_id, dropped, stamp_s)

    def on_goal(self, now: float, x: float, y: float, yaw: float,
                frame_id: str = '') -> Optional[str]:
        """
        Take a new goal. Return a warning text if it is dropped.

        A goal equal to the current one is ignored while it is driven to (no warning,
        returns None); after GOAL_REACHED or NO_PROGRESS it starts a new run.
        """
        with self._lock:
            warning, new = self._inputs.on_goal(now, (x, y, yaw), frame_id,
                                                self._states.driving_to_goal)
            if new:
                self._states.new_run()
        return warning

    def cancel_goal(self) -> bool:
        """Forget the goal (back to IDLE, a new stop generation); return whether one was set."""
        with self._lock:
            had_goal = self._inputs.clear_goal()
            self._states.new_run()
            self._stops.new_generation()
        return had_goal

    def on_obstacles(self, now: float, points: np.ndarray, frame_id: str,
                     source: str = 'obstacles', dropped: int = 0,
                     stamp_s: Optional[float] = None,
                     stamp_age_s: Optional[float] = None) -> Optional[str]:
        """
        Obstacle points (M, 2) or (M, 3) from ``source`` in ``frame_id``, stamped ``stamp_s``.

        The odometry frame, the robot frame (odometry ``child_frame_id``, moved with
        the current pose) and ``sensor_frame`` (through its mounting offset) are
        accepted; 3-D points outside the z band are dropped. Another frame is refused:
        the warning text is returned the first time, the diagnostics say it each cycle.
        ``stamp_age_s``: its stamp's age on arrival (the ROS clock's now minus the stamp):
        the scan counts as measured that long before ``now``, unless the stamp is not
        believable (:func:`~..common.stamps.measured_time`). With the perception thread,
        the scan is only handed over: its warnings go to ``on_perception_warning``.
        """
        with self._lock:
            odom, cfg = self._inputs.odom, self._config
            if dropped:
                self._inputs.count_dropped()
        if odom is None:
            return f'{source}: no odometry yet, cannot place obstacle points'
        sensor = self._inputs.obstacles.sensor(source, cfg.sensor)
        measured, stamp_problem = measured_time(now, stamp_age_s, sensor.stamp_max_delay_s)
        job = (measured, points, frame_id, source, dropped, stamp_s, odom, sensor, stamp_problem)
        if self._perception is None:
            return self._take_in(*job)
        self._perception.submit(source, job)
        return None

    def _take_in(self, now, points, frame_id, source, dropped, stamp_s, odom, sensor,
                 stamp_problem=''):
        """Place, track and store one scan (on the perception thread, or the caller's)."""
        obstacles = self._inputs.obstacles
        fixed, reason = place_points(points, frame_id, odom.frame_id, odom.child_frame_id,
                                     odom.state[:3], sensor)
        if fixed is None:
            with self._lock:
                return obstacles.refuse(source, frame_id, reason)
        with self._perception_lock:             # the tracks: one scan at a time
            static, people = self._people.on_points(source, now, fixed, odom.state[:2])
        with self._lock:
            obstacles.store(now, source, static, people, stamp_s, stamp_problem)
        return f'{source}: dropped {dropped} point(s) with NaN/inf' if dropped else None

    def close(self) -> None:
        """Stop the perception thread (scans still waiting are dropped)."""
        if self._perception is not None:
            self._perception.stop()

    def wait_perception(self, timeout_s: Optional[float] = None) -> bool:
        """Block until the scans given so far are taken in (at once without the thread)."""
        return self._perception is None or self._perception.wait_idle(timeout_s)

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

    @property
    def stop_sources(self) -> Tuple[StopSource, ...]:
        """Return the e-stop sources: ``estop_topic`` first, then ``estop_sources``."""
        return self._stops.sources

    def on_estop(self, active: bool, now: Optional[float] = None,
                 source: Optional[str] = None,
                 publishers: Collection[str] = (LONE_PUBLISHER,)) -> bool:
        """
        E-stop message of ``source`` (default ``estop_topic``): True stops, False releases.

        ``publishers``: those it may come from (one when the node knows the sender); it
        came at ``now`` (which a heartbeat source needs). Return whether the e-stop
        changed (:class:`~.stops.StopLatch`: it holds while any source or publisher holds).
        True also starts a new stop :attr:`generation`, so that a cycle planned before
        it is not published after it. It takes only the stop latch's lock: it never waits
        on perception (the input lock) or on a solve.
        """
        return self._stops.on_message(source or self._stops.sources[0].name, active, now,
                                      publishers)

    def check_stops(self, now: float) -> bool:
        """Check the heartbeat sources; return True when a silence stops the robot now."""
        return self._stops.check(now)

    def estop_holders(self, now: float) -> List[str]:
        """Name what holds the e-stop (empty when released)."""
        return self._stops.holders(now)

    def reset_estop(self, present: Mapping[str, Collection[str]]) -> List[str]:
        """Clear the latches of publishers gone or not told apart (:meth:`.StopLatch.reset`)."""
        return self._stops.reset(present)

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
        """
        Take a new node config; the mode and the limits change on the next cycle.

        A new ``moving`` (:class:`~..perception.moving_obstacles.MovingObstacleConfig`)
        reaches the existing tracks at once; a new static margin rebuilds the static map's
        mask on its worker, off the caller's thread.
        """
        rebuild = False
        with self._lock:
            if config.moving != self._config.moving:
                rebuild = self._people.set_track_config(config.moving, rebuild=False)
            self._config = config
            self._inputs.obstacles.set_sources(*resolve_sources(config, self._named_sources))
            static_map = self._people.static_map
        if rebuild:
            self._maps.submit(*static_map, config.moving.static_margin_m)

    def set_obstacle_source(self, name: str, config: ObstacleSourceConfig) -> None:
        """Take a named obstacle source's new config (its bands, timeout; next message on)."""
        with self._lock:
            if name not in self._named_sources:
                raise KeyError(f'no obstacle source {name!r}')
            self._named_sources[name] = config
            self._inputs.obstacles.set_sources(
                *resolve_sources(self._config, self._named_sources))

    @property
    def obstacle_sources(self) -> Tuple[ObstacleSource, ...]:
        """Return the obstacle sources (named, or the single-sensor shorthand's)."""
        with self._lock:
            return self._inputs.obstacles.sources

    def set_controller_config(self, mode: str, config) -> None:
        """Take a new controller config for ``mode`` (applied on the next cycle)."""
        self._bank.set_config(mode, config)

    def _apply_config(self) -> None:
        """Hand the node config to every stage (the cycle, under the input lock)."""
        cfg = self._config
        self._states.configure(cfg)
        self._people.config, self._yield.behaviour.config = cfg.people, cfg.yielding
        self._mpc.configure(cfg)
        self._monitor.configure(cfg.collision_monitor, cfg.robot_radius, cfg.mpc_rate_hz)
        self._soft_hold.configure(cfg.soft_hold)
        mode_changed = cfg.mpc_mode != self._mode
        self._limits.configure(cfg.adaptive, self._bank.config(cfg.mpc_mode),
                               cfg.yielding.reverse_mps, mode_changed)
        if mode_changed:
            self._mode = cfg.mpc_mode
            self._mpc.restart_cold()            # the new controller starts cold

    @property
    def generation(self) -> int:
        """
        Return the stop generation: a cycle whose output carries an older one is void.

        The node publishes a cycle's output only while ``out.generation`` equals this
        (checked under the lock it publishes zero from the e-stop and the watchdog with).
        """
        return self._stops.generation

    def stall_output(self, reason: str) -> CycleOutput:
        """
        Return the zero command and ERROR status for a stalled cycle (the watchdog's).

        It starts a new stop generation, so the stalled cycle's output is void. It takes
        only the stop latch's lock.
        """
        generation = self._stops.new_generation()
        if self._stops.rebuilding:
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

    def cycle(self, now: float, period_s: Optional[float] = None, *,
              expected_solve_s: Optional[float] = None,
              sent: Optional[Sequence[float]] = None) -> CycleOutput:
        """
        Run one control cycle at time ``now``; return the command and status to publish.

        ``period_s`` (the loop period) enables deadline-miss counting: a solve whose
        wall time exceeds the period counts as a miss. An open-loop replay of a recorded
        run (``tools.replay``) gives what the robot's own run had: ``expected_solve_s``,
        the solve time its delay compensation added (the recorded median), and ``sent``,
        the command the robot got this cycle (the recorded one), which the delay
        compensation then rolls out instead of this cycle's.
        """
        started = time.perf_counter()
        self._stops.check(now)                  # the heartbeats
        with self._lock:
            self._apply_config()
            cfg = self._config
            holders = self._stops.holders(now)
            estop = 'e-stop active: ' + ', '.join(holders) if holders else ''
            plan = self._states.select(self._inputs, now, cfg, estop,
                                       self._bank.config(self._mode).obs_r)
            plan.generation, plan.estop_holders = self._stops.generation, holders
            plan.input_stamps = self._inputs.stamps()
        plan.expected_solve_s = expected_solve_s
        if plan.state in DRIVING:       # the tracks' last published copy: no lock needed
            limits = self._bank.config(self._mode)
            plan.moving_ids, plan.moving = self._people.predictions(
                now, limits.N, limits.dt, cfg.obstacle_timeout)
        plan.started = started
        out = self._finish(plan, self._propose(plan, cfg, now, period_s))
        # for the odometry delay compensation: what the robot was sent
        self._delay.record(now, out.command if sent is None else sent)
        # the cycle's time so far (mpc_node updates it when it publishes the diagnostics)
        out.diagnostics['cycle_ms'] = diagnostic_values.number(
            1e3 * (time.perf_counter() - started), '.2f')
        return out

    def _propose(self, plan: CyclePlan, cfg: MPCNodeConfig, now: float,
                 period_s: Optional[float]) -> Proposal:
        """Run the command source of the plan's state (which may change it: YIELD, a stop)."""
        if self._update_controllers(plan):
            return self._hold(plan)
        if plan.state is not NavState.NAVIGATING:
            self._states.stall.checker.pause()      # only time NAVIGATING counts
        if plan.state not in DRIVING:
            self._states.stop_aligning()
            self._yield.stop()
            return self._hold(plan)
        if plan.state is NavState.ALIGNING:
            self._mpc.restart_cold()
            return self._align.propose(plan, cfg, self._bank.config(self._mode).omega_max)
        proposal = self._drive(now, plan, cfg, period_s)
        stall = self._states.stall
        if stall.observe(now, plan.odom.state[:2], plan.state is NavState.NAVIGATING
                         and plan.prediction is not None, plan.path, plan.blocking):
            plan.prediction = None              # hold zero until released (see states.py)
            plan.state, plan.reason, plan.level = NavState.NO_PROGRESS, stall.reason, ERROR
            return self._hold(plan, proposal.solved)
        return proposal

    def _drive(self, now: float, plan: CyclePlan, cfg: MPCNodeConfig, period_s) -> Proposal:
        """NAVIGATING: solve with the moving obstacles' predictions, or YIELD to them."""
        limits = self._bank.config(self._mode)
        scene = (plan.moving, plan.moving_ids, cfg.robot_radius, (self._limits.vx_max,
                 limits.vy_max, limits.dt, limits.omega_max), plan.obstacles)
        proposal = None
        vet = self._yield_vet(plan, limits)
        step = self._yield.resume(now, plan, scene, vet)
        if step is None:
            proposal = self._mpc.propose(plan, cfg, self._mode, self._limits.vx_max,
                                         period_s, now)
            step = self._yield.after_solve(now, plan, scene, vet)
        if step is None:
            return proposal
        self._mpc.restart_cold()                    # the controller restarts cold afterwards
        plan.state, plan.reason = NavState.YIELDING, step.reason
        return Proposal(step.command, 'yield', None if proposal is None else proposal.solved)

    def _yield_vet(self, plan: CyclePlan, limits):
        """Return the monitor's verdict on a YIELDING command, clamped as the filters will."""
        if not self._monitor.monitor.config.enabled or plan.odom is None:
            return None

        def vet(command):
            safe, _ = self._limits.clamp(command, NavState.YIELDING, limits)
            return self._monitor.verdict(safe, plan, limits)
        return vet

    def _hold(self, plan: CyclePlan, solved: Optional[bool] = None) -> Proposal:
        """Zero for a state that does not drive; the MPC starts cold when it drives again."""
        self._mpc.restart_cold()
        return Proposal.hold(solved)

    def _update_controllers(self, plan: CyclePlan) -> bool:
        """
        Apply queued controller configs; return True when this cycle holds zero for it.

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
            plan.state, plan.level = NavState.STOPPED, WARN
            plan.reason = 'rebuilding the controller NLP (' + ', '.join(structural) + ' changed)'
            return True
        self._rebuild_announced = False
        try:
            self._stops.set_rebuilding(bool(structural))
            structural = self._bank.apply_pending()
        except Exception as exc:    # a config the controller refuses: hold zero, say why
            plan.state, plan.level = NavState.STOPPED, ERROR
            plan.reason = f'controller config refused: {exc}'
            return True
        finally:
            self._stops.set_rebuilding(False)
        if structural:
            self._mpc.restart_cold()            # the rebuilt NLP starts cold
            self.counters['rebuilds'] = self._bank.rebuilds
            rebuilt = (f'controller rebuilt in {self._bank.rebuild_s:.1f} s ('
                       + ', '.join(structural) + ' changed)')
            plan.notice = '; '.join(filter(None, (rebuilt, plan.notice)))
        return False

    def _finish(self, plan: CyclePlan, proposal: Proposal) -> CycleOutput:
        """Pass the proposal through the filters, in order; return the cycle's output."""
        if plan.notice:
            plan.reason = f'{plan.reason}; {plan.notice}' if plan.reason else plan.notice
        driving = plan.state in DRIVING
        problems = plan.obstacle_problems if driving else plan.frame_errors
        if problems:            # missing or stale while driving: WARN; a frame: ERROR always
            notice = 'obstacle data: ' + '; '.join(problems)
            plan.reason = f'{plan.reason}; {notice}' if plan.reason else notice
            plan.level = max(plan.level, ERROR if plan.frame_errors else WARN)
        plan.obstacle_problems = problems
        limits = self._bank.config(self._mode)
        command = proposal.command
        for stage in self._filters:
            command = stage.apply(command, proposal, plan, limits)
        out = CycleOutput(command, plan.state, plan.reason, plan.level, plan.result,
                          plan.prediction, generation=plan.generation,
                          moving_predictions=plan.moving)
        out.diagnostics = self._diagnostics(plan, plan.result, command)
        return out

    def _diagnostics(self, plan: CyclePlan, result, command: np.ndarray) -> Dict[str, str]:
        num = diagnostic_values.number
        p50, p95 = self._mpc.solve_times.percentiles((50, 95))
        adaptive = self._limits.adaptive
        values = {
            'mode': self._mode,
            'solver': str(getattr(self._bank.built_controller(self._mode), 'solver_summary', '')),
            'state': plan.state.value,
            'reason': plan.reason,
            'success': 'true' if plan.prediction is not None else 'false',
            **diagnostic_values.solve_values(result),
            'solve_ms_p50': num(p50, '.2f'),
            'solve_ms_p95': num(p95, '.2f'),
            'vx_max_eff': num(adaptive.value),
            'obstacle_data': '; '.join(plan.obstacle_problems) or 'ok',
            'failure_rate': num(adaptive.failure_rate, '.2f'),
            'distance_to_goal_m': num(plan.distance_to_goal),
            'goal_shift_m': num(plan.goal_shift),
            'no_progress_s': num(self._states.stall.checker.elapsed_s, '.1f'),
            'rebuild_s': num(self._bank.rebuild_s, '.2f'),
            'cmd_vx': num(command[0]), 'cmd_vy': num(command[1]), 'cmd_wz': num(command[2]),
            'estop_held_by': ', '.join(plan.estop_holders),
            **{f'{name}_stamp_s': num(stamp, '.6f') for name, stamp in plan.input_stamps.items()},
        }
        controller_cfg = self._bank.config(self._mode)
        if controller_cfg.cruise_speed() is not None:      # tracking: min(v_ref, vx_max)
            values['v_ref_eff'] = num(controller_cfg.cruise_speed())
        values.update({k: str(v) for k, v in self.counters.items()})
        values.update(monitor_values(plan.monitor), static_map=self._maps.status)
        values.update(self._people.diagnostics(plan.moving_ids),
                      **self._yield.behaviour.diagnostics())
        values.update({f'filter_{stage.name}': stage.last for stage in self._filters})
        if self._perception is not None:
            values.update(self._perception.diagnostics())
        return values
