"""
Frame rules without tf2 (plain Python): where obstacle points given in a frame end up.

The stack works in one fixed frame, the odometry's ``header.frame_id`` (``map`` with a
localisation that publishes map-frame odometry). Obstacle points may come in that frame,
in the robot frame (the odometry's ``child_frame_id``), or in a sensor frame mounted on
the robot at a fixed offset from the robot frame.
"""

import math
from typing import Optional, Sequence, Tuple

import numpy as np


def body_to_fixed(points, pose_xy_yaw: Sequence[float]) -> np.ndarray:
    """Points given in a body frame at pose (x, y, yaw), expressed in the parent frame."""
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    x, y, yaw = pose_xy_yaw
    c, s = math.cos(yaw), math.sin(yaw)
    return np.column_stack([x + c * p[:, 0] - s * p[:, 1], y + s * p[:, 0] + c * p[:, 1]])


def points_to_fixed_frame(points, frame_id: str, fixed_frame: str, robot_frame: str,
                          robot_pose: Sequence[float], sensor_frame: str = '',
                          sensor_offset: Sequence[float] = (0.0, 0.0, 0.0)
                          ) -> Tuple[Optional[np.ndarray], str]:
    """
    Express (M, 2) ``points`` given in ``frame_id`` in ``fixed_frame``.

    An empty ``frame_id`` means the fixed frame. ``robot_frame``
    points are moved with ``robot_pose`` (x, y, yaw); ``sensor_frame`` points (when
    ``sensor_frame`` is set) first by ``sensor_offset`` (x, y, yaw of the sensor in the
    robot frame). Returns ``(points, '')``, or ``(None, reason)`` for any other frame.
    """
    if not frame_id or frame_id == fixed_frame:
        return np.asarray(points, dtype=float).reshape(-1, 2), ''
    if frame_id == robot_frame:
        return body_to_fixed(points, robot_pose), ''
    if sensor_frame and frame_id == sensor_frame:
        in_robot = body_to_fixed(points, sensor_offset)
        return body_to_fixed(in_robot, robot_pose), ''
    known = [f'the odometry frame "{fixed_frame}"', f'the robot frame "{robot_frame}"']
    if sensor_frame:
        known.append(f'the sensor frame "{sensor_frame}"')
    return None, f'frame "{frame_id}" is none of ' + ', '.join(known)
