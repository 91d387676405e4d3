#!/usr/bin/env python3
"""
mpc_node's end-to-end latency and CPU over real DDS, per backend and control rate.

mpc_node runs as a subprocess (default parameters plus ``mpc_backend`` and ``mpc_rate_hz``)
in its own namespace and ROS domain; this process is the robot: it publishes the S-curve
path, its goal and obstacle points, and odometry at ``--odom-hz`` from a kinematic robot
driven by the cmd_vel it receives. Every odometry message is stamped (its publish time,
kept here) and made unique by a sub-millimetre offset, so the state a cycle used is read
back from the first pose of the cycle's predicted path, which the node publishes just
before that cycle's cmd_vel. Per cycle:

the latency from the publish of the odometry the cycle used to the arrival of the cycle's
cmd_vel (the one nearest in time to its prediction; cycles are >= 10 ms apart, a cycle's
two messages < 1 ms). It includes the odometry's wait for the next cycle (< one odometry
period), the cycle (the node's solve_ms is reported beside it) and DDS both ways.

CPU is mpc_node's user + system time from /proc/<pid>/stat over the measuring window.

    python benchmarks/node_latency.py [--backends acados fatrop] [--rates 10 50] [--seconds 12]
"""

import argparse
import bisect
import math
import os
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PARAMS = os.path.join(ROOT, 'config', 'planner_params_default.yaml')
sys.path[:0] = [ROOT, os.path.join(ROOT, 'benchmarks')]
# a domain of its own: other processes' DDS traffic on this machine stays out
os.environ['ROS_DOMAIN_ID'] = str(100 + os.getpid() % 100)

import rclpy  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.qos import qos_profile_sensor_data  # noqa: E402
from geometry_msgs.msg import PoseStamped, Twist  # noqa: E402
from nav_msgs.msg import Odometry, Path  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from sensor_msgs.msg import PointCloud2  # noqa: E402
from std_msgs.msg import Header  # noqa: E402

from a_star_mpc_planner.ros.node_process import node_process  # noqa: E402
from a_star_mpc_planner.ros.messages import (array_to_path, quaternion_from_yaw,  # noqa: E402
                                             xy_to_pointcloud2)
from a_star_mpc_planner.ros.qos import LATCHED_QOS  # noqa: E402
from proc_stats import cpu_seconds  # noqa: E402
from bench_controllers import s_curve  # noqa: E402

TAG_M = 1e-5                  # odometry k is offset by (k % TAG_CYCLE) * TAG_M in x
TAG_CYCLE = 50


class Robot(Node):
    """Path, goal, obstacles and odometry for one mpc_node; records its outputs."""

    def __init__(self, namespace: str, odom_hz: float):
        super().__init__('latency_robot', namespace=namespace)
        self.path, self.obstacles = s_curve()
        self.pose = [0.0, 0.0, math.atan2(self.path[1, 1], self.path[1, 0])]
        self.twist = (0.0, 0.0, 0.0)
        self.sent_t, self.sent_x = [], []      # odometry publish times and tagged x
        self.cmd_t, self.pred = [], []         # cmd_vel arrivals; (arrival, x0) per prediction
        self.diag = {}
        self._dt = 1.0 / odom_hz
        self._odom = self.create_publisher(Odometry, 'odom', qos_profile_sensor_data)
        self._path = self.create_publisher(Path, 'a_star/path', 10)
        # the accepted goal, as a_star_node (the goal owner) publishes it
        self._goal = self.create_publisher(PoseStamped, 'a_star/goal', LATCHED_QOS)
        self._cloud = self.create_publisher(PointCloud2, 'obstacles', qos_profile_sensor_data)
        self.create_subscription(Twist, 'mpc/cmd_vel', self._on_cmd, 10)
        self.create_subscription(Path, 'mpc/predicted_path', self._on_pred, 10)
        self.create_subscription(DiagnosticArray, 'mpc/diagnostics', self._on_diag, 10)
        self.create_timer(self._dt, self._step)
        self.create_timer(0.2, self._inputs)

    def _on_cmd(self, msg):
        self.cmd_t.append(time.monotonic())
        self.twist = (msg.linear.x, msg.linear.y, msg.angular.z)

    def _on_pred(self, msg):
        if msg.poses:
            self.pred.append((time.monotonic(), msg.poses[0].pose.position.x,
                              msg.poses[0].pose.position.y))

    def _on_diag(self, msg):
        self.diag = {kv.key: kv.value for kv in msg.status[0].values}

    def _inputs(self):
        header = Header(frame_id='map')
        self._path.publish(array_to_path(np.column_stack([self.path, np.zeros(len(self.path))]),
                                         header))
        goal = PoseStamped(header=header)
        goal.pose.position.x, goal.pose.position.y = self.path[-1]
        goal.pose.orientation.w = 1.0
        self._goal.publish(goal)
        self._cloud.publish(xy_to_pointcloud2(self.obstacles, header, 0.3))   # a lidar's height

    def _step(self):
        x, y, yaw = self.pose
        vx, vy, wz = self.twist
        self.pose = [x + (vx * math.cos(yaw) - vy * math.sin(yaw)) * self._dt,
                     y + (vx * math.sin(yaw) + vy * math.cos(yaw)) * self._dt,
                     yaw + wz * self._dt]
        tagged = self.pose[0] + (len(self.sent_t) % TAG_CYCLE) * TAG_M
        msg = Odometry(header=Header(frame_id='map', stamp=self.get_clock().now().to_msg()),
                       child_frame_id='base_link')
        msg.pose.pose.position.x, msg.pose.pose.position.y = tagged, self.pose[1]
        msg.pose.pose.orientation = quaternion_from_yaw(self.pose[2])
        msg.twist.twist.linear.x, msg.twist.twist.linear.y = vx, vy
        msg.twist.twist.angular.z = wz
        self.sent_x.append((tagged, self.pose[1]))
        self.sent_t.append(time.monotonic())
        self._odom.publish(msg)


def latencies(robot: Robot, since: float):
    """Per cycle after ``since``: the latency [ms], and how far each match was [m]."""
    sent_t, sent_xy = np.array(robot.sent_t), np.array(robot.sent_x)
    cmd_t = np.array(robot.cmd_t)
    out, misses = [], []
    for arrival, px, py in robot.pred:
        if arrival < since:
            continue
        first = bisect.bisect_left(robot.sent_t, arrival - 1.0)
        last = bisect.bisect_left(robot.sent_t, arrival)
        if last <= first:
            continue
        d = np.hypot(sent_xy[first:last, 0] - px, sent_xy[first:last, 1] - py)
        k = first + int(np.argmin(d))
        misses.append(float(d.min()))
        c = int(np.argmin(np.abs(cmd_t - arrival)))     # this cycle's cmd_vel
        out.append((cmd_t[c] - sent_t[k]) * 1e3)
    return np.array(out), np.array(misses)


def measure(backend: str, rate_hz: float, seconds: float, odom_hz: float) -> dict:
    """Run one mpc_node and the robot; return the figures."""
    namespace = f'/latency_{os.getpid()}'
    with node_process('mpc_node', '-p', f'mpc_backend:={backend}', '-p',
                      f'mpc_rate_hz:={rate_hz}', '--log-level', 'warn',
                      params_file=PARAMS, namespace=namespace) as proc:
        rclpy.init()
        robot = Robot(namespace, odom_hz)
        executor = SingleThreadedExecutor()
        executor.add_node(robot)
        try:
            deadline = time.monotonic() + 90.0           # start-up: both controllers built
            while time.monotonic() < deadline and len(robot.pred) < 5:
                executor.spin_once(timeout_sec=0.01)
            if len(robot.pred) < 5:
                raise RuntimeError(f'mpc_node ({backend}, {rate_hz} Hz) sent no predictions')
            start, cpu0, cmds0 = time.monotonic(), cpu_seconds(proc.pid), len(robot.cmd_t)
            while time.monotonic() < start + seconds:
                executor.spin_once(timeout_sec=0.005)
            wall, cpu = time.monotonic() - start, cpu_seconds(proc.pid) - cpu0
        finally:
            executor.shutdown()
            robot.destroy_node()
            rclpy.shutdown()
    lat, misses = latencies(robot, start)
    return {'backend': backend, 'rate': rate_hz, 'solver': robot.diag.get('solver', '?'),
            'lat50': np.percentile(lat, 50), 'lat95': np.percentile(lat, 95),
            'cpu': 100.0 * cpu / wall, 'cmd_hz': (len(robot.cmd_t) - cmds0) / wall,
            'solve50': robot.diag.get('solve_ms_p50', '?'),
            'solve95': robot.diag.get('solve_ms_p95', '?'),
            'misses': robot.diag.get('deadline_misses', '?'), 'n': len(lat),
            'match_m': float(np.max(misses)) if len(misses) else math.nan}


def main():
    """Measure every backend at every rate and print the table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    ap.add_argument('--backends', nargs='+', default=['acados', 'fatrop'])
    ap.add_argument('--rates', nargs='+', type=float, default=[10.0, 50.0])
    ap.add_argument('--seconds', type=float, default=12.0, help='measuring window [s]')
    ap.add_argument('--odom-hz', type=float, default=100.0, help='odometry rate [Hz]')
    args = ap.parse_args()
    print(f'load average {os.getloadavg()[0]:.2f}, odometry at {args.odom_hz:g} Hz, '
          f'{args.seconds:g} s per run; latency = odometry publish -> its cmd_vel [ms]')
    print(f'{"backend":8s} {"rate":>5s} {"solver":24s} {"lat50":>6s} {"lat95":>6s} '
          f'{"solve50":>7s} {"solve95":>7s} {"cpu%":>5s} '
          f'{"cmd Hz":>6s} {"miss":>4s} {"n":>4s} {"match_m":>8s}')
    for backend in args.backends:
        for rate in args.rates:
            r = measure(backend, rate, args.seconds, args.odom_hz)
            print(f'{r["backend"]:8s} {r["rate"]:5.0f} {r["solver"][:24]:24s} '
                  f'{r["lat50"]:6.1f} {r["lat95"]:6.1f} '
                  f'{r["solve50"]:>7s} {r["solve95"]:>7s} {r["cpu"]:5.1f} {r["cmd_hz"]:6.1f} '
                  f'{r["misses"]:>4s} {r["n"]:4d} {r["match_m"]:8.1e}', flush=True)
    print(f'load average now {os.getloadavg()[0]:.2f}; solve = the node\'s solve_ms '
          'p50/p95; miss = deadline_misses; match_m = max distance of a prediction\'s '
          'first pose from its odometry')


if __name__ == '__main__':
    main()
