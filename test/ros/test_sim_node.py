"""sim_node over real DDS: map, odometry at rate, lidar cloud, commands, collisions."""

import os
import py_compile
import subprocess
import sys
import time

from a_star_mpc_planner.common.param_fields import load_node_params, yaml_mismatches
from a_star_mpc_planner.ros.messages import pointcloud2_to_xy, pose_array_to_xy
from a_star_mpc_planner.simulation.sim_node_config import sim_node_param_groups
from geometry_msgs.msg import PoseArray, Twist
from nav_msgs.msg import OccupancyGrid, Odometry
import numpy as np
import pytest
import rclpy
from rclpy.qos import DurabilityPolicy, qos_profile_sensor_data, QoSProfile, ReliabilityPolicy
from machine_speed import scaled
from ros_test_utils import (DEFAULT_PARAMS, node_process, PACKAGE_DIR, ros_context, spin_for,
                            spin_until)
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Float64, String

pytestmark = pytest.mark.ros      # rclpy / DDS: deselect with -m 'not ros'

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)


def test_params_file_section_matches_the_declared_parameters():
    values = load_node_params(DEFAULT_PARAMS, 'sim_node')
    specs = [s for _, group_specs in sim_node_param_groups().values() for s in group_specs]
    assert yaml_mismatches(values, specs) == []


class _Client:
    """The test's side: sends commands and records what sim_node publishes."""

    def __init__(self, context, executor):
        self.node = rclpy.create_node('sim_test_client', context=context)
        executor.add_node(self.node)
        self.executor = executor
        self.odom, self.maps, self.clouds, self.collisions, self.clearance = [], [], [], [], []
        n = self.node
        self.cmd_pub = n.create_publisher(Twist, 'mpc/cmd_vel', 10)
        n.create_subscription(Odometry, 'odom', self._on_odom, qos_profile_sensor_data)
        n.create_subscription(OccupancyGrid, 'map', self.maps.append, LATCHED)
        n.create_subscription(PointCloud2, 'obstacles', self.clouds.append,
                              qos_profile_sensor_data)
        n.create_subscription(String, 'sim/collision', self.collisions.append, 10)
        n.create_subscription(Float64, 'sim/clearance', self.clearance.append, 10)
        self.people = []
        n.create_subscription(PoseArray, 'sim/people', self.people.append, 10)

    def _on_odom(self, msg):
        self.odom.append((time.monotonic(), msg))

    def spin_until(self, predicate, timeout_s):
        return spin_until(self.executor, predicate, timeout_s)

    def drive(self, vx, vy, wz, duration_s):
        """Publish a command at 20 Hz for ``duration_s`` while spinning."""
        end = time.monotonic() + duration_s
        while time.monotonic() < end:
            self.cmd_pub.publish(Twist(linear=_vec(vx, vy), angular=_vec(0.0, 0.0, wz)))
            spin_for(self.executor, 0.05)

    def pose(self):
        p = self.odom[-1][1].pose.pose.position
        return np.array([p.x, p.y])

    def speed(self):
        t = self.odom[-1][1].twist.twist
        return float(np.hypot(t.linear.x, t.linear.y))


def _vec(x, y, z=0.0):
    from geometry_msgs.msg import Vector3
    return Vector3(x=float(x), y=float(y), z=float(z))


@pytest.fixture(scope='module')
def sim():
    with ros_context() as (context, executor), \
            node_process('sim_node', '-p', 'world:=open_room') as proc:
        client = _Client(context, executor)
        assert client.spin_until(lambda: len(client.odom) > 5 and client.maps, 30.0), \
            'sim_node published no odom/map'
        yield client, proc
        assert proc.poll() is None, 'sim_node died'


def test_map_and_odometry_frames_and_rate(sim):
    client, _ = sim
    grid = client.maps[-1]
    assert (grid.info.width, grid.info.height) == (160, 120)
    assert grid.info.resolution == pytest.approx(0.05) and grid.header.frame_id == 'map'
    data = np.array(grid.data, dtype=np.int8).reshape(120, 160)
    assert data[0].min() == 100 and data[60, 80] == 0
    odom = client.odom[-1][1]
    assert odom.header.frame_id == 'map' and odom.child_frame_id == 'base_link'
    np.testing.assert_allclose(client.pose(), (1.0, 1.0), atol=1e-6)    # the world's start
    start = len(client.odom)
    spin_for(client.executor, 2.0)
    # The node's own timing: the median period between the stamps of the odometry received
    # (a loaded test process drops best-effort messages, which a count would take for a
    # slower node; the median stands while most consecutive pairs arrive).
    stamps = [m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for _, m in client.odom[start:]]
    assert len(stamps) > 20, f'{len(stamps)} odometry messages in 2 s'
    period = float(np.median(np.diff(stamps)))
    assert 0.85 / 50.0 <= period <= 1.15 / 50.0, f'odom every {1e3 * period:.1f} ms, expected 20'


def test_the_people_are_published_in_world_order(sim):
    client, _ = sim
    assert client.spin_until(lambda: len(client.people) > 2, 10.0), 'no sim/people'
    first = pose_array_to_xy(client.people[0])
    assert client.spin_until(lambda: not np.allclose(pose_array_to_xy(client.people[-1]),
                                                     first), 10.0), 'the person stands still'
    xy = pose_array_to_xy(client.people[-1])
    assert xy.shape == (1, 2) and client.people[-1].header.frame_id == 'map'
    assert 1.0 <= xy[0, 0] <= 3.0 and xy[0, 1] == pytest.approx(5.0)   # its waypoints' line


def test_lidar_cloud_is_in_the_map_frame_on_the_walls(sim):
    client, _ = sim
    assert client.spin_until(lambda: client.clouds, 10.0)
    cloud = client.clouds[-1]
    assert cloud.header.frame_id == 'map'
    points, dropped = pointcloud2_to_xy(cloud)
    assert dropped == 0 and len(points) > 100
    # Every hit lies on the border walls (inner faces at 0.05 and 7.95 / 5.95) or the mover.
    on_wall = ((np.abs(points[:, 0] - 0.05) < 0.03) | (np.abs(points[:, 1] - 0.05) < 0.03)
               | (np.abs(points[:, 0] - 7.95) < 0.03) | (np.abs(points[:, 1] - 5.95) < 0.03))
    on_mover = np.abs(points[:, 1] - 5.0) < 0.25
    assert np.all(on_wall | on_mover)
    assert on_wall.sum() > 0.8 * len(points)


def test_command_moves_the_robot_and_a_stale_command_stops_it(sim):
    client, _ = sim
    before = client.pose()
    client.drive(0.3, 0.0, 0.0, 1.5)
    moved = client.pose() - before
    assert 0.25 < moved[0] < 0.5 and abs(moved[1]) < 0.01
    assert client.spin_until(lambda: client.speed() < 1e-3, 2.0), 'no stop after cmd_timeout'
    assert client.clearance and client.clearance[-1].data > 0.5
    client.drive(float('nan'), 0.0, 0.0, 0.5)                   # ignored: robot stays still
    assert client.speed() < 1e-3 and client.collisions == []


def test_driving_into_a_wall_reports_one_collision(sim):
    client, proc = sim
    client.drive(-0.5, 0.0, 0.0, 3.0)    # from x ~ 1.4 back into the wall at x = 0.05
    assert client.spin_until(lambda: client.collisions, 3.0), 'no collision reported'
    assert len(client.collisions) == 1 and 'with map' in client.collisions[0].data
    assert client.clearance[-1].data < 0.0
    assert proc.poll() is None


def test_unknown_world_exits_with_a_clear_error():
    out = subprocess.run([sys.executable, '-m', 'a_star_mpc_planner.ros.sim_node', '--ros-args',
                          '-p', 'world:=no_such_world'], capture_output=True, text=True,
                         timeout=scaled(60))
    assert out.returncode != 0
    assert "unknown world 'no_such_world'" in out.stderr


def test_full_stack_launch_file_compiles(tmp_path):
    # PyPI has no ROS launch here, so the launch file can only be checked to compile.
    py_compile.compile(os.path.join(PACKAGE_DIR, 'launch', 'full_stack.launch.py'),
                       cfile=str(tmp_path / 'launch.pyc'), doraise=True)
