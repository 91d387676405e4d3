"""
tf2 for mpc_node (``use_tf2``): path, goal and obstacle rows moved into the odometry frame.

``tf2_ros`` comes with ROS from apt, not from PyPI, so it is optional: without it the
frames are compared as they are, and :attr:`OdomFrameTransforms.state` says why.
"""

from typing import Optional, Tuple

import numpy as np
from rclpy.time import Time

from ..common.frames import body_to_fixed
from .messages import yaw_from_quaternion

try:
    import tf2_ros
except ImportError:
    tf2_ros = None


class OdomFrameTransforms:
    """A tf2 buffer and listener on ``node`` when ``use_tf2`` (and tf2_ros imports)."""

    def __init__(self, node, use_tf2: bool):
        self._buffer, self.state = None, 'off (use_tf2 false)'
        if use_tf2 and tf2_ros is None:
            self.state = ('unavailable: use_tf2 is true but tf2_ros is not importable (it '
                          'comes with ROS from apt): path, goal and obstacles must be in '
                          'the odometry frame')
            node.get_logger().error(self.state)
        elif use_tf2:
            self._buffer = tf2_ros.Buffer()
            self._listener = tf2_ros.TransformListener(self._buffer, node)
            self.state = 'on'

    def into_odom_frame(self, rows, frame_id: str, odom_frame: str, robot_frame: str,
                        with_yaw: bool = False) -> Tuple[object, str, Optional[str]]:
        """
        Return (``rows`` (x, y[, yaw or z]) moved into ``odom_frame``, their frame, a warning).

        Only with tf2 on, for a frame other than the odometry's and the robot's (the
        navigator places those itself); else ``rows`` as given (and no warning).
        """
        if self._buffer is None or not odom_frame or frame_id in ('', odom_frame,
                                                                  robot_frame):
            return rows, frame_id, None
        try:                    # the latest transform: the path and goal are slow, a 2-D
            t = self._buffer.lookup_transform(              # robot's sensor mount is fixed
                odom_frame, frame_id, Time()).transform
        except tf2_ros.TransformException as exc:
            return rows, frame_id, (f'tf2: no transform {frame_id} -> {odom_frame}: '
                                    f'{exc}; the frames are compared as they are')
        pose = (t.translation.x, t.translation.y, yaw_from_quaternion(t.rotation))
        rows = np.array(rows, dtype=float, ndmin=2)
        rows[:, :2] = body_to_fixed(rows[:, :2], pose)
        if with_yaw and rows.shape[1] > 2:
            rows[:, 2] += pose[2]
        return rows, odom_frame, None
