"""sim_node's own parameters (no rclpy, so tests and benchmarks read them without ROS)."""

from dataclasses import dataclass

from ..common.param_fields import param, param_specs
from .simulator import SimConfig


@dataclass
class SimNodeConfig:
    """sim_node's own parameters: the world, rates, timeouts, topics and frames."""

    world: str = param('open_room', 'Built-in world name (see worlds/) or a *.world.yaml path',
                       read_only=True)
    odom_rate_hz: float = param(50.0, 'Physics tick and odometry publish rate [Hz]',
                                min=1.0, max=1000.0, read_only=True)
    lidar_rate_hz: float = param(10.0, 'Lidar scan (obstacles cloud) publish rate [Hz]',
                                 min=0.1, max=100.0, read_only=True)
    lidar_height_m: float = param(0.3, 'Height of the simulated lidar\'s scan plane above '
                                  'the floor: the z of its hits [m]', min=0.0, max=10.0)
    max_step_s: float = param(0.1, 'Longest physics advance per tick if the timer lags [s]',
                              min=0.001, max=1.0)
    cmd_timeout_s: float = param(0.5, 'A command older than this is replaced by zero [s]',
                                 min=0.01, max=10.0)
    collision_detection: bool = param(True, 'Report ground-truth contact on collision_topic')
    people: bool = param(True, 'Put the world\'s people (timed tracks, walking discs) in it; '
                         'false: the same world without them (T0 of the crowd figures)',
                         read_only=True)
    use_twist_stamped: bool = param(False, 'Subscribe cmd_vel as TwistStamped, not Twist',
                                    read_only=True)
    map_frame: str = param('map', 'Fixed frame: odom header, map and obstacles cloud',
                           read_only=True)
    base_frame: str = param('base_link', 'Robot frame: odom child_frame_id', read_only=True)
    cmd_vel_topic: str = param('mpc/cmd_vel', 'Velocity command input', read_only=True)
    odom_topic: str = param('odom', 'nav_msgs/Odometry output', read_only=True)
    map_topic: str = param('map', 'nav_msgs/OccupancyGrid output (transient local)',
                           read_only=True)
    obstacles_topic: str = param('obstacles', 'sensor_msgs/PointCloud2 lidar hits output',
                                 read_only=True)
    collision_topic: str = param('sim/collision', 'std_msgs/String, one per new contact',
                                 read_only=True)
    clearance_topic: str = param('sim/clearance', 'std_msgs/Float64 robot-to-obstacle gap [m]',
                                 read_only=True)
    people_topic: str = param('sim/people', 'geometry_msgs/PoseArray of the world\'s people in '
                              'world order, each tick (NaN while absent)', read_only=True)


def sim_node_param_groups() -> dict:
    """Return sim_node's parameter groups ``{key: (config, specs)}`` for the registry."""
    return {'sim': (SimConfig(), param_specs(SimConfig)),
            'node': (SimNodeConfig(), param_specs(SimNodeConfig))}
