"""
mpc_node: runs the MPCC (or the tracking MPC) on a robot.

A thin rclpy shell around :class:`a_star_mpc_planner.control.navigator.Navigator`:
messages become numpy arrays, parameters become config dataclasses (through
:class:`ParameterRegistry`), and each timer cycle's decision is published.
The ROS timer only wakes a dedicated control thread, which runs the solve and
publishes; the executor thread is left to the subscriptions, so they keep
flowing during a solve. (rclpy's MultiThreadedExecutor busy-waits while a
callback group is occupied: it burned a core and starved the solve of the GIL.)
"""

import functools
import signal
import sys
import threading
import time

from geometry_msgs.msg import PoseStamped, Twist, TwistStamped
from nav_msgs.msg import OccupancyGrid, Odometry, Path
import numpy as np
import rclpy
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.qos import qos_profile_sensor_data
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import LaserScan, PointCloud2
from std_msgs.msg import Bool, Empty, Header, String
from std_srvs.srv import Trigger
from visualization_msgs.msg import MarkerArray

from ..common.log_throttle import KeyedThrottle
from ..control.monitors import CycleWatchdog
from ..control.mpc.registry import MODES
from ..control.mpc_node_config import mpc_node_parameter_groups
from ..control.navigator import Navigator, NavState, WARN
from .diagnostics_publisher import NodeDiagnostics
from .markers import prediction_markers
from .messages import (array_to_path, laserscan_to_xy, occupancy_grid_cells, path_to_array,
                       pointcloud2_to_xy, stamp_seconds, yaw_from_quaternion)
from .parameter_registry import ParameterError, ParameterRegistry
from .qos import CANCEL_QOS, ESTOP_VOLATILE_QOS, LATCHED_QOS
from .transforms import OdomFrameTransforms
from ..simulation.worlds import OCCUPIED

WARN_PERIOD_S = 5.0          # throttle for repeated warnings


def _guarded(callback):
    """Wrap a callback so that an exception is logged (throttled), never raised."""
    @functools.wraps(callback)
    def run(self, *args):
        try:
            return callback(self, *args)
        except Exception as exc:   # a malformed message must not take the node down
            self._warn(callback.__name__, f'{callback.__name__}: {type(exc).__name__}: {exc}')
    return run


class MPCNode(Node):
    """Subscribes odom/path/goal/obstacles/e-stop; publishes cmd_vel, prediction, status."""

    def __init__(self, **kwargs):
        super().__init__('mpc_node', **kwargs)
        self._params = ParameterRegistry(self, mpc_node_parameter_groups())
        cfg = self._params.config('node')
        self._nav = Navigator(cfg, {m: self._params.config(m) for m in MODES})
        self._nav.set_moving_obstacle_config(self._params.config('moving'))
        for mode in (cfg.mpc_mode,) + tuple(m for m in MODES if m != cfg.mpc_mode):
            started = time.perf_counter()
            tracker = self._nav.tracker(mode)    # both cached: a mode switch is immediate
            self.get_logger().info(f'{mode} tracker ready in '
                                   f'{time.perf_counter() - started:.1f} s, solver '
                                   f'{getattr(tracker, "solver_summary", "?")}')
        self._params.on_change(self._on_params)
        self._warn = KeyedThrottle(self.get_logger(), WARN_PERIOD_S)
        self._publish_lock = threading.Lock()  # no cycle output after a stop's zero
        self._halted = False
        self._frames = ('', '')                  # odometry frame_id, child_frame_id
        self._tf = OdomFrameTransforms(self, cfg.use_tf2)

        twist_type = TwistStamped if cfg.use_twist_stamped else Twist
        self._cmd_pub = self.create_publisher(twist_type, cfg.cmd_vel_topic, 10)
        self._pred_pub = self.create_publisher(Path, cfg.predicted_path_topic, 10)
        self._marker_pub = self.create_publisher(MarkerArray, cfg.markers_topic, 10)
        self._diagnostics = NodeDiagnostics(self, cfg.diagnostics_topic, 'controller',
                                            cfg.diagnostics_aggregator_period_s)
        self._state_pub = self.create_publisher(String, cfg.state_topic, 10)

        self._inputs = [
            self.create_subscription(Odometry, cfg.odom_topic, self._on_odom,
                                     qos_profile_sensor_data),
            self.create_subscription(Path, cfg.path_topic, self._on_path, 10),
            self.create_subscription(PoseStamped, cfg.goal_topic, self._on_goal, 10),
            self.create_subscription(PointCloud2, cfg.obstacles_topic, self._on_obstacles,
                                     qos_profile_sensor_data),
            self.create_subscription(Bool, cfg.estop_topic, self._on_estop,
                                     ESTOP_VOLATILE_QOS),
            self.create_subscription(   # a volatile publisher is no error for this one
                Bool, cfg.estop_topic, self._on_estop, LATCHED_QOS,
                event_callbacks=SubscriptionEventCallbacks(incompatible_qos=lambda e: None)),
            self.create_subscription(Empty, cfg.cancel_topic, self._on_cancel, CANCEL_QOS),
        ]
        self._cancel_srv = self.create_service(Trigger, cfg.cancel_topic, self._on_cancel_call)
        if cfg.scan_topic:
            self._inputs.append(self.create_subscription(
                LaserScan, cfg.scan_topic, self._on_scan, qos_profile_sensor_data))
        if cfg.map_topic:       # latched by map_server / sim_node
            self._inputs.append(self.create_subscription(
                OccupancyGrid, cfg.map_topic, self._on_map, LATCHED_QOS))
        self._period = 1.0 / cfg.mpc_rate_hz
        self._tick = threading.Event()           # set by the timer, taken by the control thread
        self._watchdog = CycleWatchdog(self._period, cfg.watchdog_periods, time.monotonic())
        self._timer = self.create_timer(self._period, self._on_timer)
        self._control_thread = threading.Thread(target=self._control_loop, daemon=True,
                                                name='mpc_control')
        self._control_thread.start()
        self.get_logger().info(
            f'mpc_node running {cfg.mpc_mode} at {cfg.mpc_rate_hz:g} Hz; inputs: '
            + ', '.join(sorted({s.topic_name for s in self._inputs}))
            + f'; commands on {self._cmd_pub.topic_name}')

    # ------------------------------------------------------------------ inputs
    @_guarded
    def _on_odom(self, msg: Odometry):
        p, t = msg.pose.pose, msg.twist.twist
        self._frames = (msg.header.frame_id, msg.child_frame_id)
        state = [p.position.x, p.position.y, yaw_from_quaternion(p.orientation),
                 t.linear.x, t.linear.y, t.angular.z]
        now, stamp = time.monotonic(), stamp_seconds(msg.header)
        # its age on the ROS clock, moved to ours: the delay compensation predicts from there
        age = None if stamp is None else self.get_clock().now().nanoseconds * 1e-9 - stamp
        self._warn('odom', self._nav.on_odom(
            now, state, *self._frames, stamp, None if age is None or age < 0.0 else now - age))

    @_guarded
    def _on_path(self, msg: Path):
        path, dropped = path_to_array(msg)
        path, frame = self._into_odom_frame(path, msg.header.frame_id, with_yaw=True)
        self._warn('path', self._nav.on_path(time.monotonic(), path, frame, dropped))

    @_guarded
    def _on_goal(self, msg: PoseStamped):
        p = msg.pose
        goal, frame = self._into_odom_frame(np.array([[p.position.x, p.position.y,
                                                       yaw_from_quaternion(p.orientation)]]),
                                            msg.header.frame_id, with_yaw=True)
        self._warn('goal', self._nav.on_goal(time.monotonic(), *goal[0], frame))

    @_guarded
    def _on_obstacles(self, msg: PointCloud2):
        points, dropped = pointcloud2_to_xy(msg, with_z=True)
        points, frame = self._into_odom_frame(points, msg.header.frame_id)
        self._warn(('obstacles', frame), self._nav.on_obstacles(
            time.monotonic(), points, frame, 'obstacles', dropped, stamp_seconds(msg.header)))

    @_guarded
    def _on_scan(self, msg: LaserScan):
        points, frame = self._into_odom_frame(laserscan_to_xy(msg), msg.header.frame_id)
        self._warn(('scan', frame), self._nav.on_obstacles(
            time.monotonic(), points, frame, 'scan', stamp_s=stamp_seconds(msg.header)))

    @_guarded
    def _on_map(self, msg: OccupancyGrid):
        try:
            cells, origin_xy, resolution = occupancy_grid_cells(msg)
            self._nav.on_static_map(cells >= OCCUPIED, origin_xy, resolution)
        except ValueError as exc:
            self._warn('map', f'map ignored: {exc}')
            return
        if abs(yaw_from_quaternion(msg.info.origin.orientation)) > 1e-6:
            self.get_logger().warning('map origin is rotated: rotation ignored', once=True)
        self.get_logger().info(f'static map {cells.shape[1]}x{cells.shape[0]} cells in '
                               f'{msg.header.frame_id!r}: its walls are never moving obstacles')

    def _into_odom_frame(self, rows, frame_id: str, with_yaw: bool = False):
        """Return ``rows`` in the odometry frame by tf2 (with use_tf2), and their frame."""
        rows, frame, warning = self._tf.into_odom_frame(rows, frame_id, *self._frames,
                                                        with_yaw=with_yaw)
        self._warn(('tf2', frame_id), warning)
        return rows, frame

    @_guarded
    def _on_estop(self, msg: Bool):
        with self._publish_lock:              # zero at once; no older cycle's output after it
            changed = self._nav.on_estop(msg.data)
            if msg.data and not self._halted:
                self.publish_command(np.zeros(3))
        if changed:
            self.get_logger().warning('e-stop ACTIVE' if msg.data else 'e-stop released')

    @_guarded
    def _on_cancel(self, msg=None) -> bool:
        with self._publish_lock:              # zero at once; no older cycle's output after it
            had_goal = self._nav.cancel_goal()
            if not self._halted:
                self.publish_command(np.zeros(3))
        self.get_logger().info('goal cancelled: IDLE' if had_goal else 'cancel: no goal')
        return had_goal

    def _on_cancel_call(self, request, response):
        had_goal = self._on_cancel()
        response.success = had_goal is not None     # None: the cancel itself failed (logged)
        response.message = 'goal cancelled, IDLE' if had_goal else 'no goal to cancel, IDLE'
        return response

    @_guarded
    def _on_params(self, changed: set):
        if 'moving' in changed:
            self._nav.set_moving_obstacle_config(self._params.config('moving'))
        if 'node' in changed:
            self._nav.set_node_config(self._params.config('node'))
            self._watchdog.periods = self._params.config('node').watchdog_periods
        for mode in MODES:
            if mode in changed:
                self._nav.set_tracker_config(mode, self._params.config(mode))
        self.get_logger().info(f'parameters changed ({", ".join(sorted(changed))}): '
                               'effective next cycle')

    # ------------------------------------------------------------------ control cycle
    @_guarded
    def _on_timer(self):
        """Wake the control thread; zero and ERROR while its cycle is overdue (watchdog)."""
        self._tick.set()
        reason = self._watchdog.overdue(time.monotonic())
        if reason is None:
            return
        out = self._nav.stall_output(reason)
        with self._publish_lock:
            if not self._halted:
                self._publish_status(out)
        self._warn('watchdog', reason)

    def _control_loop(self):
        while True:
            self._tick.wait()
            self._tick.clear()
            if self._halted:
                return
            self._run_cycle()

    def _run_cycle(self):
        try:
            self._control_cycle()
        except Exception as exc:   # never let the loop die: hold zero and say why
            self._warn('cycle failed', f'control cycle failed: {type(exc).__name__}: {exc}')
            with self._publish_lock:
                if not self._halted:
                    self.publish_command(np.zeros(3))

    def _control_cycle(self):
        out = self._nav.cycle(time.monotonic(), self._period)
        self._watchdog.finished(time.monotonic())
        with self._publish_lock:
            if self._halted:
                return
            if out.generation != self._nav.generation:
                self._tick.set()    # planned before an e-stop or a watchdog stop: void
                return
            if out.prediction is not None:
                self._publish_prediction(out.prediction, out.result, out.moving_predictions,
                                         out.diagnostics.get('monitor_action', ''))
            self._publish_status(out)
        if out.state in (NavState.IDLE, NavState.STOPPED, NavState.NO_PROGRESS):
            missing = self._nav.waiting_for(time.monotonic())
            if missing:
                self._warn('waiting', f'waiting for inputs: {", ".join(missing)} '
                           f'({out.state.value}' + (f': {out.reason}' if out.reason else '')
                           + ')', info=True)
            elif out.reason:
                self._warn('stopped', f'{out.state.value}: {out.reason}')
        elif out.reason:
            self._warn('cycle', out.reason, info=out.state is NavState.GOAL_REACHED)

    def _publish_status(self, out):
        """Publish a cycle's command, state and diagnostics (the caller holds the lock)."""
        self.publish_command(out.command)
        self._state_pub.publish(String(data=out.state.value))
        ages = self._nav.input_ages(time.monotonic(), time.time(),
                                    self.get_clock().now().nanoseconds * 1e-9)
        level, message = out.level, out.reason or out.state.value
        if self._tf.state.startswith('unavailable') and level < WARN:
            level, message = WARN, f'tf2 {self._tf.state}'
        self._diagnostics.publish(level, message, {**out.diagnostics, **ages,   # last: the
                                                   'tf2': self._tf.state})   # cycle's summary

    def publish_command(self, command):
        """Publish (vx, vy, wz) on cmd_vel as Twist or TwistStamped."""
        twist = Twist()
        twist.linear.x, twist.linear.y, twist.angular.z = (float(v) for v in command)
        if self._cmd_pub.msg_type is TwistStamped:
            header = Header(stamp=self.get_clock().now().to_msg(), frame_id=self._frames[1])
            self._cmd_pub.publish(TwistStamped(header=header, twist=twist))
        else:
            self._cmd_pub.publish(twist)

    def stop_robot(self, timeout_s: float = 1.0):
        """Stop the control loop, publish one zero command, wait (bounded) for delivery."""
        self._timer.cancel()
        with self._publish_lock:
            self._halted = True
            self.publish_command(np.zeros(3))
        self._tick.set()                         # wakes the control thread, which then exits
        self._cmd_pub.wait_for_all_acked(Duration(seconds=timeout_s))

    def _publish_prediction(self, x_pred, result, moving=None, monitor_action=''):
        header = Header(stamp=self.get_clock().now().to_msg(), frame_id=self._frames[0])
        x_pred = x_pred[:, :3]
        self._pred_pub.publish(array_to_path(x_pred, header))
        obs_r = self._params.config(self._nav.mode).obs_r
        cfg = self._nav.config                  # the monitor's bar around the robot
        self._marker_pub.publish(prediction_markers(
            header, x_pred, result, obs_r, moving, monitor_action,
            cfg.robot_radius + cfg.collision_monitor_margin_m))


def main(args=None):
    """Run mpc_node until Ctrl-C or SIGTERM, then publish one zero command and exit."""
    # rclpy's own handlers would shut the context down before we can send the final zero.
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    # Both signals only set a flag: an exception raised inside rclpy (a KeyboardInterrupt
    # in take_message) would end the process with an error. Installed here, they work
    # even when started from a shell that ignores SIGINT (a non-interactive background job).
    stop = threading.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.set())
    try:
        node = MPCNode()
    except Exception as exc:                         # bad parameters, a tracker build error
        reason = str(exc) if isinstance(exc, ParameterError) else repr(exc)
        print(f'mpc_node: failed to start: {reason}', file=sys.stderr)
        rclpy.try_shutdown()
        sys.exit(1)
    if stop.is_set():                                # stopped while the trackers were built
        node.destroy_node()
        rclpy.try_shutdown()
        return
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        while not stop.is_set() and rclpy.ok():
            executor.spin_once(timeout_sec=0.05)
    except ExternalShutdownException:
        pass
    finally:
        if rclpy.ok():
            node.stop_robot()
            node.get_logger().info('shut down: zero command sent')
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
