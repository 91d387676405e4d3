"""
Moving-obstacle tracks: lidar points to tracked, predicted discs (plain numpy/scipy, no ROS).

Each scan (obstacle points in the fixed map/odom frame, plus a timestamp) goes through:

1. Cleaning: non-finite rows are dropped; points on static map structure (a
   :class:`~.static_mask.StaticMapMask` or any callable ``points (M, 2) -> bool (M,)``)
   are kept for the barrier but never tracked, so walls never become moving obstacles.
2. Clustering (:mod:`.clustering`): points closer than ``cluster_distance_m`` are
   connected; clusters with fewer than ``min_cluster_points`` or wider than
   ``max_cluster_radius_m`` are not tracked. A cluster gives a centre and an extent radius;
   with the sensor position known, the centre is moved away from the sensor because a lidar
   sees only the near side of a disc.
3. Association: clusters are matched to the tracks' predicted positions
   (``linear_sum_assignment`` on the distances) within a gate of ``gate_distance_m``
   widened by the track's position uncertainty.
4. Estimation: each track runs a constant-velocity Kalman filter, state ``[x, y, vx, vy]``,
   white-noise acceleration process noise and position measurement noise. A cluster
   partly hidden behind a nearer point (known only with the sensor position) keeps its
   track alive without updating it. Unmatched clusters start tracks; a track unseen for
   ``track_timeout_s`` is deleted; a track is confirmed after ``confirm_hits`` hits.
   Track ids are never reused.
5. Classification: a confirmed track is moving when its speed, less
   ``speed_confidence_sigma`` standard deviations, exceeds ``speed_threshold_mps``. A
   track not moving that is unconfirmed, or whose speed exceeds the threshold without that
   confidence, may be moving.

:meth:`MovingObstacleTracks.update` returns the points that are not on a moving track
(static structure and static clusters), for the existing point barrier; the points on a
moving track, with its velocity, stay in :attr:`MovingObstacleTracks.moving_points` for
the hard checks (the collision monitor, the proximity stop). The points on a track that
may be moving (a new one, or one whose speed is not yet sure: a person walking out of
the robot's disc starts such a track) are in
:attr:`MovingObstacleTracks.maybe_moving_points` for them too, and stay among the static
points. A cluster that merges a walker with what it passes (a person, an unmapped object,
within ``cluster_distance_m``) is split, whichever of their tracks it matched: a point
belongs to the track (the matched one, or a confirmed one left unmatched) whose extent
round its predicted centre it is least outside, by at most ``track_point_margin_m``; each
track takes its part, and the points no track takes are a cluster of their own, matched
to the free tracks (or a new one). So an object never takes a walker's velocity, and its
points stay static (or may be moving through its own track only). Tracks that all may be
moving (none sure of its class) are not cut apart: the matched one takes the cluster.
:meth:`MovingObstacleTracks.predict` gives each moving track's positions over a horizon
with a radius inflated by its position uncertainty; the controllers pack them into a fixed
number of NLP parameter slots (``control.mpc.obstacles.pack_obstacle_slots``).

Bad input never raises: non-finite points are dropped, an empty scan only ages the tracks,
a scan with a non-finite timestamp or the same timestamp as the last is ignored, a
timestamp earlier than the last resets the tracks (as after a bag loop or a simulator
restart) and the scan starts it afresh, and a long gap deletes the tracks by timeout.

Run ``python -m a_star_mpc_planner.perception.moving_obstacles`` for the per-scan update time.
"""

from dataclasses import dataclass
import itertools
import math
from typing import Callable, List, Optional, Sequence, Tuple

import numpy as np
from scipy.optimize import linear_sum_assignment

from ..common.param_fields import param
from .clustering import Cluster, cluster_points, disc_of, occluded_clusters
from .static_mask import StaticMapMask


StaticMask = Callable[[np.ndarray], np.ndarray]


@dataclass(frozen=True)
class MovingObstacleConfig:
    """Clustering, tracking, moving/static classification and prediction of moving obstacles."""

    static_margin_m: float = param(
        0.15, 'A point this close to an occupied map cell is static structure [m]',
        min=0.0, max=2.0)
    cluster_distance_m: float = param(
        0.3, 'Points closer than this belong to the same cluster [m]', min=0.01, max=2.0)
    min_cluster_points: int = param(
        3, 'Clusters with fewer points are not tracked (they stay barrier points)',
        min=1, max=1000)
    max_cluster_radius_m: float = param(
        1.0, 'Clusters wider than this radius are not tracked (unmapped walls) [m]',
        min=0.05, max=10.0)
    near_side_offset: float = param(
        math.pi / 4.0, 'Cluster centre moved away from the sensor by this times its half '
        'width (a lidar sees a disc\'s near side; pi/4 for a disc; 0 = centroid)',
        min=0.0, max=2.0)
    min_radius_m: float = param(
        0.1, 'Smallest extent radius of a tracked obstacle [m]', min=0.0, max=5.0)
    radius_smoothing: float = param(
        0.3, 'Weight of the newest cluster radius in a track\'s smoothed extent (1 = newest)',
        min=0.01, max=1.0)
    gate_distance_m: float = param(
        0.6, 'A cluster farther than this (plus the uncertainty term) from a track\'s '
        'predicted position cannot update it [m]', min=0.01, max=5.0)
    gate_k_sigma: float = param(
        2.0, 'Gate widening: this times the std dev of the predicted position, largest '
        'direction (a track coasting through an occlusion keeps its id)', min=0.0, max=10.0)
    max_gate_distance_m: float = param(
        1.5, 'Cap on the widened gate [m]', min=0.01, max=10.0)
    measurement_sigma_m: float = param(
        0.05, 'Std dev of a cluster centre measurement [m]', min=1e-4, max=2.0)
    accel_sigma_mps2: float = param(
        0.5, 'Process noise: std dev of white-noise acceleration [m/s^2]', min=1e-3, max=20.0)
    initial_speed_sigma_mps: float = param(
        1.0, 'Std dev of a new track\'s velocity (it starts at zero) [m/s]',
        min=0.01, max=10.0)
    occlusion_gap_rad: float = param(
        0.035, 'A cluster with a nearer point within this bearing of its edges is occluded: '
        'it keeps its track alive but does not update it (about 2 beams of 360) [rad]',
        min=0.0, max=0.5)
    confirm_hits: int = param(
        3, 'Scans with a matched cluster before a track is confirmed', min=1, max=100)
    track_timeout_s: float = param(
        0.5, 'A track unseen for longer than this is deleted [s]', min=0.01, max=10.0)
    speed_threshold_mps: float = param(
        0.15, 'Speed a confirmed track must exceed (with confidence) to be moving [m/s]',
        min=0.0, max=10.0)
    speed_confidence_sigma: float = param(
        1.0, 'Moving when speed - this * speed std dev > speed_threshold_mps', min=0.0, max=10.0)
    prediction_k_sigma: float = param(
        2.0, 'Predicted radius = extent + this * sqrt(largest position covariance '
        'eigenvalue)', min=0.0, max=10.0)
    max_inflation_m: float = param(
        0.25, 'Cap on the uncertainty added to a predicted radius [m] (the controller '
        'replans at its rate, so the far stages need not bar a whole corridor; 0.5 blocks '
        'a person walking head-on down a 3 m corridor)', min=0.0, max=10.0)
    track_point_margin_m: float = param(
        0.1, 'A point farther than a track\'s extent plus this from its predicted centre '
        'is not the track\'s: a cluster holding a walker and what it passes (a person, an '
        'object) is split, each point to the track whose extent it is least outside, the '
        'rest a cluster of its own [m]',
        min=0.0, max=2.0)


@dataclass
class Track:
    """One tracked obstacle: Kalman state ``[x, y, vx, vy]``, covariance and bookkeeping."""

    id: int
    state: np.ndarray         # (4,) [x, y, vx, vy]
    covariance: np.ndarray    # (4, 4)
    radius: float             # smoothed extent [m]
    first_seen_s: float
    last_seen_s: float
    hits: int = 1
    confirmed: bool = False
    moving: bool = False
    maybe_moving: bool = False   # not moving: unconfirmed, or faster than the threshold unsure

    @property
    def position(self) -> np.ndarray:
        """Estimated (x, y) [m]."""
        return self.state[:2].copy()

    @property
    def velocity(self) -> np.ndarray:
        """Estimated (vx, vy) [m/s]."""
        return self.state[2:].copy()

    @property
    def speed(self) -> float:
        """Estimated speed [m/s]."""
        return float(math.hypot(self.state[2], self.state[3]))

    @property
    def speed_sigma(self) -> float:
        """Std dev of the speed along the estimated direction (largest one when at rest)."""
        velocity_cov = self.covariance[2:, 2:]
        speed = self.speed
        if speed < 1e-9:
            return math.sqrt(max(float(np.linalg.eigvalsh(velocity_cov)[-1]), 0.0))
        direction = self.state[2:] / speed
        return math.sqrt(max(float(direction @ velocity_cov @ direction), 0.0))


def _transition(dt: float) -> np.ndarray:
    f = np.eye(4)
    f[0, 2] = f[1, 3] = dt
    return f


def _process_noise(dt: float, accel_sigma: float) -> np.ndarray:
    """Return the white-noise acceleration noise over ``dt``: q [[dt^3/3, dt^2/2], [., dt]]."""
    q = accel_sigma * accel_sigma
    per_axis = q * np.array([[dt ** 3 / 3.0, dt ** 2 / 2.0], [dt ** 2 / 2.0, dt]])
    return np.kron(per_axis, np.eye(2))


class MovingObstacleTracks:
    """
    Track obstacle clusters over scans; report moving ones and predict them over a horizon.

    Feed every scan to :meth:`update`; read :attr:`tracks`, :meth:`moving_tracks` and
    :meth:`predict`. A static mask (callable, e.g. :class:`StaticMapMask`) keeps map
    structure out of the tracks; set it with ``static_mask=`` or :meth:`set_static_map`.
    """

    def __init__(self, config: Optional[MovingObstacleConfig] = None,
                 static_mask: Optional[StaticMask] = None):
        self.config = config or MovingObstacleConfig()
        self.static_mask = static_mask
        self.tracks: List[Track] = []
        self.stamp_s: Optional[float] = None
        self.moving_points = np.zeros((0, 4))   # last scan's points on moving tracks [x, y, v]
        self.maybe_moving_points = np.zeros((0, 4))   # ... on tracks that may be moving
        self._ids = itertools.count()

    def set_static_map(self, occupied: np.ndarray, origin_xy: Sequence[float],
                       resolution: float) -> None:
        """Use an occupancy grid (bool (H, W), row 0 at the bottom) as the static mask."""
        self.static_mask = StaticMapMask(occupied, origin_xy, resolution,
                                         self.config.static_margin_m)

    def reset(self) -> None:
        """Forget all tracks and the last timestamp (ids keep counting up)."""
        self.tracks = []
        self.stamp_s = None
        self.moving_points = np.zeros((0, 4))
        self.maybe_moving_points = np.zeros((0, 4))

    def moving_tracks(self) -> List[Track]:
        """Return the confirmed tracks classified as moving."""
        return [t for t in self.tracks if t.moving]

    def update(self, points_xy, stamp_s: float,
               sensor_xy: Optional[Sequence[float]] = None) -> np.ndarray:
        """
        Process one scan of obstacle points (M, 2) taken at ``stamp_s`` [s].

        ``sensor_xy`` (the lidar's position, same frame) improves the cluster centres.
        Return the finite points not on a moving track (K, 2), for the point barrier.
        """
        points = _finite_points(points_xy)
        stamp = float(stamp_s) if _is_number(stamp_s) else math.nan
        if not math.isfinite(stamp) or (self.stamp_s is not None and stamp == self.stamp_s):
            return self._points_off_moving_tracks(points)
        if self.stamp_s is not None and stamp < self.stamp_s:
            self.reset()
        if sensor_xy is not None:
            sensor_xy = np.asarray(sensor_xy, dtype=float).reshape(-1)[:2]
            if sensor_xy.size < 2 or not np.all(np.isfinite(sensor_xy)):
                sensor_xy = None
        if self.stamp_s is not None:
            self._predict_tracks(stamp - self.stamp_s)
        self.stamp_s = stamp
        self.tracks = [t for t in self.tracks
                       if stamp - t.last_seen_s <= self.config.track_timeout_s]
        clusters = self._clusters(points, sensor_xy)
        matched = self._associate(clusters, range(len(self.tracks)), range(len(clusters)))
        matched, rest = self._split_merged(clusters, matched, points, sensor_xy)
        free = sorted(set(range(len(self.tracks))) - {t for t, _ in matched})
        matched += self._associate(clusters, free, rest)
        for track_index, cluster_index in matched:
            self._correct(self.tracks[track_index], clusters[cluster_index], stamp)
        seen = [(self.tracks[t], c) for t, c in matched]    # (track, cluster) of this scan
        unmatched = set(range(len(clusters))) - {c for _, c in matched}
        for cluster_index in sorted(unmatched):
            self.tracks.append(self._new_track(clusters[cluster_index], stamp))
            seen.append((self.tracks[-1], cluster_index))
        for track in self.tracks:
            self._classify(track)
        on_moving = np.zeros(len(points), dtype=bool)
        maybe = np.zeros(len(points), dtype=bool)
        velocity = np.zeros((len(points), 2))
        for track, cluster_index in seen:
            indices = clusters[cluster_index].indices
            if track.moving:
                on_moving[indices] = True
            elif track.maybe_moving:
                maybe[indices] = True
            velocity[indices] = track.velocity
        self.moving_points = np.column_stack([points[on_moving], velocity[on_moving]])
        self.maybe_moving_points = np.column_stack([points[maybe], velocity[maybe]])
        return points[~on_moving]

    def _split_merged(self, clusters: List[Cluster], matched: List[Tuple[int, int]],
                      points: np.ndarray, sensor_xy) -> Tuple[List[Tuple[int, int]], List[int]]:
        """
        Split each matched cluster into the parts of the tracks whose points it holds.

        A cluster may merge a walker with what it passes (a person, an unmapped object),
        and either's track may have won it; the other's may be left unmatched. Each track
        takes its share of the cluster (:meth:`_shares`); a part too small to measure
        (under ``min_cluster_points``) keeps its track alive without updating it. The
        points no track takes are a cluster of their own, matched to the free tracks (or
        a new one).

        The parts are written into ``clusters`` (the first in the matched cluster's place).
        Return the (track, cluster) pairs and the indices of the rest's clusters.
        """
        min_points = self.config.min_cluster_points
        taken = {t for t, _ in matched}
        claimants = [i for i, t in enumerate(self.tracks) if t.confirmed and i not in taken]
        pairs, rest = [], []
        for (track_index, cluster_index), close in zip(
                matched, self._within_reach(clusters, matched, claimants)):
            others = [claimants[j] for j in np.flatnonzero(close) if claimants[j] not in taken]
            if not others and not self.tracks[track_index].moving:
                pairs.append((track_index, cluster_index))      # the matched track's, whole
                continue
            candidates = [track_index] + others
            cluster = clusters[cluster_index]
            owner = self._shares(points[cluster.indices], candidates)
            pieces = [(candidates[k], owner == k) for k in sorted(set(owner.tolist()) - {-1})]
            if (owner < 0).sum() >= min_points:
                pieces.append((None, owner < 0))
            for n, (track, part) in enumerate(pieces):
                piece = self._part(cluster, part, points, sensor_xy,
                                   track is not None and part.sum() < min_points)
                if n:
                    clusters.append(piece)
                    index = len(clusters) - 1
                else:
                    clusters[cluster_index], index = piece, cluster_index
                if track is None:
                    rest.append(index)
                else:
                    pairs.append((track, index))
                    taken.add(track)
        return pairs, rest

    def _within_reach(self, clusters: List[Cluster], matched: List[Tuple[int, int]],
                      claimants: List[int]) -> np.ndarray:
        """Tell for each matched cluster which claimants may own some of its points."""
        if not matched or not claimants:
            return np.zeros((len(matched), 0), dtype=bool)
        reach = np.array([[*self.tracks[i].state[:2], self.tracks[i].radius] for i in claimants])
        discs = np.array([[*clusters[c].centre, clusters[c].radius] for _, c in matched])
        gap = np.hypot(*(discs[:, None, :2] - reach[None, :, :2]).transpose(2, 0, 1))
        return gap <= discs[:, None, 2] + reach[None, :, 2] + self.config.track_point_margin_m

    def _shares(self, points: np.ndarray, candidates: List[int]) -> np.ndarray:
        """
        Return each point's share: its track's index in ``candidates``, -1 for the rest.

        ``candidates[0]`` is the matched track, the others the confirmed tracks left
        unmatched. When another candidate owns points (:meth:`_owners`), each point goes
        to its owner; not when every track involved may be moving: none is sure of its
        class, and a track that coasted through an occlusion may trail its person by more
        than the gap to the next, so the matched track takes all. With no other owner, a
        moving matched track takes its own points (the rest is what it passes) and any
        other track all.
        """
        owner = self._owners(points, [self.tracks[i] for i in candidates])
        owned = set(owner.tolist()) - {-1}
        involved = [self.tracks[candidates[k]] for k in owned | {0}]
        if owned - {0} and not all(t.maybe_moving for t in involved):
            return owner
        if 0 in owned and self.tracks[candidates[0]].moving:
            return owner
        return np.zeros_like(owner)

    def _owners(self, points: np.ndarray, tracks: List[Track]) -> np.ndarray:
        """
        Return for each point the index in ``tracks`` of the track it belongs to, or -1.

        A point belongs to the track whose extent round its predicted centre it is least
        outside, if by at most ``track_point_margin_m``.
        """
        if not tracks:
            return np.full(len(points), -1)
        centres = np.array([t.state[:2] for t in tracks])
        radii = np.array([t.radius for t in tracks])
        outside = np.hypot(*(points[None, :, :] - centres[:, None, :]).transpose(2, 0, 1))
        outside -= radii[:, None]
        nearest = np.argmin(outside, axis=0)
        least = outside[nearest, np.arange(len(points))]
        return np.where(least <= self.config.track_point_margin_m, nearest, -1)

    def _part(self, cluster: Cluster, part: np.ndarray, points: np.ndarray, sensor_xy,
              unmeasured: bool = False) -> Cluster:
        """Return the cluster of ``cluster``'s points in ``part`` (unmeasured: occluded)."""
        if part.all():
            if not unmeasured:
                return cluster
            centre, radius = cluster.centre, cluster.radius
        else:
            centre, radius = disc_of(points[cluster.indices[part]], sensor_xy,
                                     self.config.near_side_offset)
        return Cluster(centre, radius, cluster.indices[part], cluster.occluded or unmeasured)

    def predict(self, n_steps: int, dt: float, stamp_s: Optional[float] = None,
                tracks: Optional[List[Track]] = None) -> np.ndarray:
        """
        Predict the moving tracks over ``n_steps`` stages of ``dt`` [s]: (n, N+1, 3) [x, y, r].

        ``tracks``: the moving tracks to predict, as :meth:`moving_tracks` returned them
        (one snapshot, so that the caller's ids and these discs agree); default: now's.

        Stage 0 is the last scan's time, or ``stamp_s`` when it is later. Positions follow
        each track's constant velocity; the radius is the extent plus ``prediction_k_sigma``
        times the root of the largest eigenvalue of the predicted position covariance, the
        addition capped at ``max_inflation_m`` and made non-decreasing over the stages.
        """
        n_steps = int(n_steps)
        if n_steps < 0 or not (math.isfinite(dt) and dt >= 0.0):
            raise ValueError(f'need n_steps >= 0 and a finite dt >= 0, got {n_steps}, {dt}')
        moving = self.moving_tracks() if tracks is None else tracks
        out = np.zeros((len(moving), n_steps + 1, 3))
        if not moving:
            return out
        lead = 0.0
        if stamp_s is not None and _is_number(stamp_s) and math.isfinite(stamp_s):
            lead = max(0.0, float(stamp_s) - self.stamp_s)
        cfg = self.config
        t = lead + dt * np.arange(n_steps + 1)
        q = cfg.accel_sigma_mps2 ** 2
        for i, track in enumerate(moving):
            p, v = track.state[:2], track.state[2:]
            out[i, :, :2] = p + t[:, None] * v
            cov = track.covariance
            cross = cov[:2, 2:] + cov[2:, :2]
            pos_cov = (cov[:2, :2] + t[:, None, None] * cross
                       + (t ** 2)[:, None, None] * cov[2:, 2:]
                       + (q * t ** 3 / 3.0)[:, None, None] * np.eye(2))
            a, b, c = pos_cov[:, 0, 0], pos_cov[:, 0, 1], pos_cov[:, 1, 1]
            largest = 0.5 * (a + c) + np.sqrt(0.25 * (a - c) ** 2 + b * b)
            inflation = np.minimum(cfg.prediction_k_sigma * np.sqrt(np.maximum(largest, 0.0)),
                                   cfg.max_inflation_m)
            out[i, :, 2] = track.radius + np.maximum.accumulate(inflation)
        return out

    # -- steps of update ------------------------------------------------------------------
    def _trackable(self, points: np.ndarray) -> np.ndarray:
        """Tell for each point whether it is off static structure."""
        if self.static_mask is None or len(points) == 0:
            return np.ones(len(points), dtype=bool)
        return ~np.asarray(self.static_mask(points), dtype=bool).reshape(len(points))

    def _clusters(self, points: np.ndarray, sensor_xy) -> List[Cluster]:
        """Cluster the points off static structure; indices refer to ``points``."""
        cfg = self.config
        trackable = np.flatnonzero(self._trackable(points))
        clusters = cluster_points(points[trackable], cfg.cluster_distance_m,
                                  cfg.min_cluster_points, sensor_xy, cfg.near_side_offset)
        clusters = [c for c in clusters if c.radius <= cfg.max_cluster_radius_m]
        for cluster in clusters:
            cluster.indices = trackable[cluster.indices]
        if sensor_xy is not None:
            hidden = occluded_clusters(clusters, points, sensor_xy, cfg.occlusion_gap_rad)
            for cluster, occluded in zip(clusters, hidden):
                cluster.occluded = bool(occluded)
        return clusters

    def _predict_tracks(self, dt: float) -> None:
        f = _transition(dt)
        q = _process_noise(dt, self.config.accel_sigma_mps2)
        for track in self.tracks:
            track.state = f @ track.state
            track.covariance = f @ track.covariance @ f.T + q

    def _associate(self, clusters: List[Cluster], track_indices,
                   cluster_indices) -> List[Tuple[int, int]]:
        """
        Match tracks to clusters, least total distance in gate, among the given indices.

        Return (track, cluster) index pairs into ``self.tracks`` and ``clusters``.
        """
        track_indices, cluster_indices = list(track_indices), list(cluster_indices)
        if not track_indices or not cluster_indices:
            return []
        tracks = [self.tracks[i] for i in track_indices]
        predicted = np.array([t.state[:2] for t in tracks])
        centres = np.array([clusters[i].centre for i in cluster_indices])
        distance = np.hypot(*(predicted[:, None, :] - centres[None, :, :]).transpose(2, 0, 1))
        cfg = self.config
        sigma = np.sqrt([max(float(np.linalg.eigvalsh(t.covariance[:2, :2])[-1]), 0.0)
                         for t in tracks])
        gate = np.minimum(cfg.gate_distance_m + cfg.gate_k_sigma * sigma,
                          cfg.max_gate_distance_m)[:, None]
        inside = distance <= gate
        rows, cols = linear_sum_assignment(np.where(inside, distance, 1e6))
        keep = inside[rows, cols]
        return [(track_indices[r], cluster_indices[c]) for r, c in zip(rows[keep], cols[keep])]

    def _correct(self, track: Track, cluster: Cluster, stamp: float) -> None:
        """Kalman-update ``track`` with the cluster centre (an occluded one keeps it alive)."""
        track.last_seen_s = stamp
        if cluster.occluded:
            return
        cov = track.covariance
        innovation_cov = cov[:2, :2] + self.config.measurement_sigma_m ** 2 * np.eye(2)
        gain = np.linalg.solve(innovation_cov, cov[:2, :]).T          # P H^T S^-1, (4, 2)
        track.state = track.state + gain @ (cluster.centre - track.state[:2])
        cov = cov - gain @ cov[:2, :]
        track.covariance = 0.5 * (cov + cov.T)
        w = self.config.radius_smoothing
        track.radius = max(self.config.min_radius_m,
                           (1.0 - w) * track.radius + w * cluster.radius)
        track.hits += 1
        track.confirmed = track.confirmed or track.hits >= self.config.confirm_hits

    def _new_track(self, cluster: Cluster, stamp: float) -> Track:
        cfg = self.config
        covariance = np.diag([cfg.measurement_sigma_m ** 2] * 2
                             + [cfg.initial_speed_sigma_mps ** 2] * 2)
        return Track(id=next(self._ids), state=np.r_[cluster.centre, 0.0, 0.0],
                     covariance=covariance, radius=max(cfg.min_radius_m, cluster.radius),
                     first_seen_s=stamp, last_seen_s=stamp,
                     confirmed=cfg.confirm_hits <= 1)

    def _classify(self, track: Track) -> None:
        cfg = self.config
        confident_speed = track.speed - cfg.speed_confidence_sigma * track.speed_sigma
        track.moving = track.confirmed and confident_speed > cfg.speed_threshold_mps
        track.maybe_moving = not track.moving and (
            not track.confirmed or track.speed > cfg.speed_threshold_mps)

    def _points_off_moving_tracks(self, points: np.ndarray) -> np.ndarray:
        """Return the points not on a moving track (an ignored scan); keep the others."""
        moving = self.moving_tracks()
        if not moving or len(points) == 0:
            self.moving_points = np.zeros((0, 4))
            return points
        confirmed = [t for t in self.tracks if t.confirmed]
        owner = self._owners(points, confirmed)
        on_moving = owner >= 0
        on_moving[on_moving] = [confirmed[k].moving for k in owner[on_moving]]
        velocity = np.array([t.velocity for t in confirmed] + [np.zeros(2)])[owner]
        self.moving_points = np.column_stack([points[on_moving], velocity[on_moving]])
        return points[~on_moving]


def _finite_points(points_xy) -> np.ndarray:
    """Return the finite rows of (M, >=2) points as (K, 2) floats (empty if unusable)."""
    try:
        p = np.asarray(points_xy, dtype=float)
    except (TypeError, ValueError):
        return np.zeros((0, 2))
    if p.ndim == 1 and p.size % 2 == 0:
        p = p.reshape(-1, 2)
    if p.ndim != 2 or p.shape[1] < 2:
        return np.zeros((0, 2))
    p = p[:, :2]
    return p[np.isfinite(p).all(axis=1)]


def _is_number(value) -> bool:
    try:
        float(value)
    except (TypeError, ValueError):
        return False
    return True
