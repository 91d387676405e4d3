"""
sim_node: the simulated robot over ROS (a thin shell around :mod:`simulator`).

Subscribes ``mpc/cmd_vel`` (Twist, or TwistStamped); publishes ``odom`` at ``odom_rate_hz``
(``header.frame_id`` = map frame, ``child_frame_id`` = base frame, twist in the body frame),
``map`` once (transient local), ``obstacles`` (PointCloud2 of the lidar hits, in the map
frame), ``sim/clearance``, ``sim/people`` (every person's position, NaN while absent) and,
for every new ground-truth contact, ``sim/collision``.
"""

import dataclasses
import math
import time

from geometry_msgs.msg import PoseArray, Twist, TwistStamped
from nav_msgs.msg import OccupancyGrid, Odometry
from rclpy.node import Node
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Float64, Header, String

from .messages import occupancy_grid, quaternion_from_yaw, xy_to_pointcloud2, xy_to_pose_array
from .node_main import run_node
from .parameter_registry import ParameterRegistry
from .qos import LATCHED_QOS
from .share import worlds_dir
from ..simulation.sim_node_config import sim_node_param_groups
from ..simulation.simulator import Simulator
from ..simulation.worlds import load_world, MapFormatError, resolve_world


class SimNode(Node):
    """Steps the simulator on a timer, publishes its sensors and takes velocity commands."""

    def __init__(self):
        super().__init__('sim_node')
        self._params = ParameterRegistry(self, sim_node_param_groups())
        self._params.on_change(self._on_params)
        cfg = self._params.config('node')
        self.world = load_world(resolve_world(cfg.world, worlds_dir()))
        if not cfg.people:
            self.world = dataclasses.replace(self.world, obstacles=[
                o for o in self.world.obstacles if not o.is_person])
        self.sim = Simulator(self._params.config('sim'), world=self.world)
        self._last_cmd_time = -math.inf
        self._last_tick = time.monotonic()
        self._reported = 0

        cmd_type = TwistStamped if cfg.use_twist_stamped else Twist
        self.create_subscription(cmd_type, cfg.cmd_vel_topic, self._on_cmd, 10)
        self._odom_pub = self.create_publisher(Odometry, cfg.odom_topic, 10)
        self._map_pub = self.create_publisher(OccupancyGrid, cfg.map_topic, LATCHED_QOS)
        self._cloud_pub = self.create_publisher(PointCloud2, cfg.obstacles_topic, 10)
        self._collision_pub = self.create_publisher(String, cfg.collision_topic, 10)
        self._clearance_pub = self.create_publisher(Float64, cfg.clearance_topic, 10)
        self._people_pub = self.create_publisher(PoseArray, cfg.people_topic, 10)
        self._people = [o for o in self.sim.obstacles if o.spec.is_person]
        self.create_timer(1.0 / cfg.odom_rate_hz, self._on_tick)
        self.create_timer(1.0 / cfg.lidar_rate_hz, self._on_scan)
        self._map_pub.publish(self._map_msg())
        x, y, yaw = self.world.start
        self.get_logger().info(f'world {self.world.name!r}: start ({x:.2f}, {y:.2f}, '
                               f'{yaw:.2f}), default goal {self.world.goal[:2]}')

    # -- inputs ---------------------------------------------------------------------------
    def _on_cmd(self, msg) -> None:
        twist = msg.twist if isinstance(msg, TwistStamped) else msg
        if not self.sim.set_command(twist.linear.x, twist.linear.y, twist.angular.z):
            self.get_logger().warning('non-finite cmd_vel ignored: holding zero',
                                      throttle_duration_sec=2.0)
            return
        self._last_cmd_time = time.monotonic()

    def _on_params(self, changed: set) -> None:
        if 'sim' in changed:
            self.sim.config = self._params.config('sim')

    # -- timers ---------------------------------------------------------------------------
    def _on_tick(self) -> None:
        now = time.monotonic()
        elapsed = min(now - self._last_tick, self._params.config('node').max_step_s)
        self._last_tick = now
        if now - self._last_cmd_time > self._params.config('node').cmd_timeout_s:
            self.sim.set_command(0.0, 0.0, 0.0)
        self.sim.step(elapsed)
        stamp = self.get_clock().now().to_msg()
        self._odom_pub.publish(self._odom_msg(stamp))
        clearance = self.sim.clearance()
        self._clearance_pub.publish(Float64(data=float(clearance)))
        if self._people:
            people = [o.xy if o.visible else (math.nan, math.nan) for o in self._people]
            self._people_pub.publish(xy_to_pose_array(people, Header(
                stamp=stamp, frame_id=self._params.config('node').map_frame)))
        self._report_collisions()

    def _on_scan(self) -> None:
        scan = self.sim.scan()
        cfg = self._params.config('node')
        header = Header(stamp=self.get_clock().now().to_msg(), frame_id=cfg.map_frame)
        self._cloud_pub.publish(xy_to_pointcloud2(scan.hits_xy, header, cfg.lidar_height_m))

    def _report_collisions(self) -> None:
        if not self._params.config('node').collision_detection:
            return
        for hit in self.sim.collisions[self._reported:]:
            text = (f'collision at t={hit.time_s:.2f} s, ({hit.xy[0]:.2f}, {hit.xy[1]:.2f}) '
                    f'with {hit.what}, penetration {hit.penetration_m * 100:.1f} cm')
            self.get_logger().error(text)
            self._collision_pub.publish(String(data=text))
        self._reported = len(self.sim.collisions)

    # -- messages -------------------------------------------------------------------------
    def _odom_msg(self, stamp) -> Odometry:
        cfg = self._params.config('node')
        px, py, yaw, vx, vy, wz = self.sim.odometry()
        msg = Odometry()
        msg.header.stamp = stamp
        msg.header.frame_id = cfg.map_frame
        msg.child_frame_id = cfg.base_frame
        msg.pose.pose.position.x, msg.pose.pose.position.y = float(px), float(py)
        msg.pose.pose.orientation = quaternion_from_yaw(float(yaw))
        msg.twist.twist.linear.x, msg.twist.twist.linear.y = float(vx), float(vy)
        msg.twist.twist.angular.z = float(wz)
        return msg

    def _map_msg(self) -> OccupancyGrid:
        grid = self.world.map
        header = Header(stamp=self.get_clock().now().to_msg(),
                        frame_id=self._params.config('node').map_frame)
        return occupancy_grid(grid.data, grid.resolution, grid.origin, header)


def main(args=None):
    """Run sim_node until Ctrl-C or SIGTERM."""
    run_node('sim_node', SimNode, args, (MapFormatError,))


if __name__ == '__main__':
    main()
