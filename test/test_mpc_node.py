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
from nav_msgs.msg import Odometry, Path
import numpy as np
import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Bool, Header, String
from visualization_msgs.msg import MarkerArray

from a_star_mpc_planner.ros_msgs import array_to_path, quaternion_from_yaw, xy_to_pointcloud2
from ros_test_utils import node_process, PACKAGE_DIR, ros_context, spin_for, spin_until

RATE_HZ = 8.0                # not the default (10), to see the parameter work
PATH_LENGTH_M = 6.0
DISCOVERY_S = 30.0           # node start-up (both trackers built) plus DDS discovery
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)


class FakeRobot(Node):
    """Inputs for one mpc_node, and a kinematic robot driven by its cmd_vel."""

    def __init__(self, context, namespace):
        super().__init__('fake_robot', namespace=namespace, context=context)
        self.pose = [0.0, 0.0, 0.0]
        self.twist = [0.0, 0.0, 0.0]
        self.odom_mode = 'ok'              # 'ok', 'off' (silent) or 'nan'
        self.held = False                  # True: the robot ignores cmd_vel (held in place)
        self.path_msg = self.goal_msg = None
        self.cmds, self.diags, self.states = [], [], []
        self._odom_pub = self.create_publisher(Odometry, 'odom', 10)
        self._path_pub = self.create_publisher(Path, 'a_star/path', 10)
        self._goal_pub = self.create_publisher(PoseStamped, 'goal_pose', 10)
        self._estop_pub = self.create_publisher(Bool, 'mpc/estop', LATCHED)
        self._cloud_pub = self.create_publisher(PointCloud2, 'obstacles', 10)
        self.predicted, self.markers = [], []
        self.create_subscription(Path, 'mpc/predicted_path', self.predicted.append, 10)
        self.create_subscription(MarkerArray, 'mpc/markers', self.markers.append, 10)
        self.create_subscription(Twist, 'mpc/cmd_vel', self._on_cmd, 10)
        self.create_subscription(DiagnosticArray, 'mpc/diagnostics', self._on_diag, 10)
        self.create_subscription(String, 'navigation/state',
                                 lambda m: self.states.append(m.data), 10)
        self._dt = 0.02
        self.create_timer(self._dt, self._step)
        self.create_timer(0.5, self._republish_path)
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
        x, y, yaw = self.pose
        vx, vy, wz = (0.0, 0.0, 0.0) if self.held else self.twist
        self.pose = [x + (vx * math.cos(yaw) - vy * math.sin(yaw)) * self._dt,
                     y + (vx * math.sin(yaw) + vy * math.cos(yaw)) * self._dt,
                     yaw + wz * self._dt]
        if self.odom_mode == 'off':
            return
        msg = Odometry(header=Header(frame_id='map', stamp=self.get_clock().now().to_msg()),
                       child_frame_id='base_link')
        bad = math.nan if self.odom_mode == 'nan' else 0.0
        msg.pose.pose.position.x = self.pose[0] + bad
        msg.pose.pose.position.y = self.pose[1]
        msg.pose.pose.orientation = quaternion_from_yaw(self.pose[2])
        msg.twist.twist.linear.x, msg.twist.twist.linear.y = vx, vy
        msg.twist.twist.angular.z = wz
        self._odom_pub.publish(msg)

    def _republish_path(self):
        # like a planner that replans; the goal is resent too, so it survives DDS discovery
        # (mpc_node ignores a goal equal to its current one)
        if self.path_msg is not None:
            self._path_pub.publish(self.path_msg)
            self._goal_pub.publish(self.goal_msg)

    # scenario ---------------------------------------------------------------------------
    def obstacles(self, points, frame_id):
        self._cloud_pub.publish(xy_to_pointcloud2(np.asarray(points, dtype=float).reshape(-1, 2),
                                                  Header(frame_id=frame_id)))

    def estop(self, active):
        self._estop_pub.publish(Bool(data=active))

    def start(self, goal_x):
        """Put the robot at the origin, facing +x, with a straight path to (goal_x, 0)."""
        self.pose, self.twist, self.odom_mode = [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], 'ok'
        self.held = False
        self.estop(False)
        n = 61
        header = Header(frame_id='map')
        self.path_msg = array_to_path([[goal_x * i / (n - 1), 0.0, 0.0] for i in range(n)],
                                      header)
        self._path_pub.publish(self.path_msg)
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
            nodes.get(ns)                    # both start (and build trackers) in parallel
            robots[ns] = FakeRobot(context, ns)
            executor.add_node(robots[ns])
        try:
            yield executor, nodes, robots
        finally:
            for robot in robots.values():
                robot.destroy_node()
            nodes.close()


_goal_counter = [0]


def drive(ros, ns='/robot1'):
    """Start a fresh scenario on ``ns``; wait until the robot moves forward; return the robot."""
    executor, nodes, robots = ros
    proc = nodes.get(ns)
    robot = robots[ns]
    _goal_counter[0] += 1
    robot.start(PATH_LENGTH_M + 0.01 * _goal_counter[0])     # always a new goal
    t0 = time.monotonic()
    moving = spin_until(executor, lambda: robot.last('state') == 'NAVIGATING'
                        and any(c[0] > 0.1 for c in robot.cmds_since(t0)), DISCOVERY_S)
    assert moving, (f'{ns} never drove: last diagnostics {robot.diags[-1:]}, '
                    f'process alive: {proc.poll() is None}')
    return robot


def test_straight_path_forward_command_and_diagnostics_at_rate(ros):
    executor = ros[0]
    robot = drive(ros)
    t0 = time.monotonic()
    spin_for(executor, 3.0)
    diags = [d for d in robot.diags if d[0] > t0]
    cmds = robot.cmds_since(t0)
    # the median period between the node's own stamps: robust to a few cycles stretched
    # by a loaded machine, and it still tells 8 Hz from the default 10 Hz
    period = float(np.median(np.diff([d[4] for d in diags])))
    assert 0.85 / RATE_HZ <= period <= 1.15 / RATE_HZ, period
    assert len(diags) >= 0.5 * 3.0 * RATE_HZ and abs(len(cmds) - len(diags)) <= 2
    assert all(c[0] > 0.1 and abs(c[1]) < 0.05 and abs(c[2]) < 0.1 for c in cmds[2:]), cmds
    _, level, _, values, _ = diags[-1]
    assert level == 0 and values['state'] == 'NAVIGATING' and values['success'] == 'true'
    for key in ('mode', 'state', 'success', 'solve_ms', 'solve_ms_p50', 'solve_ms_p95',
                'iterations', 'cost', 'progress_m', 'contour_error_m', 'lag_error_m',
                'vx_max_eff', 'consecutive_failures', 'distance_to_goal_m',
                'deadline_misses', 'clamped_commands'):
        assert key in values, key
    assert float(values['progress_m']) > 0.0 and robot.pose[0] > 0.2
    assert len(robot.predicted[-1].poses) == 51                 # mpc_N + 1
    assert robot.predicted[-1].header.frame_id == 'map'
    assert {m.ns for m in robot.markers[-1].markers} == {
        'predicted_path', 'obstacles_barrier', 'reference_point', 'moving_obstacles_predicted'}


def test_estop_stops_within_one_cycle_and_release_resumes(ros):
    executor = ros[0]
    robot = drive(ros)
    t0 = time.monotonic()
    robot.estop(True)
    assert spin_until(executor, lambda: len(robot.cmds_since(t0)) >= 8, 3.0)
    cmds = robot.cmds_since(t0)
    first_zero = next(i for i, c in enumerate(cmds) if c == (0.0, 0.0, 0.0))
    # at most the cycle running when the e-stop arrived (and one command in transit)
    assert first_zero <= 2, cmds
    assert all(c == (0.0, 0.0, 0.0) for c in cmds[first_zero:]), cmds
    assert robot.last('state') == 'STOPPED' and 'e-stop' in robot.diags[-1][2]
    t1 = time.monotonic()
    robot.estop(False)
    assert spin_until(executor, lambda: any(c[0] > 0.1 for c in robot.cmds_since(t1)), 3.0)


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
    CAP = 0.32                     # above the tracking mode's v_ref (0.30), which must stay <= it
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
        assert spin_until(executor, lambda: len(robot.cmds_since(t1)) >= 12, 3.0)
        cmds = robot.cmds_since(t1)[2:]             # the cycle in flight may predate it
        assert all(c[0] <= CAP + 1e-9 for c in cmds), cmds
        assert max(c[0] for c in cmds) > CAP - 0.05, cmds
        assert float(robot.last('vx_max_eff')) == pytest.approx(CAP)
    finally:
        assert robot.set_params(executor, mpc_vx_max=0.45)[0].successful
    t1 = time.monotonic()
    assert spin_until(executor, lambda: any(c[0] > 0.2 for c in robot.cmds_since(t1)), 3.0)


def test_horizon_change_rebuilds_after_a_zero_command(ros):
    executor = ros[0]
    robot = drive(ros)
    t0 = time.monotonic()
    try:
        assert robot.set_params(executor, mpc_N=30)[0].successful
        assert spin_until(executor, lambda: len(robot.predicted[-1].poses) == 31
                          and robot.last('state') == 'NAVIGATING', 20.0)
        assert any('rebuilding the tracker NLP (N changed)' in d[2]
                   for d in robot.diags if d[0] > t0)
        assert (0.0, 0.0, 0.0) in robot.cmds_since(t0)   # the hold before the blocking rebuild
    finally:
        assert robot.set_params(executor, mpc_N=50)[0].successful
        assert spin_until(executor, lambda: len(robot.predicted[-1].poses) == 51, 20.0)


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
        tracking = [d[3] for d in robot.diags if d[0] > t1]
        assert tracking and all(d['mode'] == 'tracking' and d['success'] == 'true'
                                for d in tracking), tracking
        assert all(c[0] > 0.1 for c in robot.cmds_since(t1)[1:])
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
    finally:
        robot.destroy_timer(timer)
        robot.held = False
        robot.obstacles([], 'map')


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
    assert all(c[0] > 0.1 for c in robot2.cmds_since(t0)), robot2.cmds_since(t0)
    assert all(c == (0.0, 0.0, 0.0) for c in robot1.cmds_since(t0)[2:])
    robot1.estop(False)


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
        proc.wait(timeout=30)
    assert proc.returncode != 0
    assert 'mpc_mode must be one of' in proc.output, proc.output


def test_launch_file_compiles(tmp_path):
    py_compile.compile(os.path.join(PACKAGE_DIR, 'launch', 'mpc_node.launch.py'),
                       cfile=str(tmp_path / 'launch.pyc'), doraise=True)
