"""
mpc_node's progress checker and the goal the path can reach, in plain Python (no rclpy).

:class:`ProgressChecker` follows Nav2's ``SimpleProgressChecker``: the robot must
move ``required_movement_radius`` from a baseline pose within
``movement_time_allowance``, else it makes no progress. Unlike Nav2's (which reads
the wall clock) only the time the caller counts elapses, so that a stop that is
meant (e-stop, soft-hold, ALIGNING, the goal-reached hold) is not "no progress".

:func:`goal_heading_weight` ramps the goal-heading weight in near the goal.
:func:`reachable_goal` is the goal the path can reach: Nav2's goal checker checks
the path's last pose; so does mpc_node when the path ends away from the goal.
:func:`blocking_points` and :func:`path_change` say whether progress may be
possible again after a stall (the obstacle ahead gone, a different path).
"""

from dataclasses import dataclass
import math
from typing import Optional, Tuple

import numpy as np
from scipy.spatial.distance import directed_hausdorff

from ..common.param_fields import param


@dataclass
class ProgressConfig:
    """The progress checker (Nav2's SimpleProgressChecker; only time NAVIGATING counts)."""

    required_movement_radius: float = param(0.5, 'NO_PROGRESS unless the robot moves this far '
                                            'within movement_time_allowance [m]',
                                            min=0.01, max=50.0)
    movement_time_allowance: float = param(10.0, 'seconds of NAVIGATING allowed to move '
                                           'required_movement_radius [s]', min=0.5, max=3600.0)
    progress_path_change: float = param(0.25, 'NO_PROGRESS ends when the path moves this far '
                                        '(Hausdorff) from the one the robot stalled on [m]',
                                        min=0.01, max=50.0)


def goal_heading_weight(distance_to_goal: float, align_start_dist: float,
                        q_goal_yaw: float) -> float:
    """
    Return the terminal goal-heading weight w_gpsi = beta * Q_goal_yaw (docs/MPCC.md section 2).

    beta ramps linearly from 0, ``align_start_dist`` metres from the goal, to 1 at the goal.
    """
    beta = min(1.0, max(0.0, 1.0 - distance_to_goal / align_start_dist))
    return beta * q_goal_yaw


class ProgressChecker:
    """Nav2's SimpleProgressChecker on a counted clock."""

    def __init__(self, required_movement_radius: float, movement_time_allowance: float):
        self.required_movement_radius = required_movement_radius
        self.movement_time_allowance = movement_time_allowance
        self.reset()

    def reset(self) -> None:
        """Forget the baseline pose (a new goal, a release from no progress)."""
        self._baseline: Optional[np.ndarray] = None
        self._elapsed = 0.0                     # counted seconds since the baseline
        self._last: Optional[float] = None      # time of the last counted call

    def pause(self) -> None:
        """Stop the counted clock until the next counted :meth:`check`."""
        self._last = None

    @property
    def elapsed_s(self) -> float:
        """Return the counted seconds since the robot last moved far enough."""
        return self._elapsed

    def check(self, now: float, xy) -> bool:
        """
        Count the time since the previous counted call; return False on no progress.

        Moving ``required_movement_radius`` from the baseline makes the current
        pose the new baseline (as in Nav2).
        """
        xy = np.asarray(xy, dtype=float)[:2]
        if self._last is not None:
            self._elapsed += max(0.0, now - self._last)
        self._last = now
        if (self._baseline is None or float(np.hypot(*(xy - self._baseline)))
                >= self.required_movement_radius):
            self._baseline, self._elapsed = xy.copy(), 0.0
            return True
        return self._elapsed <= self.movement_time_allowance


def reachable_goal(goal_xy, path: Optional[np.ndarray], tolerance: float,
                   max_shift: float) -> Tuple[np.ndarray, float]:
    """
    Return the position to reach, and how far the path's end lies from ``goal_xy``.

    The position is the path's last pose when it lies beyond ``tolerance`` but within
    ``max_shift`` of the goal (the planner moved the goal out of an obstacle, or the
    path ends short), else the goal. No path: the goal, 0.
    """
    goal_xy = np.asarray(goal_xy, dtype=float)[:2]
    if path is None or len(path) == 0:
        return goal_xy, 0.0
    end = np.asarray(path[-1, :2], dtype=float)
    shift = float(np.hypot(*(end - goal_xy)))
    return (end if tolerance < shift <= max_shift else goal_xy), shift


def goal_shift_text(shift: float, cfg, reached: bool = False) -> str:
    """Return what a goal shift means for the run ('' within ``cfg.goal_xy_tolerance``)."""
    if shift <= cfg.goal_xy_tolerance:
        return ''
    if shift > cfg.path_end_goal_max_shift:
        return (f'the path ends {shift:.2f} m from the goal, beyond path_end_goal_max_shift '
                f'{cfg.path_end_goal_max_shift:.2f} m: the goal stays the target')
    if reached:
        return f'goal reached at the path end, {shift:.2f} m from the requested goal'
    return f'the path ends {shift:.2f} m from the goal: its last pose is the goal'


def blocking_points(path: np.ndarray, robot_xy, obstacles: Optional[np.ndarray],
                    ahead_m: float, half_width_m: float) -> np.ndarray:
    """
    Return the obstacle points within ``half_width_m`` of the path's next ``ahead_m``.

    "Next" starts at the path point nearest the robot. Points are (M, 2) rows.
    """
    if obstacles is None or len(obstacles) == 0 or len(path) == 0:
        return np.zeros((0, 2))
    path = np.asarray(path, dtype=float)[:, :2]
    start = int(np.argmin(np.hypot(*(path - np.asarray(robot_xy)[:2]).T)))
    ahead = path[start:]
    travelled = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(ahead, axis=0).T))])
    ahead = ahead[travelled <= ahead_m]
    points = np.asarray(obstacles, dtype=float)[:, :2]
    gap = np.min(np.hypot(points[:, None, 0] - ahead[None, :, 0],
                          points[:, None, 1] - ahead[None, :, 1]), axis=1)
    return points[gap < half_width_m]


def path_change(old: Optional[np.ndarray], new: Optional[np.ndarray]) -> float:
    """Return the Hausdorff distance between two paths' (x, y) points (inf if one is empty)."""
    if old is None or new is None or len(old) == 0 or len(new) == 0:
        return math.inf
    a, b = np.asarray(old, dtype=float)[:, :2], np.asarray(new, dtype=float)[:, :2]
    return max(directed_hausdorff(a, b)[0], directed_hausdorff(b, a)[0])


class StallDetector:
    """
    The NO_PROGRESS state of mpc_node: when it starts, and when it ends by itself.

    It starts when :class:`ProgressChecker` fails. It ends (:meth:`released`) when
    progress may be possible again: the path moved ``path_change_m`` from the one
    the robot stalled on (a replan around the blockage), or, when obstacle points lay
    on the path ahead at the stall, once none is left there. A new goal or a cancel
    ends it too (:meth:`reset`, called by the navigator).
    """

    def __init__(self):
        self.checker = ProgressChecker(0.5, 10.0)
        self.reason = ''
        self._path: Optional[np.ndarray] = None
        self._blocked = False

    @property
    def stalled(self) -> bool:
        """Return whether the robot is in NO_PROGRESS."""
        return bool(self.reason)

    def configure(self, cfg: ProgressConfig) -> None:
        """Take the checker's parameters."""
        self.checker.required_movement_radius = cfg.required_movement_radius
        self.checker.movement_time_allowance = cfg.movement_time_allowance

    def reset(self) -> None:
        """Leave NO_PROGRESS and restart the checker (a new goal, a cancel)."""
        self.checker.reset()
        self.reason, self._path, self._blocked = '', None, False

    def update(self, path: np.ndarray, robot_xy, obstacles: Optional[np.ndarray],
               cfg: ProgressConfig, barrier_radius: float) -> Tuple[np.ndarray, str]:
        """
        Return the obstacle points on the path ahead, and why NO_PROGRESS just ended.

        "Ahead" is the next ``2 * required_movement_radius`` of path, within the
        MPC's barrier radius of it. The text is '' unless a stall ended in this call.
        """
        blocking = blocking_points(path, robot_xy, obstacles, 2.0 * cfg.required_movement_radius,
                                   barrier_radius)
        released = self.stalled and self.released(path, blocking, cfg.progress_path_change)
        return blocking, (f'progress possible again: {released}' if released else '')

    def observe(self, now: float, xy, counted: bool, path: np.ndarray,
                blocking: Optional[np.ndarray]) -> bool:
        """
        Feed one cycle; return True when the robot just stalled (then :attr:`reason`).

        Only ``counted`` cycles (NAVIGATING on a good solve) advance the clock;
        ``blocking`` are the obstacle points on the path ahead right now.
        """
        if not counted:
            self.checker.pause()
            return False
        if self.checker.check(now, xy):
            return False
        c = self.checker
        self.reason = (f'no progress: moved less than {c.required_movement_radius:.2f} m in '
                       f'{c.movement_time_allowance:.1f} s of NAVIGATING')
        blocked = blocking is not None and len(blocking) > 0
        if blocked:
            self.reason += f' ({len(blocking)} obstacle point(s) on the path ahead)'
        self._path, self._blocked = np.array(path, dtype=float), blocked
        return True

    def released(self, path: Optional[np.ndarray], blocking: np.ndarray,
                 path_change_m: float) -> str:
        """Return why NO_PROGRESS ends now ('' while it holds)."""
        change = path_change(self._path, path)
        why = ''
        if path is not None and len(path) and change >= path_change_m:
            why = f'a new path ({change:.2f} m from the one the robot stalled on)'
        elif self._blocked and not len(blocking):
            why = 'the obstacle on the path ahead is gone'
        if why:
            self.reset()
        return why
