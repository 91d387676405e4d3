"""
mpc_node: runs the MPCC (or the tracking MPC) on a robot.

A thin rclpy shell around :class:`a_star_mpc_planner.navigator.Navigator`:
messages become numpy arrays, parameters become config dataclasses (through
:class:`ParameterRegistry`), and each timer cycle's decision is published.
The ROS timer only wakes a dedicated control thread, which runs the solve and
publishes; the executor thread is left to the subscriptions, so they keep
flowing during a solve. (rclpy's MultiThreadedExecutor busy-waits while a
callback group is occupied: it burned a core and starved the solve of the GIL.)
"""

import functools
import math
import signal
import sys
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Point, PoseStamped, Twist, TwistStamped
from nav_msgs.msg import Odometry, Path
import numpy as np
import rclpy
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import LaserScan, PointCloud2
from std_msgs.msg import Bool, ColorRGBA, Header, String
from visualization_msgs.msg import Marker, MarkerArray

from .mpc_node_config import mpc_node_parameter_groups
from .navigator import Navigator, NavState
from .ros_msgs import (array_to_path, laserscan_to_xy, LATCHED_QOS, path_to_array,
                       pointcloud2_to_xy, yaw_from_quaternion)
from .ros_params import ParameterError, ParameterRegistry
from .tracker_bank import MODES

WARN_PERIOD_S = 5.0          # throttle for repeated warnings
MARKER_RANGE_M = 100.0       # obstacle slots farther than this are solver sentinels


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
        for mode in (cfg.mpc_mode,) + tuple(m for m in MODES if m != cfg.mpc_mode):
            started = time.perf_counter()
            tracker = self._nav.tracker(mode)    # both cached: a mode switch is immediate
            self.get_logger().info(f'{mode} tracker ready in '
                                   f'{time.perf_counter() - started:.1f} s, solver '
                                   f'{getattr(tracker, "solver_summary", "?")}')
        self._params.on_change(self._on_params)
        self._last_warn = {}
        self._halt_lock = threading.Lock()     # no command after the final zero
        self._halted = False
        self._frames = ('', '')                  # odometry frame_id, child_frame_id

        twist_type = TwistStamped if cfg.use_twist_stamped else Twist
        self._cmd_pub = self.create_publisher(twist_type, cfg.cmd_vel_topic, 10)
        self._pred_pub = self.create_publisher(Path, cfg.predicted_path_topic, 10)
        self._marker_pub = self.create_publisher(MarkerArray, cfg.markers_topic, 10)
        self._diag_pub = self.create_publisher(DiagnosticArray, cfg.diagnostics_topic, 10)
        self._state_pub = self.create_publisher(String, cfg.state_topic, 10)

        self._inputs = [
            self.create_subscription(Odometry, cfg.odom_topic, self._on_odom,
                                     qos_profile_sensor_data),
            self.create_subscription(Path, cfg.path_topic, self._on_path, 10),
            self.create_subscription(PoseStamped, cfg.goal_topic, self._on_goal, 10),
            self.create_subscription(PointCloud2, cfg.obstacles_topic, self._on_obstacles,
                                     qos_profile_sensor_data),
            self.create_subscription(Bool, cfg.estop_topic, self._on_estop, LATCHED_QOS),
        ]
        if cfg.scan_topic:
            self._inputs.append(self.create_subscription(
                LaserScan, cfg.scan_topic, self._on_scan, qos_profile_sensor_data))
        self._period = 1.0 / cfg.mpc_rate_hz
        self._tick = threading.Event()           # set by the timer, taken by the control thread
        self._timer = self.create_timer(self._period, self._tick.set)
        self._control_thread = threading.Thread(target=self._control_loop, daemon=True,
                                                name='mpc_control')
        self._control_thread.start()
        self.get_logger().info(
            f'mpc_node running {cfg.mpc_mode} at {cfg.mpc_rate_hz:g} Hz; inputs: '
            + ', '.join(s.topic_name for s in self._inputs)
            + f'; commands on {self._cmd_pub.topic_name}')

    # ------------------------------------------------------------------ inputs
    @_guarded
    def _on_odom(self, msg: Odometry):
        p, t = msg.pose.pose, msg.twist.twist
        self._frames = (msg.header.frame_id, msg.child_frame_id)
        state = [p.position.x, p.position.y, yaw_from_quaternion(p.orientation),
                 t.linear.x, t.linear.y, t.angular.z]
        self._warn('odom', self._nav.on_odom(time.monotonic(), state, *self._frames))

    @_guarded
    def _on_path(self, msg: Path):
        path, dropped = path_to_array(msg)
        self._warn('path', self._nav.on_path(time.monotonic(), path, msg.header.frame_id,
                                             dropped))

    @_guarded
    def _on_goal(self, msg: PoseStamped):
        p = msg.pose
        self._warn('goal', self._nav.on_goal(time.monotonic(), p.position.x, p.position.y,
                                             yaw_from_quaternion(p.orientation),
                                             msg.header.frame_id))

    @_guarded
    def _on_obstacles(self, msg: PointCloud2):
        points, dropped = pointcloud2_to_xy(msg)
        self._warn(('obstacles', msg.header.frame_id), self._nav.on_obstacles(
            time.monotonic(), points, msg.header.frame_id, 'obstacles', dropped))

    @_guarded
    def _on_scan(self, msg: LaserScan):
        self._warn(('scan', msg.header.frame_id), self._nav.on_obstacles(
            time.monotonic(), laserscan_to_xy(msg), msg.header.frame_id, 'scan'))

    @_guarded
    def _on_estop(self, msg: Bool):
        if self._nav.on_estop(msg.data):
            self.get_logger().warning('e-stop ACTIVE' if msg.data else 'e-stop released')

    @_guarded
    def _on_params(self, changed: set):
        if 'node' in changed:
            self._nav.set_node_config(self._params.config('node'))
        for mode in MODES:
            if mode in changed:
                self._nav.set_tracker_config(mode, self._params.config(mode))
        self.get_logger().info(f'parameters changed ({", ".join(sorted(changed))}): '
                               'effective next cycle')

    # ------------------------------------------------------------------ control cycle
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
            with self._halt_lock:
                if not self._halted:
                    self.publish_command(np.zeros(3))

    def _control_cycle(self):
        out = self._nav.cycle(time.monotonic(), self._period)
        with self._halt_lock:
            if self._halted:
                return
            self.publish_command(out.command)
            if out.prediction is not None:
                self._publish_prediction(out.prediction, out.result, out.moving_predictions)
            self._state_pub.publish(String(data=out.state.value))
            self._diag_pub.publish(self._diagnostics(out))      # last: the cycle's summary
        if out.state in (NavState.IDLE, NavState.STOPPED):
            missing = self._nav.waiting_for(time.monotonic())
            if missing:
                self._warn('waiting', f'waiting for inputs: {", ".join(missing)} '
                           f'({out.state.value}' + (f': {out.reason}' if out.reason else '')
                           + ')', info=True)
            elif out.reason:
                self._warn('stopped', f'STOPPED: {out.reason}')
        elif out.reason:
            self._warn('cycle', out.reason)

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
        with self._halt_lock:
            self._halted = True
            self.publish_command(np.zeros(3))
        self._tick.set()                         # wakes the control thread, which then exits
        self._cmd_pub.wait_for_all_acked(Duration(seconds=timeout_s))

    def _diagnostics(self, out) -> DiagnosticArray:
        status = DiagnosticStatus(level=bytes([out.level]), name='mpc_node: controller',
                                  hardware_id=self.get_fully_qualified_name(),
                                  message=out.reason or out.state.value)
        status.values = [KeyValue(key=k, value=v) for k, v in out.diagnostics.items()]
        return DiagnosticArray(header=Header(stamp=self.get_clock().now().to_msg()),
                               status=[status])

    def _publish_prediction(self, x_pred, result, moving=None):
        header = Header(stamp=self.get_clock().now().to_msg(), frame_id=self._frames[0])
        x_pred = x_pred[:, :3]
        self._pred_pub.publish(array_to_path(x_pred, header))
        self._marker_pub.publish(self._markers(header, x_pred, result, moving))

    def _markers(self, header, x_pred, result, moving=None) -> MarkerArray:
        def marker(ns, kind, scale, rgba, points):
            m = Marker(header=header, ns=ns, id=0, type=kind, action=Marker.ADD)
            m.pose.orientation.w = 1.0
            m.scale.x = m.scale.y = m.scale.z = float(scale)
            m.color = ColorRGBA(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3])
            m.points = [Point(x=float(x), y=float(y)) for x, y in points]
            return m

        obstacles = np.asarray(getattr(result, 'obstacles_used', np.zeros((0, 2))))
        obstacles = obstacles.reshape(-1, 2)
        near = np.hypot(*(obstacles - x_pred[0, :2]).T) < MARKER_RANGE_M
        obs_r = self._params.config(self._nav.mode).obs_r
        ref = np.asarray(getattr(result, 'ref_point', x_pred[0, :2])).reshape(-1)[:2]
        return MarkerArray(markers=[
            marker('predicted_path', Marker.LINE_STRIP, 0.03, (0.1, 0.8, 0.2, 1.0),
                   x_pred[:, :2]),
            marker('obstacles_barrier', Marker.SPHERE_LIST, 2.0 * obs_r,
                   (0.9, 0.2, 0.1, 0.35), obstacles[near]),
            marker('reference_point', Marker.SPHERE_LIST, 0.12, (0.2, 0.4, 1.0, 1.0), [ref]),
            marker('moving_obstacles_predicted', Marker.SPHERE_LIST, 0.08, (1.0, 0.6, 0.0, 0.8),
                   np.zeros((0, 2)) if moving is None else np.reshape(moving, (-1, 3))[:, :2]),
        ])

    def _warn(self, key, text, info=False):
        """Log ``text`` (a warning unless ``info``) at most once per WARN_PERIOD_S per key."""
        if not text:
            return
        now = time.monotonic()
        if now - self._last_warn.get(key, -math.inf) < WARN_PERIOD_S:
            return
        self._last_warn[key] = now
        if info:        # rclpy ties one severity to each logging call site
            self.get_logger().info(text)
        else:
            self.get_logger().warning(text)


def main(args=None):
    """Run mpc_node until Ctrl-C, then publish one zero command and exit."""
    # rclpy's own handlers would shut the context down before we can send the final zero.
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    signal.signal(signal.SIGTERM, signal.default_int_handler)
    try:
        node = MPCNode()
    except (KeyboardInterrupt, Exception) as exc:   # bad parameters, a tracker build error
        reason = str(exc) if isinstance(exc, ParameterError) else repr(exc)
        print(f'mpc_node: failed to start: {reason}', file=sys.stderr)
        rclpy.try_shutdown()
        sys.exit(1)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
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
