"""
Clustering of obstacle points: connected groups of nearby points, their discs, occlusion.

Points closer than a distance are connected (``cKDTree`` pairs and connected components);
a cluster gives a centre and an extent radius, and with the sensor position known its
centre is moved away from the sensor, which sees only a disc's near side.
"""

from dataclasses import dataclass
import math
from typing import List, Optional, Sequence, Tuple

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from ..common.geometry import wrap_angle


@dataclass
class Cluster:
    """A group of nearby points: estimated centre, extent radius and the point indices."""

    centre: np.ndarray        # (2,)
    radius: float
    indices: np.ndarray       # (K,) into the points given to cluster_points
    occluded: bool = False    # partly hidden behind a nearer point (see occluded_clusters)


def cluster_points(points_xy: np.ndarray, distance_m: float, min_points: int = 1,
                   sensor_xy: Optional[Sequence[float]] = None,
                   near_side_offset: float = 0.0) -> List[Cluster]:
    """
    Group finite points (M, 2) into clusters of points linked by gaps below ``distance_m``.

    Clusters with fewer than ``min_points`` are dropped. With ``sensor_xy``, a cluster's
    centre is its centroid moved away from the sensor by ``near_side_offset`` times its half
    width across the line of sight; its radius is the largest distance from that centre.
    """
    points = np.asarray(points_xy, dtype=float).reshape(-1, 2)
    n = len(points)
    if n == 0:
        return []
    pairs = cKDTree(points).query_pairs(distance_m, output_type='ndarray')
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, labels = connected_components(graph, directed=False)
    order = np.argsort(labels, kind='stable')
    starts = np.flatnonzero(np.diff(labels[order], prepend=-1))
    clusters = []
    for indices in np.split(order, starts[1:]):
        if len(indices) >= min_points:
            centre, radius = disc_of(points[indices], sensor_xy, near_side_offset)
            clusters.append(Cluster(centre, radius, indices))
    return clusters


def occluded_clusters(clusters: Sequence[Cluster], points_xy: np.ndarray,
                      sensor_xy: Sequence[float], gap_rad: float) -> np.ndarray:
    """
    Flag the clusters that nearer points may partly hide from the sensor.

    A cluster's bearing span from ``sensor_xy`` is widened by ``gap_rad`` on each side; a
    point in that span closer than the cluster's farthest point may hide part of it, so
    its centre is unreliable. ``indices`` of the clusters refer to ``points_xy``; returns
    a bool per cluster.
    """
    out = np.zeros(len(clusters), dtype=bool)
    if not clusters:
        return out
    offset = np.asarray(points_xy, dtype=float) - np.asarray(sensor_xy, dtype=float)[:2]
    ranges = np.hypot(offset[:, 0], offset[:, 1])
    bearings = np.arctan2(offset[:, 1], offset[:, 0])
    for i, cluster in enumerate(clusters):
        mid = math.atan2(*(cluster.centre - np.asarray(sensor_xy, dtype=float)[:2])[::-1])
        relative = wrap_angle(bearings - mid)
        own = relative[cluster.indices]
        candidates = ((relative >= own.min() - gap_rad) & (relative <= own.max() + gap_rad)
                      & (ranges < ranges[cluster.indices].max()))
        candidates[cluster.indices] = False
        out[i] = bool(candidates.any())
    return out


def disc_of(points: np.ndarray, sensor_xy, near_side_offset: float) -> Tuple[np.ndarray, float]:
    """Estimate the centre and radius of a cluster seen from ``sensor_xy`` (None: centroid)."""
    centre = points.mean(axis=0)
    if sensor_xy is not None and near_side_offset > 0.0:
        sight = centre - np.asarray(sensor_xy, dtype=float)[:2]
        length = math.hypot(sight[0], sight[1])
        if math.isfinite(length) and length > 1e-9:
            sight /= length
            across = (points - centre) @ np.array([-sight[1], sight[0]])
            half_width = 0.5 * float(across.max() - across.min())
            centre = centre + near_side_offset * half_width * sight
    radius = float(np.sqrt(((points - centre) ** 2).sum(axis=1).max()))
    return centre, radius
