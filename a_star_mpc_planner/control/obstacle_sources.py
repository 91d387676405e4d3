"""
The obstacle points mpc_node keeps, per source, in plain Python (no rclpy).

Each source (the cloud, the scan) keeps its latest points in the fixed frame with
their arrival time and header stamp. Points older than ``obstacle_timeout`` are never
used; a source whose last message was refused (an unknown frame) or whose points went stale is
reported, so that the navigator can say so in its diagnostics. The points of people (moving
tracks) are kept apart, with their velocity: the solver sees people as predicted discs, the
hard checks (the proximity stop, the collision monitor) see their points too.
"""

from dataclasses import dataclass
import math
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from ..common.frames import points_to_fixed_frame
from ..common.param_fields import param
from ..perception.sensor_points import Crop, Mounting, obstacle_points


@dataclass
class ObstacleSensorConfig:
    """
    The obstacle sensor's mounting and what of a 3-D cloud is kept (mpc_node parameters).

    The mounting is the sensor frame's pose in the robot's footprint frame (z = 0 on the
    floor). A 3-D cloud's points are kept within the height band above the floor and the
    range band from the sensor, and thinned to one point per ``obstacle_voxel_m`` cell.
    """

    sensor_frame: str = param('', 'frame of an obstacle sensor mounted on the robot at '
                              'sensor_x/y/z/roll/pitch/yaw (e.g. livox_frame; empty = none)')
    sensor_x: float = param(0.0, 'sensor_frame origin, x in the robot frame [m]',
                            min=-10.0, max=10.0)
    sensor_y: float = param(0.0, 'sensor_frame origin, y in the robot frame [m]',
                            min=-10.0, max=10.0)
    sensor_yaw: float = param(0.0, 'sensor_frame heading in the robot frame [rad]',
                              min=-math.pi, max=math.pi)
    obstacle_z_min: float = param(-10.0, 'cloud points below this z (in the cloud\'s frame) '
                                  'are ignored, e.g. floor returns [m]', min=-100.0, max=100.0)
    obstacle_z_max: float = param(10.0, 'cloud points above this z (in the cloud\'s frame) '
                                  'are ignored [m]', min=-100.0, max=100.0)
    sensor_z: float = param(0.0, 'sensor_frame origin, height above the floor [m] (a head '
                            'lidar on a humanoid: about 1.2)', min=-10.0, max=10.0)
    sensor_roll: float = param(0.0, 'sensor_frame roll in the robot frame [rad]',
                               min=-math.pi, max=math.pi)
    sensor_pitch: float = param(0.0, 'sensor_frame pitch in the robot frame [rad] (positive: '
                                'it looks down)', min=-math.pi, max=math.pi)
    obstacle_min_height_m: float = param(
        0.05, '3-D cloud points lower than this above the floor are no obstacles (the floor '
        'itself) [m]; points in the odometry or robot frame are taken as heights above the '
        'floor, sensor_frame points through the mounting', min=-10.0, max=10.0)
    obstacle_max_height_m: float = param(
        2.0, '3-D cloud points higher than this above the floor are no obstacles (above the '
        'robot) [m]', min=-10.0, max=100.0)
    obstacle_min_range_m: float = param(
        0.0, '3-D cloud points of the sensor or robot frame nearer than this to the sensor '
        'are dropped (its mount, the robot\'s own body) [m]', min=0.0, max=100.0)
    obstacle_max_range_m: float = param(
        30.0, '3-D cloud points of the sensor or robot frame farther than this from the '
        'sensor are dropped [m]', min=0.1, max=1000.0)
    stamp_max_delay_s: float = param(
        1.0, 'obstacle data is as old as its header stamp says, unless the stamp is in the '
        'future or older than its arrival by more than this (another clock?): then its '
        'arrival time counts, and the diagnostics say so [s]', min=0.0, max=3600.0)
    obstacle_voxel_m: float = param(
        0.05, '3-D clouds are thinned to one point (the centroid) per cell of this size on '
        'the floor plane [m]: the cost is bounded by the area seen (0 = off)',
        min=0.0, max=1.0)

    def validate(self) -> List[str]:
        """Return the problems between fields."""
        problems = []
        if self.obstacle_z_min >= self.obstacle_z_max:
            problems.append('obstacle_z_min must be < obstacle_z_max')
        if self.obstacle_min_height_m >= self.obstacle_max_height_m:
            problems.append('obstacle_min_height_m must be < obstacle_max_height_m')
        if self.obstacle_min_range_m >= self.obstacle_max_range_m:
            problems.append('obstacle_min_range_m must be < obstacle_max_range_m')
        return problems

    def mounting(self) -> Mounting:
        """Return the sensor frame's pose in the robot's footprint frame."""
        return Mounting(self.sensor_x, self.sensor_y, self.sensor_z, self.sensor_roll,
                        self.sensor_pitch, self.sensor_yaw)


class ObstacleInputs:
    """The latest obstacle points of each source, and what is wrong with them."""

    def __init__(self):
        self._points: Dict[str, Tuple[float, np.ndarray, Optional[float]]] = {}
        self._people: Dict[str, np.ndarray] = {}  # source -> (K, 4) [x, y, vx, vy]
        self._refused: Dict[str, str] = {}       # source -> why its last message was refused
        self._stamp_problems: Dict[str, str] = {}   # source -> why its stamp was not used
        self._warned = set()                     # (source, frame) refusals already logged

    @staticmethod
    def place(points, frame_id: str, fixed_frame: str, robot_frame: str,
              robot_pose: Sequence[float], cfg: ObstacleSensorConfig
              ) -> Tuple[Optional[np.ndarray], str]:
        """
        Return (M, 2) ``points`` in ``frame_id`` placed in the fixed frame, or (None, why).

        2-D points (a scan) are placed as they are. 3-D points outside
        ``[obstacle_z_min, obstacle_z_max]`` in the cloud's own frame are dropped first;
        the rest are moved into the robot's footprint frame (sensor_frame points through
        the mounting; robot-frame and fixed-frame points are taken as heights above the
        floor already), kept within the height band and, unless in the fixed frame, the
        range band, and thinned (:func:`~..perception.sensor_points.obstacle_points`). The
        frame rule is :func:`frames.points_to_fixed_frame`. It keeps no state: any thread
        may call it.
        """
        pts = np.asarray(points, dtype=float)
        pts = pts.reshape(-1, pts.shape[-1] if pts.ndim == 2 else 2)
        sensor = (cfg.sensor_x, cfg.sensor_y, cfg.sensor_yaw)
        if pts.shape[1] < 3:
            pts = pts[np.isfinite(pts[:, :2]).all(axis=1), :2]
            return points_to_fixed_frame(pts, frame_id, fixed_frame, robot_frame, robot_pose,
                                         cfg.sensor_frame, sensor)
        in_fixed = not frame_id or frame_id == fixed_frame
        mounted = bool(cfg.sensor_frame) and frame_id == cfg.sensor_frame and not in_fixed
        if not (in_fixed or mounted or frame_id == robot_frame):    # refused: say why
            return points_to_fixed_frame(np.zeros((0, 2)), frame_id, fixed_frame, robot_frame,
                                         robot_pose, cfg.sensor_frame, sensor)
        pts = pts[(pts[:, 2] >= cfg.obstacle_z_min) & (pts[:, 2] <= cfg.obstacle_z_max), :3]
        band = Crop(cfg.obstacle_min_height_m, cfg.obstacle_max_height_m,
                    0.0 if in_fixed else cfg.obstacle_min_range_m,
                    math.inf if in_fixed else cfg.obstacle_max_range_m)
        kept, _ = obstacle_points(pts, cfg.mounting() if mounted else Mounting(), band,
                                  cfg.obstacle_voxel_m)
        if mounted:                                 # now in the robot frame
            return points_to_fixed_frame(kept, robot_frame, fixed_frame, robot_frame,
                                         robot_pose)
        return points_to_fixed_frame(kept, frame_id, fixed_frame, robot_frame, robot_pose,
                                     cfg.sensor_frame, sensor)

    def refuse(self, source: str, frame_id: str, reason: str) -> Optional[str]:
        """Record that ``source``'s last message was refused; the text once per frame."""
        self._refused[source] = f'{source}: {reason}: ignored'
        if (source, frame_id) in self._warned:
            return None
        self._warned.add((source, frame_id))
        return self._refused[source] + ' (warned once)'

    def store(self, now: float, source: str, static: np.ndarray, people: np.ndarray,
              stamp_s: Optional[float] = None, stamp_problem: str = '') -> None:
        """
        Keep ``source``'s newest static points and people's points (K, 4), measured at ``now``.

        ``stamp_problem``: why its header stamp was not believed ('' if it was).
        """
        self._refused.pop(source, None)
        if stamp_problem:
            self._stamp_problems[source] = f'{source}: {stamp_problem}'
        else:
            self._stamp_problems.pop(source, None)
        self._points[source] = (now, static, stamp_s)
        self._people[source] = np.asarray(people, dtype=float).reshape(-1, 4)

    def refusals(self) -> List[str]:
        """Return why the sources whose last message was refused (a frame) were refused."""
        return list(self._refused.values())

    def fresh_time(self) -> Optional[float]:
        """
        Return how fresh the obstacle data is: the stalest source's last arrival (None: none).

        Every source that has sent points counts, so one sensor of two going silent ages
        the data as a whole: the collision monitor's source timeout and
        ``require_obstacle_data`` then stop the robot, as Nav2's per-source timeouts do.
        """
        return min((t for t, _, _ in self._points.values()), default=None)

    def newest(self) -> Optional[Tuple[float, Optional[float]]]:
        """Return (arrival time, header stamp) of the newest points of any source."""
        return max(((t, stamp) for t, _, stamp in self._points.values()),
                   key=lambda ts: ts[0], default=None)

    def usable(self, now: float, timeout: float) -> Tuple[Optional[np.ndarray], List[str]]:
        """
        Return the points no older than ``timeout`` (None if none) and the problems.

        A problem is a source refused or stale, or no obstacle data at all.
        """
        problems = list(self._refused.values()) + list(self._stamp_problems.values())
        clouds = []
        for source, (received, pts, _) in sorted(self._points.items()):
            if now - received > timeout:
                problems.append(f'{source}: points {now - received:.2f} s old '
                                f'(> obstacle_timeout {timeout:.2f} s): dropped')
            elif len(pts):
                clouds.append(pts)
        if not self._points and not self._refused:
            problems.append('no obstacle data received')
        return (np.vstack(clouds) if clouds else None), problems

    def people(self, now: float, timeout: float) -> np.ndarray:
        """Return the points on moving tracks (K, 4) [x, y, vx, vy] of the fresh sources."""
        fresh = [self._people[source] for source, (received, _, _) in self._points.items()
                 if now - received <= timeout and source in self._people]
        return np.vstack(fresh) if fresh else np.zeros((0, 4))
