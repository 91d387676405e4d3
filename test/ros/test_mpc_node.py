"""
mpc_node over real rclpy + DDS: the node runs in a subprocess per namespace.

A test node per namespace (:class:`FakeRobot`) publishes the path, goal and
e-stop and closes the loop: it integrates the received cmd_vel into a pose
and publishes it as odometry at 50 Hz. The node processes are shared by the
tests; each test starts its own scenario (pose, fresh goal, no e-stop).
"""

from contextlib import ExitStack
import math
import os
import py_compile
import signal
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, Twist, TwistStamped
from nav_msgs.msg import OccupancyGrid, Odometry, Path
import numpy as np
import pytest
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import DurabilityPolicy, qos_profile_sensor_data, QoSProfile, ReliabilityPolicy
from rclpy.time import Time
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import LaserScan, PointCloud2
from std_msgs.msg import Bool, Empty, Header, String
from std_srvs.srv import Trigger
from visualization_msgs.msg import MarkerArray

from a_star_mpc_planner.ros.estop_publishers import gid_text
from a_star_mpc_planner.ros.messages import (array_to_path, occupancy_grid, quaternion_from_yaw,
                                             xy_to_pointcloud2)
from machine_speed import scaled
from ros_test_utils import node_process, PACKAGE_DIR, ros_context, spin_for, spin_until

pytestmark = pytest.mark.ros      # rclpy / DDS: deselect with -m 'not ros'

RATE_HZ = 8.0                # not the default (10), to see the parameter work
LIDAR_HEIGHT_M = 0.3          # the z of the fake lidar's 2-D points: above the floor band
PATH_LENGTH_M = 6.0
DISCOVERY_S = 30.0           # node start-up (both controllers built) plus DDS discovery
CMD_DEPTH = 10               # the test's cmd_vel queue: at most this many can predate a change
# The test's diagnostics queue: every cycle's is read (a one-cycle reason, the counts of
# unsolved cycles), also while a starved test process spins late.
DIAG_DEPTH = 1000
REBUILD_S = 60.0             # a new horizon's NLP: an acados code generation and compile
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)


class FakeRobot(Node):
    """
    Inputs for one mpc_node, and a kinematic robot driven by its cmd_vel.

    Its one e-stop publisher is latched (transient-local) or volatile (``ros2 topic pub``);
    with ``heartbeat_topic`` it publishes a heartbeat (false) there at 10 Hz while
    ``heartbeat_on``.
    """

    def __init__(self, context, namespace, estop_latched=True, heartbeat_topic=None):
        super().__init__('fake_robot', namespace=namespace, context=context)
        self.pose = [0.0, 0.0, 0.0]
        self.twist = [0.0, 0.0, 0.0]
        self.odom_mode = 'ok'              # 'ok', 'off' (silent) or 'nan'
        self.odom_stamp_offset_s = 0.0     # odometry stamped this far from now [s]
        self.cloud_stamp_offset_s = None   # the cloud likewise (None: unstamped)
        self.held = False                  # True: the robot ignores cmd_vel (held in place)
        self.path_msg = self.goal_msg = None
        self.resend_goal = True            # until the node drives to it (see drive())
        self.cmds, self.diags, self.states = [], [], []
        self.odom_sent = []                # the stamps (sec, nanosec) of every odometry sent
        self._odom_pub = self.create_publisher(Odometry, 'odom', 10)
        self._path_pub = self.create_publisher(Path, 'a_star/path', 10)
        # the accepted goal, as a_star_node (the goal owner) publishes it: latched
        self._goal_pub = self.create_publisher(PoseStamped, 'a_star/goal', LATCHED)
        self.estop_pub = self.create_publisher(Bool, 'mpc/estop',
                                               LATCHED if estop_latched else 10)
        self.heartbeat_on = False
        if heartbeat_topic:
            heartbeat = self.create_publisher(Bool, heartbeat_topic, 10)
            self.create_timer(0.1, lambda: self.heartbeat_on and heartbeat.publish(
                Bool(data=False)))
        self._cloud_pub = self.create_publisher(PointCloud2, 'obstacles', 10)
        self.cancel_pub = self.create_publisher(Empty, 'mpc/cancel', 10)     # default QoS
        self.cancel_client = self.create_client(Trigger, 'mpc/cancel')
        self.predicted, self.markers = [], []
        self.create_subscription(Path, 'mpc/predicted_path', self.predicted.append, 10)
        self.create_subscription(MarkerArray, 'mpc/markers', self.markers.append, 10)
        self.create_subscription(Twist, 'mpc/cmd_vel', self._on_cmd, CMD_DEPTH)
        self.create_subscription(DiagnosticArray, 'mpc/diagnostics', self._on_diag, DIAG_DEPTH)
        self.create_subscription(String, 'navigation/state',
                                 lambda m: self.states.append(m.data), 10)
        self._dt = 0.02
        self._stepped = time.monotonic()
        self.create_timer(self._dt, self._step)
        self.create_timer(0.5, self._republish_path)
        self.cloud, self.cloud_frame = np.zeros((0, 2)), 'map'    # what the lidar sees
        self.sensor_on = True
        self.create_timer(0.2, self._publish_cloud)
        self.params = AsyncParameterClient(self, f'{namespace}/mpc_node')

    # inputs -----------------------------------------------------------------------
    def _on_cmd(self, msg):
        self.twist = [msg.linear.x, msg.linear.y, msg.angular.z]
        self.cmds.append((time.monotonic(), tuple(self.twist)))

    def _on_diag(self, msg):
        status = msg.status[0]
        self.diags.append((time.monotonic(), status.level[0], status.message,
                           {kv.key: kv.value for kv in status.values},
                           msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec))

    # the simulated robot ----------------------------------------------------------------
    def _step(self):
        # the time since the last step, not the timer's period: a starved test process ticks
        # late, and a robot that moved a period a tick would crawl (its odometry, stamped
        # now, would then disagree with its speed); capped, so that a long stall is no jump
        now = time.monotonic()
        dt, self._stepped = min(now - self._stepped, 5 * self._dt), now
        x, y, yaw = self.pose
        vx, vy, wz = (0.0, 0.0, 0.0) if self.held else self.twist
        self.pose = [x + (vx * math.cos(yaw) - vy * math.sin(yaw)) * dt,
                     y + (vx * math.sin(yaw) + vy * math.cos(yaw)) * dt,
                     yaw + wz * dt]
        if self.odom_mode == 'off':
            return
        msg = Odometry(header=Header(frame_id='map', stamp=self._stamp(self.odom_stamp_offset_s)),
                       child_frame_id='base_link')
        bad = math.nan if self.odom_mode == 'nan' else 0.0
        msg.pose.pose.position.x = self.pose[0] + bad
        msg.pose.pose.position.y = self.pose[1]
        msg.pose.pose.orientation = quaternion_from_yaw(self.pose[2])
        msg.twist.twist.linear.x, msg.twist.twist.linear.y = vx, vy
        msg.twist.twist.angular.z = wz
        self._odom_pub.publish(msg)
        self.odom_sent.append((msg.header.stamp.sec, msg.header.stamp.nanosec))

    def _republish_path(self):
        # like a planner that replans; the goal is resent until the node drives to it, so it
        # survives DDS discovery (mpc_node ignores a goal equal to the one it drives to)
        if self.path_msg is not None:
            self._path_pub.publish(self.path_msg)
            if self.resend_goal:
                self._goal_pub.publish(self.goal_msg)

    def _stamp(self, offset_s):
        if offset_s is None:
            return Time().to_msg()
        return (self.get_clock().now() + Duration(nanoseconds=int(offset_s * 1e9))).to_msg()

    def _publish_cloud(self):
        if self.sensor_on:
            header = Header(frame_id=self.cloud_frame,
                            stamp=self._stamp(self.cloud_stamp_offset_s))
            self._cloud_pub.publish(xy_to_pointcloud2(self.cloud, header, LIDAR_HEIGHT_M))

    # scenario ---------------------------------------------------------------------------
    def obstacles(self, points, frame_id):
        """Let the lidar see ``points`` (M, 2) or (M, 3) in ``frame_id`` from now on."""
        points = np.asarray(points, dtype=float)
        self.cloud = points.reshape(-1, points.shape[-1] if points.ndim == 2 else 2)
        self.cloud_frame = frame_id
        self._publish_cloud()

    def estop(self, active):
        self.estop_pub.publish(Bool(data=active))

    def start(self, goal_x, path_end_x=None):
        """Put the robot at the origin, facing +x, with a straight path to (path_end_x, 0)."""
        self.pose, self.twist, self.odom_mode = [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], 'ok'
        self.held, self.sensor_on, self.resend_goal = False, True, True
        self.heartbeat_on = True
        self.obstacles([], 'map')
        self.estop(False)
        self.set_path(np.column_stack([np.linspace(0.0, path_end_x or goal_x, 61),
                                       np.zeros(61), np.zeros(61)]))
        self.send_goal(goal_x)

    def set_path(self, points):
        """Publish ``points`` (K, 3) as the path, and republish it from now on."""
        self.path_msg = array_to_path(points, Header(frame_id='map'))
        self._path_pub.publish(self.path_msg)

    def send_goal(self, goal_x):
        """Publish the goal (goal_x, 0) once, as a new request (its own stamp)."""
        header = Header(frame_id='map', stamp=self.get_clock().now().to_msg())
        self.goal_msg = PoseStamped(header=header)
        self.goal_msg.pose.position.x = goal_x
        self.goal_msg.pose.orientation.w = 1.0
        self._goal_pub.publish(self.goal_msg)

    def last(self, key):
        """Return the latest value of diagnostics key ``key`` (None before any)."""
        return self.diags[-1][3].get(key) if self.diags else None

    def cmds_since(self, t):
        return [c for s, c in self.cmds if s > t]

    def set_params(self, executor, **values):
        future = self.params.set_parameters([Parameter(k, value=v) for k, v in values.items()])
        assert spin_until(executor, future.done, 10.0), 'set_parameters timed out'
        return future.result().results


class Nodes:
    """One mpc_node process per namespace, started on demand and restarted if it exited."""

    def __init__(self):
        self._stack = ExitStack()
        self._procs = {}

    def get(self, namespace, *ros_args):
        proc = self._procs.get(namespace)
        if proc is None or proc.poll() is not None:
            proc = self._stack.enter_context(node_process(
                'mpc_node', '-p', f'mpc_rate_hz:={RATE_HZ}', *ros_args, namespace=namespace))
            self._procs[namespace] = proc
        return proc

    def close(self):
        self._stack.close()


@pytest.fixture(scope='module')
def ros():
    """Yield (executor, nodes, robots): a ROS context, mpc_node processes, fake robots."""
    nodes = Nodes()
    with ros_context() as (context, executor):
        robots = {}
        for ns in ('/robot1', '/robot2'):
            nodes.get(ns)                    # both start (and build controllers) in parallel
            robots[ns] = FakeRobot(context, ns)
            executor.add_node(robots[ns])
        try:
            yield executor, nodes, robots
        finally:
            for robot in robots.values():
                robot.destroy_node()
            nodes.close()


_goal_counter = [0]


# The reasons of the stops a starved machine's late inputs cause (each reported).
STARVED_STOPS = ('odometry stale (', 'path stale (', 'obstacle source lost: ')


def reported_stops(diags):
    """
    Count the safety stops a starved machine causes, each reported by the node in ``diags``.

    The watchdog's zeros, commands dropped because their odometry went stale, and cycles
    stopped because an input (odometry, path, an obstacle source) was already stale when
    they began.
    """
    if not diags:
        return 0
    stops = sum(int(diags[-1][3][key]) - int(diags[0][3][key])
                for key in ('watchdog_stops', 'stale_commands'))
    return stops + sum(1 for d in diags if d[3].get('state') == 'STOPPED'
                       and any(stale in d[2] for stale in STARVED_STOPS))


def robot_on(executor, robots, ns):
    """Return the fake robot of namespace ``ns``, made and spun on its first use."""
    robot = robots.get(ns)
    if robot is None:
        robot = robots[ns] = FakeRobot(robots['/robot1'].context, ns)
        executor.add_node(robot)
    return robot


def drive(ros, ns='/robot1', path_short_m=0.0):
    """Start a fresh scenario on ``ns``; wait until the robot moves forward; return the robot."""
    executor, nodes, robots = ros
    proc = nodes.get(ns)
    robot = robots[ns]
    _goal_counter[0] += 1
    goal_x = PATH_LENGTH_M + 0.01 * _goal_counter[0]          # always a new goal
    robot.start(goal_x, goal_x - path_short_m)
    t0 = time.monotonic()
    asked = [t0]

    def moving():
        # On a starved machine odometry from before the reset, still in flight, can put the
        # robot at the new goal (0.01 m from the last): GOAL_REACHED, which holds until a
        # new request. Then ask again, with a new stamp, at most every 0.5 s.
        now = time.monotonic()
        if (robot.diags and robot.diags[-1][0] > t0 and robot.last('state') == 'GOAL_REACHED'
                and float(robot.last('distance_to_goal_m')) > 1.0 and now - asked[0] > 0.5):
            asked[0] = now
            robot.send_goal(goal_x)
        return (robot.last('state') == 'NAVIGATING'
                and any(c[0] > 0.1 for c in robot.cmds_since(t0)))
    moving = spin_until(executor, moving, DISCOVERY_S)
    assert moving, (f'{ns} never drove: last diagnostics {robot.diags[-1:]}, '
                    f'process alive: {proc.poll() is None}')
    robot.resend_goal = False
    return robot


def test_straight_path_forward_command_and_diagnostics_at_rate(ros):
    executor = ros[0]
    robot = drive(ros)
    t0 = time.monotonic()
    spin_for(executor, 3.0)
    diags = [d for d in robot.diags if d[0] > t0]
    cmds = robot.cmds_since(t0)
    # the node's own timing: the median period between the stamps of its cycle reports
    # (not the watchdog's, which a stalled cycle on a loaded machine adds); robust to a few
    # cycles stretched by load, and it still tells 8 Hz from the default 10 Hz
    cycles = [d for d in diags if 'solve_ms' in d[3]]
    period = float(np.median(np.diff([d[4] for d in cycles])))
    assert 0.85 / RATE_HZ <= period <= 1.15 / RATE_HZ, period
    assert len(cycles) >= 0.5 * 3.0 * RATE_HZ and abs(len(cmds) - len(diags)) <= 2
    # forward commands, but for the safety stops a starved machine causes (reported_stops)
    slow = [c for c in cmds[2:] if not (c[0] > 0.1 and abs(c[1]) < 0.05 and abs(c[2]) < 0.1)]
    assert len(slow) <= reported_stops(diags) and all(c == (0.0, 0.0, 0.0) for c in slow), cmds
    _, level, _, values, _ = diags[-1]
    assert level == 0 and values['state'] == 'NAVIGATING' and values['success'] == 'true'
    for key in ('mode', 'state', 'success', 'solve_ms', 'solve_ms_p50', 'solve_ms_p95',
                'iterations', 'cost', 'progress_m', 'contour_error_m', 'lag_error_m',
                'vx_max_eff', 'consecutive_failures', 'distance_to_goal_m',
                'deadline_misses', 'clamped_commands'):
        assert key in values, key
    assert float(values['progress_m']) > 0.0 and robot.pose[0] > 0.2
    # what the cycle used, for a replay of a bag: its time to its diagnostics' stamp (the
    # solve and more), the stamp of its odometry; the robot double's path is unstamped
    assert float(values['cycle_ms']) >= float(values['solve_ms'])
    assert abs(float(values['odom_stamp_s']) - diags[-1][4]) < 1.0
    assert values['path_stamp_s'] == 'nan'
    assert len(robot.predicted[-1].poses) == 51                 # mpc_N + 1
    assert robot.predicted[-1].header.frame_id == 'map'
    assert {m.ns for m in robot.markers[-1].markers} == {
        'predicted_path', 'obstacles_barrier', 'reference_point', 'moving_obstacles_predicted',
        'collision_monitor_zone'}
    zone = {m.ns: m for m in robot.markers[-1].markers}['collision_monitor_zone']
    centre = np.mean([(p.x, p.y) for p in zone.points[:-1]], axis=0)
    radius = np.hypot(zone.points[0].x - centre[0], zone.points[0].y - centre[1])
    assert radius == pytest.approx(0.25, abs=1e-3)      # robot_radius + margin
    assert values['monitor_action'] in ('ok', 'approach', 'slowdown', 'stop', 'stale')


def test_estop_stops_within_one_cycle_and_release_resumes(ros):
    executor = ros[0]
    robot = drive(ros)
    t0 = time.monotonic()
    robot.estop(True)

    def stopped_at():
        """Return when the first diagnostics reporting the e-stop arrived (None before)."""
        return next((d[0] for d in robot.diags if d[0] > t0 and 'e-stop' in d[2]), None)
    assert spin_until(executor, lambda: stopped_at() is not None
                      and len(robot.cmds_since(stopped_at())) >= 5, 5.0), robot.diags[-1:]
    cmds = [(t, c) for t, c in robot.cmds if t > t0]
    # The zero comes from the e-stop callback at once, and no command planned before it is
    # published after it: every command after the node's first e-stop report is zero, and
    # the last moving one was on its way when the e-stop was sent (a loaded machine may
    # deliver a cycle or two of them late, hence a time bound rather than a count).
    assert all(c == (0.0, 0.0, 0.0) for t, c in cmds if t >= stopped_at()), cmds
    moving = [t for t, c in cmds if c != (0.0, 0.0, 0.0)]
    assert not moving or moving[-1] - t0 < scaled(1.0), cmds
    assert stopped_at() - t0 < scaled(2.0)
    assert robot.last('state') == 'STOPPED' and 'e-stop' in robot.diags[-1][2]
    t1 = time.monotonic()
    robot.estop(False)
    assert spin_until(executor, lambda: any(c[0] > 0.1 for c in robot.cmds_since(t1)), 3.0)


ESTOPS = '/estops'            # an mpc_node with a heartbeat e-stop source; a volatile e-stop
HEARTBEAT_TIMEOUT_S = 1.0    # that heartbeat's timeout on the reference machine [s]


def start_estop_sources_node(ros):
    """
    Start the mpc_node of ESTOPS (once) and its robot; return the robot.

    Its e-stop sources: ``mpc/estop``, which the robot publishes volatile, and the heartbeat
    ``ui`` on ``ui/heartbeat``, which the robot sends while it drives. ``robot.diags[0]`` is
    the node's first report, sent before any heartbeat.
    """
    executor, nodes, robots = ros
    robot = robots.get(ESTOPS)
    if robot is None:
        robot = robots[ESTOPS] = FakeRobot(robots['/robot1'].context, ESTOPS,
                                           estop_latched=False, heartbeat_topic='ui/heartbeat')
        executor.add_node(robot)
    timeout_s = scaled(HEARTBEAT_TIMEOUT_S)
    proc = nodes.get(ESTOPS, '-p', f'estop_sources:=ui:ui/heartbeat:{timeout_s:.2f}')
    assert spin_until(executor, lambda: robot.diags, DISCOVERY_S), \
        f'no diagnostics from {ESTOPS}, process alive: {proc.poll() is None}'
    return robot


def publisher_gid(node, node_name):
    """Return the gid of ``node_name``'s publisher on ESTOPS' mpc/estop, as the node names it."""
    return next(gid_text(e.endpoint_gid)
                for e in node.get_publishers_info_by_topic(f'{ESTOPS}/mpc/estop')
                if e.node_name == node_name)


def test_a_silent_heartbeat_source_stops_the_robot_and_the_reason_names_it(ros):
    executor = ros[0]
    robot = start_estop_sources_node(ros)
    first = robot.diags[0]                   # a heartbeat never heard is a stop
    assert first[3]['state'] == 'STOPPED' and first[2] == 'e-stop active: ui (never heard)'
    assert first[3]['estop_held_by'] == 'ui (never heard)'
    robot = drive(ros, ESTOPS)               # the heartbeat on: it drives
    assert robot.last('estop_held_by') == ''
    robot.heartbeat_on = False
    t0 = time.monotonic()

    def stopped():
        """Return the first report of the silent heartbeat (None before)."""
        return next((d for d in robot.diags if d[0] > t0 and 'ui (silent' in d[2]), None)
    assert spin_until(executor, lambda: stopped() is not None, HEARTBEAT_TIMEOUT_S + 3.0), \
        robot.diags[-1:]
    report = stopped()
    assert report[3]['state'] == 'STOPPED' and report[2].startswith('e-stop active: ui (silent')
    silent_s = float(report[3]['estop_held_by'].split('(silent ')[1].split(' s)')[0])
    assert silent_s >= scaled(HEARTBEAT_TIMEOUT_S) - 0.05, report     # past its timeout
    spin_for(executor, 0.5)
    # from the stop on, zeros only: a loaded machine may deliver one command of the cycle
    # before it late (and earlier zeros, of a starved cycle's own hold, are no stop)
    after = robot.cmds_since(report[0])
    first_zero, all_zero_after = first_zero_and_after(after)
    assert all_zero_after and first_zero <= 1, after
    t1 = time.monotonic()
    robot.heartbeat_on = True                # its first message after the silence releases
    assert spin_until(executor, lambda: any(c[0] > 0.1 for c in robot.cmds_since(t1))
                      and robot.last('estop_held_by') == '', 5.0), robot.diags[-1:]


def test_one_publisher_holds_the_stop_while_another_on_its_topic_publishes_false(ros):
    executor = ros[0]
    start_estop_sources_node(ros)
    robot = drive(ros, ESTOPS)
    panel = Node('ui_panel', namespace=ESTOPS, context=robot.context)   # a UI sending false
    executor.add_node(panel)
    timers = []
    try:
        t0 = time.monotonic()
        robot.estop(True)                    # the robot's publisher asserts
        assert spin_until(executor, lambda: robot.last('state') == 'STOPPED' and any(
            d[0] > t0 and 'e-stop' in d[2] for d in robot.diags), 3.0), robot.diags[-1:]
        holder = f'mpc/estop publisher {publisher_gid(robot, "fake_robot")}'
        release = panel.create_publisher(Bool, 'mpc/estop', 10)
        assert spin_until(executor, lambda: release.get_subscription_count() >= 1, DISCOVERY_S)
        t1 = time.monotonic()
        timers.append((panel, panel.create_timer(0.1, lambda: release.publish(Bool(data=False)))))
        spin_for(executor, 1.5)              # the other publisher releases, again and again
        cmds = robot.cmds_since(t1)
        assert cmds and all(c == (0.0, 0.0, 0.0) for c in cmds), cmds
        assert set(states_since(robot, t1)) == {'STOPPED'}, states_since(robot, t1)
        assert robot.last('estop_held_by') == holder, robot.diags[-1]
        assert robot.diags[-1][2] == f'e-stop active: {holder}'
        panel.destroy_timer(timers.pop()[1])
        panel.destroy_publisher(release)     # the UI goes; the asserting one releases, as
        t2 = time.monotonic()                # an e-stop device republishes its state
        timers.append((robot, robot.create_timer(0.2, lambda: robot.estop(False))))
        assert spin_until(executor, lambda: any(c[0] > 0.1 for c in robot.cmds_since(t2))
                          and robot.last('estop_held_by') == '', 5.0), robot.diags[-1:]
    finally:
        for node, timer in timers:
            node.destroy_timer(timer)
        executor.remove_node(panel)
        panel.destroy_node()
        robot.estop(False)


def test_a_stop_of_a_publisher_gone_holds_until_the_reset_service(ros):
    executor = ros[0]
    start_estop_sources_node(ros)
    robot = drive(ros, ESTOPS)
    button = Node('estop_button', namespace=ESTOPS, context=robot.context)
    executor.add_node(button)
    reset = robot.create_client(Trigger, 'mpc/estop_reset')
    try:
        press = button.create_publisher(Bool, 'mpc/estop', 10)
        assert spin_until(executor, lambda: press.get_subscription_count() >= 1, DISCOVERY_S)
        t0 = time.monotonic()
        press.publish(Bool(data=True))
        assert spin_until(executor, lambda: robot.last('state') == 'STOPPED' and any(
            d[0] > t0 and 'e-stop' in d[2] for d in robot.diags), 3.0), robot.diags[-1:]
        gone = publisher_gid(robot, 'estop_button')
        executor.remove_node(button)
        button.destroy_node()                # the asserting publisher goes away
        button = None
        robot.estop(False)                   # another one's release releases its own only
        t1 = time.monotonic()
        spin_for(executor, 1.0)
        assert set(states_since(robot, t1)) == {'STOPPED'}, states_since(robot, t1)
        assert gone in robot.last('estop_held_by'), robot.diags[-1]
        assert reset.wait_for_service(timeout_sec=scaled(10.0))

        def reset_released():
            """Call the reset; return whether it released (the node sees the button gone)."""
            future = reset.call_async(Trigger.Request())
            assert spin_until(executor, future.done, 10.0)
            reset_released.response = future.result()
            return future.result().success
        assert spin_until(executor, reset_released, 10.0, step_s=0.2), \
            reset_released.response.message
        assert gone in reset_released.response.message
        assert reset_released.response.message.endswith('e-stop released')
        t2 = time.monotonic()
        assert spin_until(executor, lambda: any(c[0] > 0.1 for c in robot.cmds_since(t2)), 5.0)
    finally:
        robot.destroy_client(reset)
        if button is not None:
            executor.remove_node(button)
            button.destroy_node()


def test_stale_odometry_gives_zero(ros):
    executor = ros[0]
    robot = drive(ros)
    robot.odom_mode = 'off'
    assert spin_until(executor, lambda: 'odometry stale' in (robot.last('reason') or ''), 3.0)
    t0 = time.monotonic()
    spin_for(executor, 0.5)
    assert robot.cmds_since(t0) and all(c == (0.0, 0.0, 0.0) for c in robot.cmds_since(t0))


def test_nan_odometry_no_crash_and_zero(ros):
    executor, nodes, _ = ros
    robot = drive(ros)
    proc = nodes.get('/robot1')
    robot.odom_mode = 'nan'
    assert spin_until(executor, lambda: 'NaN' in (robot.last('reason') or ''), 3.0)
    t0 = time.monotonic()
    spin_for(executor, 0.5)
    assert robot.cmds_since(t0) and all(c == (0.0, 0.0, 0.0) for c in robot.cmds_since(t0))
    assert proc.poll() is None
    robot.odom_mode = 'ok'
    assert spin_until(executor, lambda: robot.last('state') == 'NAVIGATING', 3.0)


def test_vx_max_parameter_change_caps_the_next_commands(ros):
    CAP = 0.32
    executor = ros[0]
    robot = drive(ros)
    refused = robot.set_params(executor, mpc_vx_max=-1.0)[0]
    assert not refused.successful and 'mpc_vx_max' in refused.reason
    t0 = time.monotonic()
    assert spin_until(executor, lambda: any(c[0] > CAP + 0.03 for c in robot.cmds_since(t0)),
                      5.0), 'never faster than the cap to be tested'
    try:
        assert robot.set_params(executor, mpc_vx_max=CAP)[0].successful
        t1 = time.monotonic()
        # commands published before the change may still be queued, at most the depth of
        # the test's subscription (10): skip that many
        assert spin_until(executor, lambda: len(robot.cmds_since(t1)) >= 20, 5.0)
        cmds = robot.cmds_since(t1)[CMD_DEPTH:]
        assert all(c[0] <= CAP + 1e-9 for c in cmds), cmds
        assert max(c[0] for c in cmds) > CAP - 0.05, cmds
        assert float(robot.last('vx_max_eff')) == pytest.approx(CAP)
    finally:
        assert robot.set_params(executor, mpc_vx_max=0.45)[0].successful
    t1 = time.monotonic()
    assert spin_until(executor, lambda: any(c[0] > 0.2 for c in robot.cmds_since(t1)), 3.0)


# A Fatrop NLP without jit is built in memory every time (seconds at N=80 or more), so a
# rebuild to it stalls the control thread whatever the solver cache holds (a cached acados
# horizon loads in 0.2 s). With mpc_jit 'auto' (read-only at run time) Fatrop runs without
# jit unless a jit build of that structure is cached, and only a precompile with
# mpc_backend fatrop and those horizons would make one.
UNCACHED = {'mpc_backend': 'fatrop'}
DEFAULT_SOLVER = {'mpc_backend': 'acados'}


def change_horizon(executor, robot, n, **structural):
    """
    Set mpc_N to ``n`` (and ``structural``); wait for the rebuild report, then the plan.

    The rebuild takes seconds (far more on a slow machine): the wait follows the node's
    ``rebuilds`` counter, so it is as long as the build and no longer.
    """
    before = int(robot.last('rebuilds'))
    results = robot.set_params(executor, mpc_N=n, **structural)
    assert all(r.successful for r in results), [r.reason for r in results]
    assert spin_until(executor, lambda: int(robot.last('rebuilds')) > before, REBUILD_S), \
        robot.diags[-1:]
    assert spin_until(executor, lambda: len(robot.predicted[-1].poses) == n + 1
                      and robot.last('state') == 'NAVIGATING', 5.0), robot.diags[-1:]


def restore_horizon(executor, robot):
    """Set mpc_N and the solver back to their defaults and wait for the 51-point prediction."""
    change_horizon(executor, robot, 50, **DEFAULT_SOLVER)


def test_horizon_change_rebuilds_after_a_zero_command(ros):
    executor = ros[0]
    robot = drive(ros)
    t0 = time.monotonic()
    try:
        change_horizon(executor, robot, 30)
        assert any('rebuilding the controller NLP (N changed)' in d[2]
                   for d in robot.diags if d[0] > t0)
        assert float(robot.last('rebuild_s')) >= 0.0         # how long it took (nan before)
        assert (0.0, 0.0, 0.0) in robot.cmds_since(t0)   # the hold before the blocking rebuild
    finally:
        restore_horizon(executor, robot)


def test_a_live_solver_option_change_on_acados_neither_rebuilds_nor_stops(ros):
    """Change mpc_tol and mpc_max_iter live on acados: it drives on, no rebuild (issue 34)."""
    executor, nodes, _ = ros
    robot = drive(ros)
    proc = nodes.get('/robot1')
    before, logged = robot.last('rebuilds'), len(proc.read_output())
    try:
        results = robot.set_params(executor, mpc_tol=5e-4, mpc_max_iter=40)
        assert all(r.successful for r in results), [r.reason for r in results]
        t0 = time.monotonic()
        # two seconds of the node's cycles after the change (a rebuild would be in them)
        assert spin_until(executor, lambda: sum(
            1 for d in robot.diags if d[0] > t0 and 'solve_ms' in d[3]) >= 2 * RATE_HZ, 10.0)
        diags = [d for d in robot.diags if d[0] > t0]
        assert not any('rebuild' in d[2] for d in diags), [d[2] for d in diags]
        assert robot.last('rebuilds') == before
        # no STOPPED cycle but for the safety stops of a starved machine (reported_stops)
        stopped = [d[2] for d in diags if d[3].get('state') == 'STOPPED']
        assert all('stale (' in text or 'not published' in text for text in stopped), stopped
        cmds = robot.cmds_since(t0)[CMD_DEPTH:]      # after those queued before the change
        slow = [c for c in cmds if not (c[0] > 0.1 and abs(c[1]) < 0.05)]
        assert len(slow) <= reported_stops(diags) and all(
            c == (0.0, 0.0, 0.0) for c in slow), cmds
        log = proc.read_output()[logged:]
        assert 'parameters changed' in log and 'rebuild' not in log, log[-2000:]
    finally:
        assert all(r.successful for r in robot.set_params(executor, mpc_tol=1e-3,
                                                          mpc_max_iter=100))


def test_mpc_mode_switch_at_run_time(ros):
    executor = ros[0]
    robot = drive(ros)
    assert robot.last('mode') == 'contouring'
    refused = robot.set_params(executor, mpc_mode='bogus')[0]
    assert not refused.successful and 'mpc_mode' in refused.reason
    try:
        assert robot.set_params(executor, mpc_mode='tracking')[0].successful
        t0 = time.monotonic()
        assert spin_until(executor, lambda: any(
            d[3]['mode'] == 'tracking' for d in robot.diags if d[0] > t0), 1.0)
        t1 = time.monotonic()
        spin_for(executor, 1.0)
        diags = [d for d in robot.diags if d[0] > t1]
        assert diags and all(d[3]['mode'] == 'tracking' for d in diags), diags
        # every cycle solved in tracking mode, but for a starved machine's safety stops
        # (odometry stale, reported: reported_stops), which zero their commands
        unsolved = [d for d in diags if d[3]['success'] != 'true']
        assert len(unsolved) <= reported_stops(diags), [d[2] for d in unsolved]
        slow = [c for c in robot.cmds_since(t1)[1:] if not c[0] > 0.1]   # a stop, its ramp
        assert len(slow) <= 3 * reported_stops(diags), robot.cmds_since(t1)
    finally:
        assert robot.set_params(executor, mpc_mode='contouring')[0].successful
    assert spin_until(executor, lambda: robot.last('mode') == 'contouring', 2.0)


def test_obstacle_inside_the_robot_stops_with_error(ros):
    executor = ros[0]
    robot = drive(ros)
    try:
        robot.obstacles([[0.1, 0.0], [2.0, 1.5]], 'base_link')   # robot frame, 0.1 m ahead
        assert spin_until(executor, lambda: robot.last('state') == 'STOPPED', 3.0)
        assert robot.diags[-1][1] == 2 and 'robot_radius' in robot.diags[-1][2]
        t0 = time.monotonic()
        spin_for(executor, 0.5)
        assert robot.cmds_since(t0) and all(c == (0, 0, 0) for c in robot.cmds_since(t0))
        robot.obstacles([[2.0, 1.5]], 'map')                     # the one beside the path
        assert spin_until(executor, lambda: robot.last('state') == 'NAVIGATING', 3.0)

        def barrier_points():
            markers = {m.ns: m for m in robot.markers[-1].markers}
            return [(p.x, p.y) for p in markers['obstacles_barrier'].points]
        assert spin_until(executor, lambda: barrier_points() == [(2.0, 1.5)], 2.0), \
            barrier_points()
    finally:
        robot.obstacles([], 'map')


def test_a_walking_person_is_predicted_in_the_markers(ros):
    """A disc of lidar points walking across the path shows as its predicted positions."""
    executor = ros[0]
    robot = drive(ros)
    robot.held = True                                    # the robot stays at the origin
    angles = np.linspace(-np.pi, 0.0, 9)                 # the near half of a 0.25 m disc
    arc = 0.25 * np.column_stack([np.cos(angles), np.sin(angles)])
    walked = [0]

    def walk():
        walked[0] += 1                                   # 0.6 m/s in +y at x = 2.5
        robot.obstacles(arc + [2.5, -1.5 + 0.06 * walked[0]], 'map')

    timer = robot.create_timer(0.1, walk)

    def predicted():
        for msg in reversed(robot.markers[-3:]):
            marks = {m.ns: m for m in msg.markers}
            points = np.array([(p.x, p.y) for p in marks['moving_obstacles_predicted'].points])
            if len(points) > 2:
                return points
        return None
    try:
        assert spin_until(executor, lambda: predicted() is not None, 10.0), 'no prediction'
        points = predicted()
        # one track, along x = 2.5, going +y at about 0.6 m/s over the 5 s horizon
        assert np.all(np.abs(points[:, 0] - 2.5) < 0.2), points
        assert points[-1, 1] - points[0, 1] == pytest.approx(0.6 * 5.0, abs=0.8)
        assert spin_until(executor, lambda: robot.last('moving_obstacles') == '1', 2.0)
        # the controller's parameters live: faster than it walks is moving, so it is not
        refused = robot.set_params(executor, moving_confirm_hits=0)[0]
        assert not refused.successful and 'moving_confirm_hits' in refused.reason
        assert robot.set_params(executor, moving_speed_threshold_mps=2.0)[0].successful
        assert spin_until(executor, lambda: robot.last('moving_obstacles') == '0', 2.0)
    finally:
        robot.set_params(executor, moving_speed_threshold_mps=0.15)
        robot.destroy_timer(timer)
        robot.held = False
        robot.obstacles([], 'map')


def test_with_the_map_a_wall_seen_from_the_moving_robot_is_no_moving_track(ros):
    """The lidar sees the stretch of a wall beside the robot: moving without the map only."""
    executor, _, robots = ros
    robot = drive(ros, '/robot2')
    map_pub = robot.create_publisher(OccupancyGrid, 'map', LATCHED)
    wall_y, resolution, origin = 1.5, 0.05, (-2.0, -3.0, 0.0)
    cells = np.zeros((120, 240), dtype=np.int8)              # 12 m x 6 m from origin
    cells[int(round((wall_y - origin[1]) / resolution)), :] = 100

    def see_the_wall():                                      # 0.8 m of it, abreast
        xs = np.arange(-0.4, 0.41, 0.05) + robot.pose[0]
        robot.obstacles(np.column_stack([xs, np.full(len(xs), wall_y)]), 'map')

    def moving_counts_since(t):
        return [d[3].get('moving_obstacles') for d in robot.diags if d[0] > t]

    timer = robot.create_timer(0.1, see_the_wall)
    try:        # no map: the stretch moves with the robot, so it is a moving track
        assert spin_until(executor, lambda: robot.last('moving_obstacles') not in (None, '0'),
                          6.0), 'without the map the wall stretch never became a track'
        map_pub.publish(occupancy_grid(cells, resolution, origin, Header(frame_id='map')))
        assert spin_until(executor, lambda: robot.last('moving_obstacles') == '0', 3.0)
        t0, x0 = time.monotonic(), robot.pose[0]
        assert spin_until(executor, lambda: robot.pose[0] - x0 > 0.6           # along it,
                          and time.monotonic() - t0 >= 3.0, 6.0), \
            'the robot did not drive past the wall'            # for 3 s at least
        counts = moving_counts_since(t0)
        assert counts and set(counts) == {'0'}, counts
    finally:
        robot.destroy_timer(timer)
        map_pub.publish(occupancy_grid(np.zeros_like(cells), resolution, origin,
                                       Header(frame_id='map')))
        robot.obstacles([], 'map')
        spin_for(executor, 0.5)                              # the free map delivered
        robots['/robot2'].destroy_publisher(map_pub)


def test_goal_reached_holds_zero_until_a_new_goal(ros):
    executor = ros[0]
    robot = drive(ros)
    goal_x = robot.path_msg.poses[-1].pose.position.x
    robot.held, robot.pose = True, [goal_x - 0.02, 0.0, 0.0]     # arrive (and stay)
    assert spin_until(executor, lambda: robot.last('state') == 'GOAL_REACHED', 3.0)
    robot.pose = [1.0, 0.5, 0.3]                       # pushed away: still done
    t0 = time.monotonic()
    spin_for(executor, 1.0)
    assert robot.cmds_since(t0) and all(c == (0.0, 0.0, 0.0) for c in robot.cmds_since(t0))
    assert {d[3]['state'] for d in robot.diags if d[0] > t0} == {'GOAL_REACHED'}
    robot.held = False
    t1 = time.monotonic()
    robot.send_goal(robot.goal_msg.pose.position.x)    # the same goal again: followed
    assert spin_until(executor, lambda: any(d[3]['state'] == 'NAVIGATING' for d in robot.diags
                                            if d[0] > t1)
                      and any(c[0] > 0.1 for c in robot.cmds_since(t1)), 10.0)
    drive(ros)                                         # a new goal: navigating again


def test_two_namespaced_nodes_without_crosstalk(ros):
    executor = ros[0]
    robot1 = drive(ros, '/robot1')
    robot2 = drive(ros, '/robot2')
    robot1.estop(True)
    t0 = time.monotonic()
    assert spin_until(executor, lambda: robot1.last('state') == 'STOPPED', 2.0)
    spin_for(executor, 1.0)
    assert robot2.last('state') == 'NAVIGATING'
    # robot2 drives on, never e-stopped: forward commands but for a starved machine's
    # safety stops (a zero now and then)
    cmds2 = robot2.cmds_since(t0)
    assert not [d[2] for d in robot2.diags if d[0] > t0 and 'e-stop' in d[2]]
    assert all(c[0] > 0.1 or c == (0.0, 0.0, 0.0) for c in cmds2), cmds2
    assert sum(c[0] > 0.1 for c in cmds2) >= 0.5 * len(cmds2) > 0, cmds2
    # stopped, and held: the commands of one publisher arrive in order, so once a zero has
    # come, every later one is zero (a starved test process may still take some published
    # before the e-stop, however many its queue holds: they all come before that zero)
    cmds = robot1.cmds_since(t0)
    first_zero = next((i for i, c in enumerate(cmds) if c == (0.0, 0.0, 0.0)), len(cmds))
    assert cmds[first_zero:] and all(c == (0.0, 0.0, 0.0) for c in cmds[first_zero:]), cmds
    states = states_since(robot1, t0)
    assert all(s == 'STOPPED' for s in states[states.index('STOPPED'):]), states
    robot1.estop(False)


def test_aggregator_diagnostics_at_1hz_named_by_namespace(ros):
    executor = ros[0]
    robot1 = drive(ros, '/robot1')
    drive(ros, '/robot2')
    listener = Node('aggregator_listener', context=robot1.context)   # like the aggregator
    received = []
    listener.create_subscription(DiagnosticArray, '/diagnostics',
                                 lambda m: received.append((time.monotonic(), m)), 10)
    executor.add_node(listener)
    names = ('/robot1/mpc_node: controller', '/robot2/mpc_node: controller')
    try:
        assert spin_until(executor, lambda: set(names) <= {
            s.name for _, m in received for s in m.status}, 5.0), received[-1:]
        t0, local_before = time.monotonic(), len(robot1.diags)
        window_s = scaled(4.0)                  # a starved machine's 1 Hz timer fires late
        spin_for(executor, window_s)
        statuses = [s for t, m in received if t > t0 for s in m.status]
        for name in names:
            mine = [s for s in statuses if s.name == name]
            assert 3 <= len(mine) <= window_s + 1, (name, len(mine))   # about 1 Hz
            assert mine[-1].hardware_id == name.split(':')[0]
            assert {kv.key for kv in mine[-1].values} >= {'state', 'solve_ms', 'mode'}
        assert len(robot1.diags) - local_before >= 3 * RATE_HZ      # mpc/diagnostics: rate
    finally:
        executor.remove_node(listener)
        listener.destroy_node()


def test_input_ages_from_the_stamps_against_the_wall_and_the_ros_clock(ros):
    executor, nodes, robots = ros
    robot1 = drive(ros, '/robot1')
    assert spin_until(executor, lambda: robot1.last('odom_age_stamp_ros_s') is not None, 2.0)
    assert 0.0 <= float(robot1.last('odom_age_stamp_wall_s')) < 0.3     # no sim time: the
    assert 0.0 <= float(robot1.last('odom_age_stamp_ros_s')) < 0.3      # same clock
    assert robot1.last('obstacle_age_stamp_ros_s') == 'nan'             # an unstamped cloud
    assert float(robot1.last('obstacle_age_receipt_s')) < 0.5
    # use_sim_time: /clock runs 1000 s behind the wall clock; the robot stamps its odometry
    # 5 s in the past of that clock and its cloud 3 s in the future. Delivery and the
    # /clock lag of a loaded machine shift each age by well under a second.
    sim_offset_s = -1000.0
    clock = Node('sim_clock', context=robot1.context)
    clock_pub = clock.create_publisher(Clock, '/clock', 10)
    clock.create_timer(0.02, lambda: clock_pub.publish(Clock(clock=robot1._stamp(sim_offset_s))))
    executor.add_node(clock)
    robot = robots['/simtime'] = FakeRobot(robot1.context, '/simtime')
    executor.add_node(robot)
    robot.odom_stamp_offset_s = sim_offset_s - 5.0
    robot.cloud_stamp_offset_s = sim_offset_s + 3.0
    try:
        nodes.get('/simtime', '-p', 'use_sim_time:=true')
        drive(ros, '/simtime')
        assert spin_until(executor, lambda: robot.last('obstacle_age_stamp_ros_s') not in (
            None, 'nan'), 2.0)
        ages = {key: float(robot.last(key)) for key in (
            'odom_age_stamp_ros_s', 'odom_age_stamp_wall_s', 'obstacle_age_stamp_ros_s',
            'obstacle_age_stamp_wall_s')}
        assert ages['odom_age_stamp_ros_s'] == pytest.approx(5.0, abs=1.0), ages
        assert ages['odom_age_stamp_wall_s'] == pytest.approx(1005.0, abs=1.0), ages
        assert ages['obstacle_age_stamp_ros_s'] == pytest.approx(-3.0, abs=1.0), ages
        assert ages['obstacle_age_stamp_wall_s'] == pytest.approx(997.0, abs=1.0), ages
        # both ages of one message are taken at one instant: they differ by the clocks' offset
        offset = ages['odom_age_stamp_wall_s'] - ages['odom_age_stamp_ros_s']
        assert 1000.0 - 0.05 <= offset <= 1000.0 + 1.0, ages    # + the /clock lag
        assert float(robot.last('odom_age_receipt_s')) < 1.0
    finally:
        executor.remove_node(clock)
        clock.destroy_node()        # the sim-time node's timers stop with its clock


def test_use_tf2_without_tf2_ros_says_so_and_keeps_the_frame_rule(ros):
    executor, _, robots = ros
    robot = robots['/tf2'] = FakeRobot(robots['/robot1'].context, '/tf2')
    executor.add_node(robot)
    with node_process('mpc_node', '-p', f'mpc_rate_hz:={RATE_HZ}', '-p', 'use_tf2:=true',
                      namespace='/tf2') as proc:
        robot.start(PATH_LENGTH_M)
        assert spin_until(executor, lambda: robot.last('state') == 'NAVIGATING', DISCOVERY_S)
        assert robot.last('tf2').startswith('unavailable: use_tf2 is true but tf2_ros')
        assert spin_until(executor, lambda: robot.diags[-1][1] == 1          # WARN, once the
                          and 'tf2_ros is not importable' in robot.diags[-1][2], 3.0)  # cloud came
        assert any(c[0] > 0.1 for _, c in robot.cmds)                # drives as without tf
        robot.path_msg.header = Header(frame_id='odom')               # no tf: not transformed
        assert spin_until(executor, lambda: robot.diags[-1][1] == 2 and 'path frame "odom" is '
                          'not the odometry frame "map"' in robot.diags[-1][2], 3.0)
    assert 'use_tf2 is true but tf2_ros is not importable' in proc.output


def test_ctrl_c_publishes_zero_and_exits_cleanly(ros):
    executor, nodes, _ = ros
    robot = drive(ros, '/robot2')
    proc = nodes.get('/robot2')
    t0 = time.monotonic()
    proc.send_signal(signal.SIGINT)
    assert spin_until(executor, lambda: proc.poll() is not None
                      and robot.cmds_since(t0) and robot.cmds_since(t0)[-1] == (0, 0, 0), 10.0)
    assert proc.returncode == 0


def test_twist_stamped_option(ros):
    executor, nodes, _ = ros
    received = []
    listener = Node('stamped_listener', namespace='/robot3', context=executor.context)
    listener.create_subscription(TwistStamped, 'mpc/cmd_vel', received.append, 10)
    executor.add_node(listener)
    try:
        proc = nodes.get('/robot3', '-p', 'use_twist_stamped:=true')
        assert spin_until(executor, lambda: received, DISCOVERY_S), proc.poll()
        assert received[-1].twist.linear.x == 0.0            # IDLE: zero, stamped
        assert received[-1].header.stamp.sec > 0
    finally:
        executor.remove_node(listener)
        listener.destroy_node()


def test_unknown_mode_is_rejected_at_start_up():
    with node_process('mpc_node', '-p', 'mpc_mode:=bogus') as proc:
        proc.wait(timeout=scaled(30))
    assert proc.returncode != 0
    assert 'mpc_mode must be one of' in proc.output, proc.output


def test_launch_file_compiles(tmp_path):
    py_compile.compile(os.path.join(PACKAGE_DIR, 'launch', 'mpc_node.launch.py'),
                       cfile=str(tmp_path / 'launch.pyc'), doraise=True)


def first_zero_and_after(cmds):
    """Return the index of the first zero command, and whether every later one is zero."""
    first = next(i for i, c in enumerate(cmds) if c == (0.0, 0.0, 0.0))
    return first, all(c == (0.0, 0.0, 0.0) for c in cmds[first:])


def test_estop_from_a_volatile_publisher_stops_at_once_from_the_callback(ros):
    executor = ros[0]
    start_estop_sources_node(ros)
    robot = drive(ros, ESTOPS)
    t0 = time.monotonic()
    robot.estop(True)                         # default QoS, as `ros2 topic pub` sends it
    assert spin_until(executor, lambda: any(d[3]['state'] == 'STOPPED' and d[0] > t0
                                            for d in robot.diags), 3.0)
    spin_for(executor, 0.5)
    cmds = [(s, c) for s, c in robot.cmds if s > t0]
    # Commands before the first zero were published before the e-stop reached the node (on
    # a loaded machine this test node receives them in a batch). None after it: a solve in
    # flight when the e-stop arrived must not publish its result.
    first, all_zero_after = first_zero_and_after([c for _, c in cmds])
    assert all_zero_after, cmds
    stopped_diag = next(d[0] for d in robot.diags if d[0] > t0 and d[3]['state'] == 'STOPPED')
    assert cmds[first][0] < stopped_diag        # the callback's zero, before any cycle's
    t1 = time.monotonic()
    robot.estop(False)
    assert spin_until(executor, lambda: any(c[0] > 0.1 for c in robot.cmds_since(t1)), 3.0)


def test_a_lower_speed_limit_is_accepted_in_tracking_mode(ros):
    executor = ros[0]
    robot = drive(ros)
    try:
        assert robot.set_params(executor, mpc_mode='tracking')[0].successful
        result = robot.set_params(executor, mpc_vx_max=0.15)[0]      # below v_ref 0.30
        assert result.successful, result.reason
        t0 = time.monotonic()
        assert spin_until(executor, lambda: robot.diags[-1][0] > t0
                          and robot.last('mode') == 'tracking'
                          and robot.last('v_ref_eff') == '0.150', 3.0), robot.diags[-1:]
        t1 = time.monotonic()
        spin_for(executor, 1.5)
        cmds = robot.cmds_since(t1)
        assert cmds and all(c[0] <= 0.15 + 1e-9 for c in cmds), cmds
        assert max(c[0] for c in cmds) > 0.1 and robot.last('state') == 'NAVIGATING'
    finally:
        assert robot.set_params(executor, mpc_mode='contouring')[0].successful
        assert robot.set_params(executor, mpc_vx_max=0.45)[0].successful


def test_watchdog_publishes_zero_and_error_while_the_cycle_is_stalled(ros):
    executor = ros[0]
    robot = drive(ros)
    t0 = time.monotonic()
    try:    # a horizon change blocks the control thread for the NLP rebuild (over 1 s)
        change_horizon(executor, robot, 80, **UNCACHED)
        stalled = [d for d in robot.diags if d[0] > t0 and 'watchdog' in d[2]]
        assert len(stalled) >= 2 and all(d[1] == 2 for d in stalled), stalled
        assert all(d[3]['state'] == 'STOPPED' for d in stalled)
        during = [c for s, c in robot.cmds if stalled[0][0] - 0.05 <= s <= stalled[-1][0]]
        assert len(during) >= 2 and all(c == (0.0, 0.0, 0.0) for c in during), during
    finally:
        restore_horizon(executor, robot)


def test_a_command_on_odometry_older_than_odom_timeout_is_not_published(ros):
    executor = ros[0]
    robot = drive(ros)
    t0 = time.monotonic()
    try:    # the cycle that rebuilds the NLP (seconds) has odometry that old when it is done
        assert robot.set_params(executor, watchdog_periods=1000)[0].successful
        change_horizon(executor, robot, 90, **UNCACHED)
        assert spin_until(executor, lambda: any(
            'command not published' in d[2] for d in robot.diags if d[0] > t0), 5.0)
        late = next(d for d in robot.diags if d[0] > t0 and 'command not published' in d[2])
        assert late[1] == 1 and late[3]['cmd_vx'] == '0.000' and 'odom_timeout' in late[2]
        assert int(late[3]['stale_commands']) >= 1
    finally:
        assert robot.set_params(executor, watchdog_periods=3)[0].successful
        restore_horizon(executor, robot)


def test_stale_obstacle_data_stops_the_robot_and_is_a_warning_when_not_required(ros):
    executor = ros[0]
    robot = drive(ros)
    assert spin_until(executor, lambda: robot.diags[-1][1] == 0, 2.0)   # lidar fine: OK
    try:
        robot.sensor_on = False                  # the shipped default: required, it stops
        assert spin_until(executor, lambda: robot.last('state') == 'STOPPED'
                          and 'obstacle source lost: obstacles (silent' in robot.diags[-1][2]
                          and 'obstacles: points' in robot.diags[-1][2], 10.0)
        t0 = time.monotonic()
        spin_for(executor, 0.5)
        assert robot.cmds_since(t0) and all(c == (0, 0, 0) for c in robot.cmds_since(t0))
        # a robot without an obstacle sensor opts out: it drives on, with a WARN
        assert robot.set_params(executor, require_obstacle_data=False)[0].successful
        t0 = time.monotonic()

        def warned():
            """Return the first WARN report of stale obstacle data (None before)."""
            return next((d for d in robot.diags if d[0] > t0 and d[1] == 1
                         and 'obstacle_timeout' in d[3]['obstacle_data']), None)
        assert spin_until(executor, lambda: warned() is not None, 10.0)
        assert warned()[3]['state'] == 'NAVIGATING' and 'obstacle data' in warned()[2]
    finally:
        robot.sensor_on = True
        assert robot.set_params(executor, require_obstacle_data=True)[0].successful


def test_sensor_frame_scan_is_refused_with_an_error_then_placed_by_the_mounting(ros):
    executor = ros[0]
    robot = drive(ros)
    try:
        # 0.4 m behind a sensor mounted 0.3 m ahead: 0.1 m behind the centre, inside the robot
        t0 = time.monotonic()
        robot.obstacles([[-0.4, 0.0]], 'base_scan')

        def refused():
            """Return the first report naming the refused frame (None before)."""
            return next((d for d in robot.diags if d[0] > t0 and d[1] == 2     # ERROR
                         and 'base_scan' in d[2]), None)
        assert spin_until(executor, lambda: refused() is not None, 10.0)
        assert refused()[3]['state'] == 'NAVIGATING'       # drives on without those points
        assert robot.set_params(executor, sensor_frame='base_scan', sensor_x=0.3)[0].successful
        assert spin_until(executor, lambda: robot.last('state') == 'STOPPED'
                          and robot.diags[-1][1] == 2
                          and 'robot_radius' in robot.diags[-1][2], 10.0)
    finally:
        robot.obstacles([], 'map')
        assert robot.set_params(executor, sensor_frame='', sensor_x=0.0)[0].successful


def test_floor_returns_are_no_obstacles_with_the_shipped_band(ros):
    executor = ros[0]
    robot = drive(ros)
    try:
        robot.obstacles([[0.1, 0.0, 0.01], [2.0, 1.5, 0.3]], 'base_link')   # floor, inside
        t0 = time.monotonic()
        assert spin_until(executor, lambda: robot.last('state') == 'NAVIGATING'
                          and any(c[0] > 0.1 for c in robot.cmds_since(t0)), 3.0)
        # a band that keeps the floor (in the cloud's frame, as before the height band):
        # the floor return inside the robot stops it
        assert robot.set_params(executor, obstacle_min_height_m=-10.0)[0].successful
        assert spin_until(executor, lambda: robot.diags[-1][1] == 2
                          and 'robot_radius' in robot.diags[-1][2], 3.0)
    finally:
        robot.obstacles([], 'map')
        assert robot.set_params(executor, obstacle_min_height_m=0.05)[0].successful


def head_lidar_corridor(n=20000, seed=1):
    """Return a head lidar's cloud (its own frame, 1.2 m up) of a corridor: 60 % floor."""
    rng = np.random.default_rng(seed)
    n_floor = int(0.6 * n)
    floor = np.column_stack([rng.uniform(-1.0, 8.0, n_floor), rng.uniform(-1.2, 1.2, n_floor),
                             np.full(n_floor, -1.2)])
    n_wall = n - n_floor
    walls = np.column_stack([rng.uniform(-1.0, 8.0, n_wall),
                             np.where(rng.random(n_wall) < 0.5, -1.2, 1.2),
                             rng.uniform(-1.2, 0.8, n_wall)])
    return np.vstack([floor, walls])


def test_a_floor_seeing_3d_lidar_on_the_head_drives_with_its_mounting_given(ros):
    executor = ros[0]
    robot = drive(ros)
    try:
        assert robot.set_params(executor, sensor_frame='head_lidar',
                                sensor_z=1.2)[0].successful
        robot.obstacles(head_lidar_corridor(), 'head_lidar')   # 12 000 floor returns
        t0 = time.monotonic()
        assert spin_until(executor, lambda: len(robot.cmds_since(t0)) > 20, 10.0)
        fast = [c for c in robot.cmds_since(t0)[5:] if c[0] > 0.25]
        assert len(fast) > 10, (robot.cmds_since(t0)[-5:], robot.diags[-1][2])
        assert robot.last('state') == 'NAVIGATING', robot.diags[-1][2]
        # a box on the path, 1.5 m ahead of the robot, seen by the same lidar: stopped short
        box = np.array([[x, y, z] for x in (1.5, 1.55) for y in (-0.1, 0.0, 0.1)
                        for z in (-1.1, -0.9)])
        robot.obstacles(np.vstack([head_lidar_corridor(), box]), 'head_lidar')
        t1 = time.monotonic()
        assert spin_until(executor, lambda: any(
            abs(c[0]) < 0.05 for c in robot.cmds_since(t1 + 1.0)), 15.0), robot.diags[-1][2]
    finally:
        robot.obstacles([], 'map')
        assert robot.set_params(executor, sensor_frame='', sensor_z=0.0)[0].successful


def states_since(robot, t):
    """Return the node-reported diagnostics states after ``t``, in order."""
    return [d[3]['state'] for d in robot.diags if d[0] > t]


def test_a_path_ending_short_of_the_goal_is_reached_at_its_end(ros):
    executor = ros[0]
    robot = drive(ros, path_short_m=0.35)      # a_star_node moved the goal; or a short path
    assert spin_until(executor, lambda: robot.last('goal_shift_m') == '0.350', 10.0)
    assert 'path ends 0.35 m from the goal' in robot.diags[-1][2]
    end_x = robot.path_msg.poses[-1].pose.position.x
    robot.pose = [end_x - 0.5, 0.0, 0.0]       # near the end, to save time
    assert spin_until(executor, lambda: robot.last('state') == 'GOAL_REACHED', 30.0), \
        (robot.pose, robot.diags[-1:])
    assert 'goal reached at the path end, 0.35 m from the requested goal' in robot.diags[-1][2]
    assert abs(robot.pose[0] - end_x) <= 0.1 + 0.05


def test_no_progress_is_an_error_holding_zero_until_the_goal_is_sent_again(ros):
    executor = ros[0]
    robot = drive(ros)
    try:
        assert robot.set_params(executor, movement_time_allowance=2.0)[0].successful
        robot.held = True                      # wheels spin, the robot does not move
        t0 = time.monotonic()
        assert spin_until(executor, lambda: robot.last('state') == 'NO_PROGRESS', 20.0), \
            robot.diags[-1:]
        stalled = next(d for d in robot.diags if d[0] > t0 and d[3]['state'] == 'NO_PROGRESS')
        assert stalled[1] == 2 and 'no progress: moved less than 0.50 m in 2.0 s' in stalled[2]
        t1 = time.monotonic()
        spin_for(executor, 1.0)
        assert robot.cmds_since(t1) and all(c == (0, 0, 0) for c in robot.cmds_since(t1))
        assert set(states_since(robot, t1)) == {'NO_PROGRESS'}
        # a different path (a replan around the blockage) ends it
        detour = np.column_stack([np.linspace(0.0, 6.0, 61), np.zeros(61), np.zeros(61)])
        detour[10:40, 1] = 0.8
        t2 = time.monotonic()
        robot.set_path(detour)
        assert spin_until(executor, lambda: 'NAVIGATING' in states_since(robot, t2), 5.0)
        assert any('progress possible again: a new path' in d[2]
                   for d in robot.diags if d[0] > t2)
        # stalls again (still held); the same goal sent again ends it (as a Nav2 retry)
        assert spin_until(executor, lambda: robot.last('state') == 'NO_PROGRESS', 20.0)
        robot.held = False
        t3 = time.monotonic()
        robot.send_goal(robot.goal_msg.pose.position.x)
        assert spin_until(executor, lambda: 'NAVIGATING' in states_since(robot, t3)
                          and any(c[0] > 0.1 for c in robot.cmds_since(t3)), 5.0)
    finally:
        robot.held = False
        assert robot.set_params(executor, movement_time_allowance=10.0)[0].successful


def test_cancel_topic_and_service_go_back_to_idle(ros):
    executor = ros[0]
    robot = drive(ros)
    t0 = time.monotonic()
    robot.cancel_pub.publish(Empty())          # default (reliable, volatile) publisher
    assert spin_until(executor, lambda: robot.last('state') == 'IDLE', 5.0), robot.diags[-1:]
    t1 = time.monotonic()
    spin_for(executor, 0.5)
    assert robot.cmds_since(t1) and all(c == (0, 0, 0) for c in robot.cmds_since(t1))
    first, all_zero_after = first_zero_and_after(robot.cmds_since(t0))
    assert all_zero_after, robot.cmds_since(t0)
    robot = drive(ros)
    assert robot.cancel_client.wait_for_service(timeout_sec=10.0)
    future = robot.cancel_client.call_async(Trigger.Request())
    assert spin_until(executor, future.done, 10.0)
    assert future.result().success and future.result().message == 'goal cancelled, IDLE'
    assert spin_until(executor, lambda: robot.last('state') == 'IDLE', 5.0)
    future = robot.cancel_client.call_async(Trigger.Request())
    assert spin_until(executor, future.done, 10.0)
    assert future.result().message == 'no goal to cancel, IDLE'


def test_odometry_is_forwarded_to_the_planner_at_planner_odom_rate_hz(ros):
    # A planner on a base station takes this 5 Hz copy (planner/odom), not the 50 Hz odom.
    executor, nodes, robots = ros
    nodes.get('/robot1')
    robot = robots['/robot1']
    robot.odom_mode = 'ok'
    forwarded, first = [], len(robot.odom_sent)
    sub = robot.create_subscription(Odometry, 'planner/odom', forwarded.append,
                                    qos_profile_sensor_data)      # as a_star_node does
    try:
        assert spin_until(executor, lambda: len(forwarded) >= 6, DISCOVERY_S)
        stamps = [m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in forwarded]
        gaps = np.diff(stamps)
        # each is an odometry message as received (its stamp), sent once, about one per
        # 0.2 s: a loaded node forwards fewer, never more (a starved timer fires late and
        # then on its period again, so one gap may be short: the mean is checked)
        assert gaps.min() > 0.0 and np.mean(gaps) >= 0.18, gaps
        # a copy of messages the robot sent (as the robot published them: a subscription
        # of the test's own can miss some on a loaded machine), not one of each; a loaded
        # robot sends fewer than its 50 Hz, so the ratio is checked loosely
        sent = set(robot.odom_sent)
        assert all((m.header.stamp.sec, m.header.stamp.nanosec) in sent
                   for m in forwarded), 'forwarded a message the robot never sent'
        assert len(robot.odom_sent) - first >= 2 * len(forwarded[1:]), (
            len(robot.odom_sent) - first, len(forwarded))
        assert forwarded[-1].header.frame_id == 'map'
        assert forwarded[-1].child_frame_id == 'base_link'
    finally:
        robot.destroy_subscription(sub)


def test_one_controller_on_the_fatrop_fallback_does_not_stop_the_start_up(monkeypatch):
    # the acados build of one mode failed (its make killed by a Ctrl-C, a compile error),
    # the other's did not: one WARN and one INFO line from the same place, which rclpy
    # refused ('Logger severity cannot be changed between calls'): mpc_node did not start
    from a_star_mpc_planner.control.mpc.tracking import MPCTracker
    from a_star_mpc_planner.ros.mpc_node import MPCNode
    monkeypatch.setattr(MPCTracker, 'solver_summary', property(
        lambda self: 'fatrop sx (jit off) [acados unavailable: make killed]'))
    with ros_context() as (context, executor):
        params = os.path.join(PACKAGE_DIR, 'config', 'planner_params_default.yaml')
        node = MPCNode(context=context, cli_args=['--ros-args', '--params-file', params])
        executor.add_node(node)         # it started: both controllers built and logged
        node.stop()


def test_one_of_two_sensors_dies_the_robot_stops_and_the_diagnostics_name_it(ros):
    # a cloud on obstacles and a LaserScan on scan: the scanner goes silent
    executor, nodes, robots = ros
    ns = '/twosensors'
    robot = robot_on(executor, robots, ns)
    scanner = Node('scanner', namespace=ns, context=robot.context)
    scan_pub = scanner.create_publisher(LaserScan, 'scan', qos_profile_sensor_data)
    scanning = [True]

    def publish_scan():
        if scanning[0]:
            scan_pub.publish(LaserScan(header=Header(frame_id='base_link'),
                                       angle_min=-1.0, angle_max=1.0, angle_increment=0.5,
                                       range_min=0.1, range_max=10.0,
                                       ranges=[math.inf] * 5))     # nothing in sight
    scanner.create_timer(0.1, publish_scan)
    executor.add_node(scanner)
    try:
        nodes.get(ns, '-p', 'scan_topic:=scan')
        drive(ros, ns)
        scanning[0] = False
        t0 = time.monotonic()
        assert spin_until(executor, lambda: robot.last('state') == 'STOPPED'
                          and 'scan: points' in robot.diags[-1][2], 10.0), robot.diags[-1:]
        assert 'obstacles:' not in robot.diags[-1][2]             # the cloud is fresh
        assert spin_until(executor, lambda: any(
            c == (0.0, 0.0, 0.0) for c in robot.cmds_since(t0)), 5.0)
        scanning[0] = True                         # it comes back: the robot drives again
        assert spin_until(executor, lambda: robot.last('state') == 'NAVIGATING', 10.0)
    finally:
        executor.remove_node(scanner)
        scanner.destroy_node()


def floor_and_box_cloud(sensor_z_m):
    """Return a head lidar's cloud in its frame: the floor 0-4 m ahead, a box 3 m aside."""
    x, y = np.meshgrid(np.arange(0.3, 4.0, 0.05), np.arange(-2.0, 2.0, 0.05))
    floor = np.column_stack([x.ravel(), y.ravel(), np.full(x.size, -sensor_z_m)])
    box = np.array([[0.5, 3.0, z - sensor_z_m] for z in np.arange(0.1, 1.0, 0.1)])
    return np.vstack([floor, box])          # 5 920 floor points: the floor is no obstacle


def test_named_sources_a_floor_seeing_head_lidar_drives_and_a_dead_scan_is_named(ros):
    # obstacle_sources: a 3-D lidar at 1.2 m with the shipped bands and its mounting, and a
    # LaserScan with its own timeout; the scan dies: STOPPED, naming it
    executor, nodes, robots = ros
    ns = '/namedsources'
    robot = robot_on(executor, robots, ns)
    robot.sensor_on = False               # its cloud on obstacles is no source here
    sensors = Node('sensors', namespace=ns, context=robot.context)
    cloud_pub = sensors.create_publisher(PointCloud2, 'head/points', qos_profile_sensor_data)
    scan_pub = sensors.create_publisher(LaserScan, 'scan', qos_profile_sensor_data)
    cloud = floor_and_box_cloud(1.2)
    scanning = [True]

    def publish():
        header = Header(frame_id='livox_frame', stamp=sensors.get_clock().now().to_msg())
        cloud_pub.publish(xy_to_pointcloud2(cloud, header))
        if scanning[0]:
            scan_pub.publish(LaserScan(header=Header(frame_id='base_link', stamp=header.stamp),
                                       angle_min=-1.0, angle_max=1.0, angle_increment=0.5,
                                       range_min=0.1, range_max=10.0, ranges=[math.inf] * 5))
    sensors.create_timer(0.1, publish)
    executor.add_node(sensors)
    timeout_s = scaled(0.5)
    try:
        nodes.get(ns, '-p', 'obstacle_sources:=head_lidar, front_scan',
                  '-p', 'head_lidar.topic:=head/points',
                  '-p', 'head_lidar.sensor_frame:=livox_frame',
                  '-p', 'head_lidar.sensor_z:=1.2', '-p', 'front_scan.topic:=scan',
                  '-p', 'front_scan.type:=scan', '-p', f'front_scan.timeout_s:={timeout_s:.2f}')
        drive(ros, ns)                    # the floor is no obstacle: it drives
        t0 = time.monotonic()
        assert spin_until(executor, lambda: max(
            (c[0] for c in robot.cmds_since(t0)), default=0.0) > 0.3, 10.0), robot.diags[-1:]
        assert robot.last('obstacle_data') == 'ok', robot.diags[-1]
        scanning[0] = False
        t1 = time.monotonic()
        assert spin_until(executor, lambda: robot.last('state') == 'STOPPED' and robot.diags[-1][
            2].startswith('obstacle source lost: front_scan (silent'), 10.0), robot.diags[-1:]
        assert 'head_lidar' not in robot.diags[-1][2].split('(', 1)[1].split(')')[0]
        assert 'front_scan: points' in robot.diags[-1][2]       # and why: its points' age
        assert spin_until(executor, lambda: any(
            c == (0.0, 0.0, 0.0) for c in robot.cmds_since(t1)), 5.0)
        scanning[0] = True                # it comes back: the robot drives again
        assert spin_until(executor, lambda: robot.last('state') == 'NAVIGATING', 10.0)
    finally:
        executor.remove_node(sensors)
        sensors.destroy_node()
