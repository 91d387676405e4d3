"""
The input half of mpc_node's :class:`~navigator.Navigator`, in plain Python.

The node's callbacks hand odometry, path, goal, obstacles, the static map and the e-stop
to these methods, from any thread; each one validates its input and stores it under the
navigator's lock, for the next control cycle (:mod:`navigator`) to read.
"""

from dataclasses import dataclass
import math
from typing import Dict, Optional, Sequence

import numpy as np

from ..common.geometry import wrap_angle
from . import diagnostic_values

# A goal closer than this (position [m] and yaw [rad]) to the current one is "the same goal".
SAME_GOAL_EPS = 1e-3


@dataclass
class _Odom:
    time: float
    state: np.ndarray                         # [px, py, yaw, vx, vy, wz]
    frame_id: str
    child_frame_id: str
    stamp_s: Optional[float] = None           # header stamp on the ROS clock
    measured_at: float = math.nan             # when it was measured, on the cycle's clock


class NavigatorInputs:
    """
    Input methods of :class:`~navigator.Navigator` (its state lives there).

    They use the navigator's ``_lock``, ``_config``, ``counters``, ``_stall``,
    ``_obstacles``, ``_people`` and the input fields it initialises.
    """

    def on_odom(self, now: float, state6: Sequence[float], frame_id: str = '',
                child_frame_id: str = '', stamp_s: Optional[float] = None,
                measured_at: Optional[float] = None) -> Optional[str]:
        """
        Odometry: ``[px, py, yaw, vx, vy, wz]``, pose in ``frame_id``, twist in the body.

        ``stamp_s``: its header stamp on the ROS clock (for the age diagnostics);
        ``measured_at``: when it was measured, on the clock of ``now`` (default ``now``),
        which the delay compensation predicts forward from.
        """
        state = np.asarray(state6, dtype=float).reshape(6)
        with self._lock:
            if not np.isfinite(state).all():
                self._odom_invalid = True
                self.counters['dropped_inputs'] += 1
                return 'odometry contains NaN/inf: dropped, holding zero'
            self._odom_invalid = False
            self._odom = _Odom(now, state, frame_id, child_frame_id, stamp_s,
                               now if measured_at is None else float(measured_at))
        return None

    def on_path(self, now: float, path: np.ndarray, frame_id: str = '',
                dropped: int = 0) -> Optional[str]:
        """Take the planner's path, (K, 2|3) rows in ``frame_id`` (``dropped`` non-finite)."""
        path = np.asarray(path, dtype=float)
        path = path.reshape(-1, path.shape[-1]) if path.size else np.zeros((0, 3))
        path = path[np.isfinite(path).all(axis=1)] if path.size else path
        with self._lock:
            self._path, self._path_time, self._path_frame = path, now, frame_id
            if dropped:
                self.counters['dropped_inputs'] += 1
        if dropped:
            return f'path: dropped {dropped} pose(s) with NaN/inf'
        return None

    def on_goal(self, now: float, x: float, y: float, yaw: float,
                frame_id: str = '') -> Optional[str]:
        """
        Take a new goal. Return a warning text if it is dropped.

        A goal equal to the current one is ignored while it is driven to (no warning,
        returns None); after GOAL_REACHED or NO_PROGRESS it starts a new run.
        """
        goal = np.array([x, y, yaw], dtype=float)
        with self._lock:
            if not np.isfinite(goal).all():
                self.counters['dropped_inputs'] += 1
                return 'goal contains NaN/inf: dropped'
            if (self._goal is not None and frame_id == self._goal_frame
                    and not self._goal_reached and not self._stall.stalled
                    and math.hypot(*(goal[:2] - self._goal[:2])) < SAME_GOAL_EPS
                    and abs(wrap_angle(goal[2] - self._goal[2])) < SAME_GOAL_EPS):
                return None
            self._goal, self._goal_frame, self._goal_reached = goal, frame_id, False
            self._goal_time = now
            self._stall.reset()
        return None

    def cancel_goal(self) -> bool:
        """Forget the goal (back to IDLE, a new stop generation); return whether one was set."""
        with self._lock:
            had_goal, self._goal, self._goal_reached = self._goal is not None, None, False
            self._stall.reset()
            self._generation += 1
        return had_goal

    def on_obstacles(self, now: float, points: np.ndarray, frame_id: str,
                     source: str = 'obstacles', dropped: int = 0,
                     stamp_s: Optional[float] = None) -> Optional[str]:
        """
        Obstacle points (M, 2) or (M, 3) from ``source`` in ``frame_id``, stamped ``stamp_s``.

        The odometry frame, the robot frame (odometry ``child_frame_id``, moved with
        the current pose) and ``sensor_frame`` (through its mounting offset) are
        accepted; 3-D points outside the z band are dropped. Another frame is refused:
        the warning text is returned the first time, the diagnostics say it each cycle.
        """
        with self._lock:
            odom = self._odom
            if dropped:
                self.counters['dropped_inputs'] += 1
            if odom is None:
                return f'{source}: no odometry yet, cannot place obstacle points'
            refused = self._obstacles.add(
                now, source, points, frame_id, odom.frame_id, odom.child_frame_id,
                odom.state[:3], self._config, stamp_s,      # moving points leave for people.py
                keep=lambda pts: self._people.on_points(source, now, pts, odom.state[:2]))
            if refused is not None:
                return refused
        if dropped:
            return f'{source}: dropped {dropped} point(s) with NaN/inf'
        return None

    def on_static_map(self, occupied: np.ndarray, origin_xy: Sequence[float],
                      resolution: float) -> None:
        """Take the static map (bool (H, W), row 0 at the bottom): never a moving obstacle."""
        with self._lock:
            self._people.set_static_map(occupied, origin_xy, resolution)

    def set_moving_obstacle_config(self, config) -> None:
        """Take a new :class:`~.moving_obstacles.MovingObstacleConfig` for the people tracks."""
        with self._lock:
            self._people.set_tracking_config(config)

    def on_estop(self, active: bool) -> bool:
        """
        E-stop: True stops the robot, False releases. Return whether it changed.

        True also starts a new stop :attr:`generation`, so that a cycle planned before
        it is not published after it.
        """
        with self._lock:
            changed, self._estop = self._estop != bool(active), bool(active)
            if self._estop:
                self._generation += 1
        return changed

    def input_ages(self, now: float, wall_s: float, ros_s: float) -> Dict[str, str]:
        """Return the inputs' ages as diagnostics (:func:`diagnostic_values.input_ages`)."""
        with self._lock:
            odom, obstacles = self._odom, self._obstacles.newest()
        return diagnostic_values.input_ages(
            now, wall_s, ros_s, (None, None) if odom is None else (odom.time, odom.stamp_s),
            obstacles or (None, None))
