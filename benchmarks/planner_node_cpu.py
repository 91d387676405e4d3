#!/usr/bin/env python3
"""
a_star_node's CPU at 10 Hz of scans on the warehouse map, over real DDS, today's code beside.

Each a_star_node runs as a subprocess in a namespace and ROS domain of its own, from a
source tree: this one, and today's (``git archive`` of ``--baseline-ref`` into a temporary
folder), each with its own default parameters. This process is the robot: it publishes
the warehouse map (latched), odometry at 20 Hz at the start, the goal across the map and,
at ``--scan-hz``, a scene of obstacle points: one person-sized cluster of 10 points standing
on the first path (the issue's case), plus a person of 10 points walking across an aisle
at 1 m/s. Per node:

- ``cpu%``: the node's user + system time from /proc/<pid>/stat over the window, in % of
  one core;
- ``reroute s``: from the first scan to the first path that keeps 0.25 m from the cluster;
- ``paths``: paths received in the window.

    python benchmarks/planner_node_cpu.py [--seconds 15] [--scan-hz 10] [--baseline-ref COMMIT]
"""

import argparse
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path[:0] = [ROOT, os.path.join(ROOT, 'benchmarks')]
os.environ['ROS_DOMAIN_ID'] = str(100 + os.getpid() % 100)

import rclpy  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.qos import qos_profile_sensor_data  # noqa: E402
from geometry_msgs.msg import PoseStamped  # noqa: E402
from nav_msgs.msg import OccupancyGrid, Odometry, Path  # noqa: E402
from sensor_msgs.msg import PointCloud2  # noqa: E402
from std_msgs.msg import Header  # noqa: E402

from a_star_mpc_planner.ros.messages import (occupancy_grid, path_to_array,  # noqa: E402
                                             quaternion_from_yaw, xy_to_pointcloud2)
from a_star_mpc_planner.ros.qos import LATCHED_QOS  # noqa: E402
from proc_stats import cpu_seconds  # noqa: E402
from warehouse import crossings, RES, warehouse_costmap, warehouse_map  # noqa: E402

# Today's code: the commit this work started from (before issue 23).
BASELINE_REF = '693b2f4e287380f1585cef55a44a084d064e079e'


class Robot(Node):
    """Map, odometry, goal and scans for one a_star_node; records the paths it sends."""

    def __init__(self, namespace: str, scan_hz: float):
        super().__init__('planner_cpu_robot', namespace=namespace)
        costmap = warehouse_costmap()
        (self.start, self.goal), = crossings(costmap)[:1]
        self.paths = []                          # (arrival, (K, 2) path)
        self.cluster = None                      # set from the first path
        self.first_scan = None
        self._map = self.create_publisher(OccupancyGrid, 'map', LATCHED_QOS)
        self._odom = self.create_publisher(Odometry, 'odom', qos_profile_sensor_data)
        self._goal = self.create_publisher(PoseStamped, 'goal_pose', 10)
        self._cloud = self.create_publisher(PointCloud2, 'obstacles', qos_profile_sensor_data)
        self.create_subscription(Path, 'a_star/path', self._on_path, 10)
        header = Header(frame_id='map')
        self._map.publish(occupancy_grid(warehouse_map(), RES, (0.0, 0.0, 0.0), header))
        self.create_timer(0.05, self._on_odom)
        self.create_timer(1.0 / scan_hz, self._on_scan)
        self.create_timer(0.5, self._on_goal)

    def _on_path(self, msg):
        path, _ = path_to_array(msg)
        self.paths.append((time.monotonic(), path[:, :2]))
        if self.cluster is None and len(path) > 400:
            self.cluster = path[300, :2] + np.array(
                [[dx, dy] for dx in (-0.15, 0.0, 0.15) for dy in (-0.15, 0.0, 0.15)]
                + [[0.0, 0.2]])

    def _on_odom(self):
        msg = Odometry(header=Header(frame_id='map'), child_frame_id='base_link')
        msg.pose.pose.position.x, msg.pose.pose.position.y = self.start
        msg.pose.pose.orientation = quaternion_from_yaw(0.0)
        self._odom.publish(msg)

    def _on_goal(self):
        if not self.paths:
            goal = PoseStamped(header=Header(frame_id='map'))
            goal.pose.position.x, goal.pose.position.y = self.goal
            goal.pose.orientation.w = 1.0
            self._goal.publish(goal)

    def _on_scan(self):
        if self.cluster is None:
            return
        now = time.monotonic()
        self.first_scan = self.first_scan or now
        walk = (now - self.first_scan) % 3.0            # across a 3 m cross aisle, 1 m/s
        person = self.cluster[:9] + [10.0, -1.5 + walk]
        points = np.vstack([self.cluster, person])
        self._cloud.publish(xy_to_pointcloud2(points, Header(frame_id='map')))

    def reroute_s(self) -> float:
        """Seconds from the first scan to the first path 0.25 m clear of the cluster."""
        for arrival, path in self.paths:
            if self.first_scan and arrival > self.first_scan and len(path):
                gap = np.hypot(*(path[:, None, :] - self.cluster[None]).transpose(2, 0, 1))
                if gap.min() > 0.25:
                    return arrival - self.first_scan
        return float('nan')


def measure(tree: str, label: str, seconds: float, scan_hz: float) -> dict:
    """Run the a_star_node of source tree ``tree`` against the robot; return its figures."""
    namespace = f'/planner_cpu_{label}_{os.getpid()}'
    env = dict(os.environ, PYTHONPATH=tree + os.pathsep + os.environ.get('PYTHONPATH', ''))
    cmd = [sys.executable, '-m', 'a_star_mpc_planner.ros.a_star_node', '--ros-args',
           '--params-file', os.path.join(tree, 'config', 'planner_params_default.yaml'),
           '-r', f'__ns:={namespace}', '--log-level', 'warn']
    proc = subprocess.Popen(cmd, cwd=tree, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.STDOUT)
    rclpy.init()
    robot = Robot(namespace, scan_hz)
    executor = SingleThreadedExecutor()
    executor.add_node(robot)
    try:
        deadline = time.monotonic() + 120.0              # start-up, numba compile or load
        while time.monotonic() < deadline and robot.first_scan is None:
            executor.spin_once(timeout_sec=0.01)
        if robot.first_scan is None:
            raise RuntimeError(f'{label}: a_star_node sent no path')
        start, cpu0, paths0 = time.monotonic(), cpu_seconds(proc.pid), len(robot.paths)
        while time.monotonic() < start + seconds:
            executor.spin_once(timeout_sec=0.005)
        wall, cpu = time.monotonic() - start, cpu_seconds(proc.pid) - cpu0
    finally:
        executor.shutdown()
        robot.destroy_node()
        rclpy.shutdown()
        proc.terminate()
        proc.wait(timeout=20)
    return {'cpu': 100.0 * cpu / wall, 'reroute': robot.reroute_s(),
            'paths': len(robot.paths) - paths0}


def baseline_tree(ref: str, folder: str) -> str:
    """Export ``ref`` of this repository into ``folder`` (a source tree); return it."""
    archive = subprocess.run(['git', '-C', ROOT, 'archive', ref], check=True,
                             capture_output=True).stdout
    subprocess.run(['tar', '-x', '-C', folder], input=archive, check=True)
    return folder


def run(seconds: float, scan_hz: float, baseline_ref: str):
    """Measure this tree's node and today's; print both and the ratio."""
    print(f'a_star_node over DDS on the {warehouse_map().shape} warehouse map, scans at '
          f'{scan_hz:g} Hz, {seconds:g} s window; load average {os.getloadavg()[0]:.2f}')
    with tempfile.TemporaryDirectory(prefix='planner_cpu_') as folder:
        rows = [('this tree', measure(ROOT, 'new', seconds, scan_hz)),
                (f'today ({baseline_ref})', measure(baseline_tree(baseline_ref, folder),
                                                    'today', seconds, scan_hz))]
    print(f'{"node":24s} {"cpu%":>6s} {"reroute s":>9s} {"paths":>6s}')
    for label, r in rows:
        print(f'{label:24s} {r["cpu"]:6.1f} {r["reroute"]:9.2f} {r["paths"]:6d}')
    ratio = rows[0][1]['cpu'] / max(rows[1][1]['cpu'], 1e-9)
    print(f'cpu ratio new / today {ratio:.3f}; target <= 15 % of one core: '
          f'{"met" if rows[0][1]["cpu"] <= 15.0 else "NOT met"}; load average now '
          f'{os.getloadavg()[0]:.2f}')
    return rows


def main():
    """Parse the arguments and run."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    ap.add_argument('--seconds', type=float, default=15.0)
    ap.add_argument('--scan-hz', type=float, default=10.0)
    ap.add_argument('--baseline-ref', default=BASELINE_REF)
    args = ap.parse_args()
    run(args.seconds, args.scan_hz, args.baseline_ref)


if __name__ == '__main__':
    main()
