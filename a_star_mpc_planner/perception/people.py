"""
The people round the robot as mpc_node sees them: moving-obstacle tracks per source (no ROS).

:class:`PeopleTracks` sits between the obstacle inputs and the MPC solve: every obstacle
scan goes through a :class:`~.moving_obstacles.MovingObstacleTracks` (one per source),
the points on moving tracks leave the static point barrier, and
:meth:`PeopleTracks.predictions` gives the controllers each moving track's predicted disc
per stage (the ``moving_barrier`` term) and YIELD its crossings. The static map's mask
(:class:`~.static_mask.StaticMapMask`) keeps the walls off the tracks.

The tracks change only in :meth:`PeopleTracks.on_points`, on one thread at a time (the
perception thread, or the caller's). Every other method, on any thread, only swaps
references: a new track config or static mask waits there for the next scan, and
:meth:`PeopleTracks.predictions` reads the copy of the moving tracks that each scan
published, so the control cycle never waits on a scan being tracked.
"""

import copy
from dataclasses import dataclass
import math
from typing import Dict, List, Optional, Sequence, Set, Tuple

import numpy as np

from ..common.param_fields import param
from .moving_obstacles import MovingObstacleConfig, MovingObstacleTracks
from .static_mask import StaticMapMask


@dataclass
class PeopleTracksConfig:
    """Whether the moving obstacles are tracked and predicted (an mpc_node parameter)."""

    predict_moving_obstacles: bool = param(
        True, 'track moving obstacles in the obstacle points and give the controllers their '
        'predicted discs per stage (off: every point is a static barrier point)')


class PeopleTracks:
    """Feed the moving-obstacle tracks of each source and predict them for the solve."""

    def __init__(self, config: Optional[PeopleTracksConfig] = None,
                 track_config: Optional[MovingObstacleConfig] = None):
        self.config = config or PeopleTracksConfig()
        self._track_config = track_config or MovingObstacleConfig()
        self._tracks_by_source: Dict[str, MovingObstacleTracks] = {}   # on_points' own
        self._arrivals: Dict[str, float] = {}   # source -> time of its last scan
        self._mask: Optional[StaticMapMask] = None
        self._static_map = None                 # (occupied, origin_xy, resolution)
        # source -> (the tracks as of its last scan, their moving tracks): for predictions
        self._published: Dict[str, Tuple[MovingObstacleTracks, list]] = {}
        self._stale: Set[str] = set()           # sources to reset at their next scan

    def set_static_map(self, occupied, origin_xy: Sequence[float], resolution: float) -> None:
        """Use a bool (H, W) occupancy grid (row 0 at the bottom) as the static structure."""
        self.install_static_mask(StaticMapMask(occupied, origin_xy, resolution,
                                               self._track_config.static_margin_m),
                                 (occupied, origin_xy, resolution))

    def install_static_mask(self, mask: StaticMapMask, static_map) -> None:
        """Use a mask built elsewhere (a worker thread) of ``static_map`` (from the next scan)."""
        self._static_map, self._mask = static_map, mask

    @property
    def static_map(self):
        """Return the static map in use, ``(occupied, origin_xy, resolution)``, or None."""
        return self._static_map

    @property
    def static_margin_m(self) -> float:
        """Return the margin [m] round occupied cells that the static mask must have."""
        return self._track_config.static_margin_m

    def set_track_config(self, config: MovingObstacleConfig, rebuild: bool = True) -> bool:
        """
        Give every moving-obstacle tracks ``config`` (their tracks are kept).

        Return whether the static mask must be rebuilt (its margin changed); with
        ``rebuild`` it is, here.
        """
        margin_changed = config.static_margin_m != self._track_config.static_margin_m
        self._track_config = config           # the tracks take it at their next scan
        stale = margin_changed and self._static_map is not None
        if stale and rebuild:
            self.set_static_map(*self._static_map)
        return stale

    def on_points(self, source: str, now: float, points: np.ndarray,
                  sensor_xy: Sequence[float]):
        """
        Track one scan of fixed-frame points; return ``(static, people)``.

        ``static``: the points not on moving tracks (M, 2); ``people``: those on them, and
        those on tracks that may be moving (among ``static`` too), with their track's
        velocity (K, 4) [x, y, vx, vy], for the hard checks.
        """
        if not self.config.predict_moving_obstacles:
            return points, np.zeros((0, 4))
        obstacle_tracks = self._tracks_by_source.get(source)
        if obstacle_tracks is None:
            obstacle_tracks = self._tracks_by_source[source] = MovingObstacleTracks(
                self._track_config, self._mask)
        if source in self._stale:             # its sensor was silent: start afresh
            self._stale.discard(source)
            obstacle_tracks.reset()
        obstacle_tracks.config, obstacle_tracks.static_mask = self._track_config, self._mask
        static = obstacle_tracks.update(points, now, sensor_xy=sensor_xy)
        self._arrivals[source] = now
        self._published[source] = (copy.copy(obstacle_tracks),
                                   copy.deepcopy(obstacle_tracks.moving_tracks()))
        return static, np.vstack([obstacle_tracks.moving_points,
                                  obstacle_tracks.maybe_moving_points])

    def predictions(self, now: float, n_steps: int, dt: float,
                    max_age_s: float = math.inf):
        """
        Return ``(ids, discs)``: moving track ids and their (n, N+1, 3) predictions.

        One snapshot: each source's moving tracks as its last scan left them, so ids and
        discs agree; it never waits on a scan being tracked. A source whose last scan
        arrived more than ``max_age_s`` before ``now`` (its sensor stopped) predicts
        nothing, and its tracks are dropped at its next scan: no phantom people
        extrapolated ever further.
        """
        ids, discs = [], [np.zeros((0, n_steps + 1, 3))]
        if self.config.predict_moving_obstacles:
            for source, entry in sorted(dict(self._published).items()):
                if now - self._arrivals.get(source, -math.inf) > max_age_s:
                    self._stale.add(source)
                    if self._published.get(source) is entry:   # not a newer scan's
                        self._published.pop(source, None)
                    continue
                tracks, moving = entry
                tracks.config = self._track_config
                ids += [f'{source}/{t.id}' for t in moving]
                discs.append(tracks.predict(n_steps, dt, stamp_s=now, tracks=moving))
        return ids, np.concatenate(discs)

    @staticmethod
    def diagnostics(ids: List[str]) -> Dict[str, str]:
        """Return the tracks' diagnostics values: how many moving tracks were predicted."""
        return {'moving_obstacles': str(len(ids))}
