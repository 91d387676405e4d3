"""mpc_node's RViz markers: the solve's path, obstacles, r_1, people, the monitor's zone."""

import numpy as np

from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

MARKER_RANGE_M = 100.0       # obstacle slots farther than this are solver sentinels
# the collision monitor's zone marker: green ok, orange scaling down, red stopped
MONITOR_COLOURS = {'approach': (1.0, 0.6, 0.0, 0.9), 'slowdown': (1.0, 0.8, 0.0, 0.9),
                   'stop': (1.0, 0.1, 0.1, 0.9), 'brake': (1.0, 0.1, 0.1, 0.9),
                   'stale': (1.0, 0.1, 0.1, 0.9)}
MONITOR_OK_COLOUR = (0.2, 0.8, 0.2, 0.6)


def _marker(header, ns, kind, scale, rgba, points) -> Marker:
    m = Marker(header=header, ns=ns, id=0, type=kind, action=Marker.ADD)
    m.pose.orientation.w = 1.0
    m.scale.x = m.scale.y = m.scale.z = float(scale)
    m.color = ColorRGBA(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3])
    m.points = [Point(x=float(x), y=float(y)) for x, y in points]
    return m


def prediction_markers(header, x_pred, result, obs_r: float, moving=None,
                       monitor_action: str = '', monitor_radius: float = 0.0) -> MarkerArray:
    """
    Return the markers of one solve: ``x_pred`` (N+1, >=2), its result, the barrier radius.

    ``moving``: the predicted moving-obstacle discs (K, 3) the solve used, or None.
    ``monitor_action`` colours the collision monitor's zone, a circle of ``monitor_radius``
    (robot_radius + collision_monitor_margin_m) round the robot.
    """
    obstacles = np.asarray(getattr(result, 'obstacles_used', np.zeros((0, 2))))
    obstacles = obstacles.reshape(-1, 2)
    near = np.hypot(*(obstacles - x_pred[0, :2]).T) < MARKER_RANGE_M
    ref = np.asarray(getattr(result, 'ref_point', x_pred[0, :2])).reshape(-1)[:2]
    angle = np.linspace(0.0, 2.0 * np.pi, 33)
    zone = x_pred[0, :2] + monitor_radius * np.column_stack([np.cos(angle), np.sin(angle)])
    return MarkerArray(markers=[
        _marker(header, 'predicted_path', Marker.LINE_STRIP, 0.03, (0.1, 0.8, 0.2, 1.0),
                x_pred[:, :2]),
        _marker(header, 'obstacles_barrier', Marker.SPHERE_LIST, 2.0 * obs_r,
                (0.9, 0.2, 0.1, 0.35), obstacles[near]),
        _marker(header, 'reference_point', Marker.SPHERE_LIST, 0.12, (0.2, 0.4, 1.0, 1.0),
                [ref]),
        _marker(header, 'moving_obstacles_predicted', Marker.SPHERE_LIST, 0.08,
                (1.0, 0.6, 0.0, 0.8),
                np.zeros((0, 2)) if moving is None else np.reshape(moving, (-1, 3))[:, :2]),
        _marker(header, 'collision_monitor_zone', Marker.LINE_STRIP, 0.02,
                MONITOR_COLOURS.get(monitor_action, MONITOR_OK_COLOUR), zone),
    ])
