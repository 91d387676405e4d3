"""
The obstacle points mpc_node keeps, per source, in plain Python (no rclpy).

Each source (the cloud, the scan) keeps its latest points in the fixed frame with
their arrival time and header stamp. Points older than ``obstacle_timeout`` are never
used; a source whose last message was refused (an unknown frame) or whose points went stale is
reported, so that the navigator can say so in its diagnostics. The points of people (moving
tracks) are kept apart, with their velocity: the solver sees people as predicted discs, the
hard checks (the proximity stop, the collision monitor) see their points too.
"""

from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from ..common.frames import points_to_fixed_frame


class ObstacleInputs:
    """The latest obstacle points of each source, and what is wrong with them."""

    def __init__(self):
        self._points: Dict[str, Tuple[float, np.ndarray, Optional[float]]] = {}
        self._people: Dict[str, np.ndarray] = {}  # source -> (K, 4) [x, y, vx, vy]
        self._refused: Dict[str, str] = {}       # source -> why its last message was refused
        self._warned = set()                     # (source, frame) refusals already logged

    def add(self, now: float, source: str, points, frame_id: str, fixed_frame: str,
            robot_frame: str, robot_pose: Sequence[float], cfg,
            stamp_s: Optional[float] = None, keep=None) -> Optional[str]:
        """
        Take (M, 2) or (M, 3) ``points`` in ``frame_id``; return a warning text if refused.

        :meth:`place`, then ``keep``, then :meth:`store`, in one call. ``keep``
        (optional) maps the placed (M, 2) points to the static ones to store, or to
        ``(static, people)`` with people's points (K, 4) [x, y, vx, vy] kept apart.
        """
        fixed, reason = self.place(points, frame_id, fixed_frame, robot_frame, robot_pose, cfg)
        if fixed is None:
            return self.refuse(source, frame_id, reason)
        kept = fixed if keep is None else keep(fixed)
        people = np.zeros((0, 4))
        if isinstance(kept, tuple):
            kept, people = kept
        self.store(now, source, kept, people, stamp_s)
        return None

    @staticmethod
    def place(points, frame_id: str, fixed_frame: str, robot_frame: str,
              robot_pose: Sequence[float], cfg) -> Tuple[Optional[np.ndarray], str]:
        """
        Return (M, 2) ``points`` in ``frame_id`` placed in the fixed frame, or (None, why).

        3-D points outside ``[cfg.obstacle_z_min, cfg.obstacle_z_max]`` are dropped
        first. The frame rule is :func:`frames.points_to_fixed_frame` with the sensor
        mounting of ``cfg``. It keeps no state: any thread may call it.
        """
        pts = np.asarray(points, dtype=float)
        pts = pts.reshape(-1, pts.shape[-1] if pts.ndim == 2 else 2)
        if pts.shape[1] >= 3:
            pts = pts[(pts[:, 2] >= cfg.obstacle_z_min) & (pts[:, 2] <= cfg.obstacle_z_max)]
        pts = pts[:, :2]
        pts = pts[np.isfinite(pts).all(axis=1)]
        return points_to_fixed_frame(
            pts, frame_id, fixed_frame, robot_frame, robot_pose, cfg.sensor_frame,
            (cfg.sensor_x, cfg.sensor_y, cfg.sensor_yaw))

    def refuse(self, source: str, frame_id: str, reason: str) -> Optional[str]:
        """Record that ``source``'s last message was refused; the text once per frame."""
        self._refused[source] = f'{source}: {reason}: ignored'
        if (source, frame_id) in self._warned:
            return None
        self._warned.add((source, frame_id))
        return self._refused[source] + ' (warned once)'

    def store(self, now: float, source: str, static: np.ndarray, people: np.ndarray,
              stamp_s: Optional[float] = None) -> None:
        """Keep ``source``'s newest static points and people's points (K, 4)."""
        self._refused.pop(source, None)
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
        problems = list(self._refused.values())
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
