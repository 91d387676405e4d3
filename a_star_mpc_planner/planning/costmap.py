"""
Inflated costmap from a ``nav_msgs/OccupancyGrid`` (plain numpy/scipy, no ROS).

Layers, all (H, W) with row 0 at the bottom (the OccupancyGrid convention), so cell
``(row, col)`` has its centre at ``origin + ((col + 0.5) * res, (row + 0.5) * res)``:

- ``obstacle``: occupied cells (``data >= occupied_threshold``), unknown cells when
  ``unknown_is_obstacle``, and live obstacle points (:meth:`Costmap.with_points`, a full
  rebuild, or :meth:`LiveCostmap.set_points`, in place and only near the points changed).
- ``distance``: metres from each cell centre to the nearest obstacle cell centre
  (``scipy.ndimage.distance_transform_edt``).
- ``lethal``: every point of the cell is closer than ``robot_radius`` to an obstacle, or may
  be. A cell is lethal when its centre is within ``robot_radius + resolution / sqrt(2)``
  (half a cell diagonal) of an obstacle, so any point inside a free cell, and any
  straight segment through free cells only, clears ``robot_radius``.
- ``cost``: soft band. Zero beyond ``robot_radius + inflation_radius``, rising linearly to
  ``obstacle_cost_weight`` at ``robot_radius``; unknown cells that are not obstacles add
  ``unknown_cost``. The A* step cost is ``step_length * (1 + cost)``.

Run ``python -m a_star_mpc_planner.planning.costmap`` to plot the layers of a small example.
"""

from dataclasses import dataclass
import math
from typing import Optional, Sequence, Tuple

import numba
import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree

from ..common.param_fields import param

LETHAL_OCCUPANCY = 100
UNKNOWN_OCCUPANCY = -1
# Changed cells are grouped into windows on a grid of tiles this many cells wide.
_TILE_CELLS = 16


@dataclass(frozen=True)
class CostmapConfig:
    """How occupancy becomes lethal cells and a soft cost band."""

    robot_radius: float = param(
        0.20, 'Lethal core: no path point is closer than this to an obstacle [m]',
        min=0.0, max=5.0)
    inflation_radius: float = param(
        0.5, 'Width of the soft cost band beyond robot_radius [m] (0 = no band)',
        min=0.0, max=10.0)
    obstacle_cost_weight: float = param(
        3.0, 'Soft-band cost at robot_radius, falling linearly to 0 at the band edge '
        '(a cell costs step_length * (1 + cost))', min=0.0, max=1000.0)
    occupied_threshold: int = param(
        65, 'Occupancy value (0..100) at or above which a map cell is an obstacle',
        min=1, max=100)
    unknown_is_obstacle: bool = param(
        False, 'Treat unknown map cells (-1) as obstacles; otherwise they are traversable '
        'at unknown_cost')
    unknown_cost: float = param(
        1.0, 'Extra cost of an unknown cell when unknown_is_obstacle is false',
        min=0.0, max=1000.0)


class Costmap:
    """
    Obstacle, distance, lethal and soft-cost layers of one occupancy grid.

    Build with :meth:`from_occupancy`; a Costmap is not changed after construction
    (:meth:`with_points` returns a new one, a full rebuild). :class:`LiveCostmap` is the
    one that changes: in place, only around the live points that changed.
    """

    def __init__(self, map_obstacle: np.ndarray, unknown: np.ndarray, resolution: float,
                 origin_xy: Sequence[float], config: CostmapConfig,
                 live_obstacle: Optional[np.ndarray] = None):
        self.resolution = float(resolution)
        self.origin_xy = (float(origin_xy[0]), float(origin_xy[1]))
        self.config = config
        self.unknown = unknown
        self._map_obstacle = map_obstacle
        self.obstacle = map_obstacle if live_obstacle is None else map_obstacle | live_obstacle
        self.distance = _distance_to_obstacles(self.obstacle, self.resolution)
        self.lethal_distance = config.robot_radius + self.resolution * math.sqrt(0.5)
        self.lethal = self.distance <= self.lethal_distance
        self.cost = self._soft_cost()
        self._kdtree = None
        self._coarse = {}

    def coarse_layers(self, factor: int) -> Tuple[np.ndarray, np.ndarray]:
        """
        (lethal, cost) on a grid ``factor`` times coarser, kept until the costmap changes.

        A coarse cell is lethal when any of its cells is (or lies off the map), and costs
        the most any of its cells costs, so a coarse path keeps to wide, cheap passages.
        """
        if factor not in self._coarse:
            self._coarse[factor] = _pool_max(self.lethal, self.cost, int(factor))
        return self._coarse[factor]

    @property
    def map_obstacle(self) -> np.ndarray:
        """Return the map's own obstacle cells, without live points (read only)."""
        return self._map_obstacle

    @classmethod
    def from_occupancy(cls, data, resolution: float, origin_xy: Sequence[float],
                       config: CostmapConfig = CostmapConfig()) -> 'Costmap':
        """
        Costmap of an OccupancyGrid's data reshaped (H, W) row-major, row 0 at the bottom.

        Values: -1 (or any negative) unknown, 0..100 occupancy probability in percent.
        Raises ValueError for a non-2-D array, or a non-finite or non-positive resolution
        or origin. A (0, 0) map is allowed (plans on it fail with a reason).
        """
        grid = np.asarray(data)
        if grid.ndim != 2:
            raise ValueError(f'occupancy data must be 2-D (H, W), got shape {grid.shape}')
        if not (math.isfinite(resolution) and resolution > 0.0):
            raise ValueError(f'map resolution must be finite and > 0, got {resolution!r}')
        if len(origin_xy) < 2 or not all(math.isfinite(v) for v in origin_xy[:2]):
            raise ValueError(f'map origin must be a finite (x, y), got {origin_xy!r}')
        grid = grid.astype(np.int16)
        unknown = grid < 0
        obstacle = grid >= config.occupied_threshold
        if config.unknown_is_obstacle:
            obstacle |= unknown
        return cls(obstacle, unknown, resolution, origin_xy, config)

    def with_points(self, points_xy) -> 'Costmap':
        """
        Return a new Costmap with the cells holding ``points_xy`` (M, 2) marked as obstacles.

        Points off the map or non-finite are ignored. Earlier live points are replaced,
        not accumulated: the map's own obstacles plus these points.
        """
        live = np.zeros_like(self._map_obstacle)
        rows, cols, on_map = self.world_to_cell(np.asarray(points_xy, float).reshape(-1, 2))
        live[rows[on_map], cols[on_map]] = True
        return Costmap(self._map_obstacle, self.unknown, self.resolution, self.origin_xy,
                       self.config, live)

    @property
    def shape(self) -> Tuple[int, int]:
        """(H, W) in cells."""
        return self.obstacle.shape

    @property
    def is_empty(self) -> bool:
        """Tell whether the map has no cells."""
        return self.obstacle.size == 0

    def world_to_cell(self, points_xy) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(rows, cols, on_map) of the cells holding world points (M, 2) or one (2,)."""
        p = np.atleast_2d(np.asarray(points_xy, dtype=float))
        with np.errstate(invalid='ignore'):
            u = np.floor((p[:, 0] - self.origin_xy[0]) / self.resolution)
            v = np.floor((p[:, 1] - self.origin_xy[1]) / self.resolution)
        h, w = self.shape
        on_map = np.isfinite(u) & np.isfinite(v) & (u >= 0) & (u < w) & (v >= 0) & (v < h)
        cols = np.where(on_map, u, 0).astype(np.int64)
        rows = np.where(on_map, v, 0).astype(np.int64)
        return rows, cols, on_map

    def cell_to_world(self, rows, cols) -> np.ndarray:
        """World (x, y) of cell centres, shape (M, 2)."""
        rows = np.atleast_1d(np.asarray(rows, dtype=float))
        cols = np.atleast_1d(np.asarray(cols, dtype=float))
        return np.column_stack([self.origin_xy[0] + (cols + 0.5) * self.resolution,
                                self.origin_xy[1] + (rows + 0.5) * self.resolution])

    def is_free_xy(self, points_xy) -> np.ndarray:
        """Bool per point: on the map and in a cell that is not lethal."""
        rows, cols, on_map = self.world_to_cell(points_xy)
        if self.is_empty:
            return on_map
        return on_map & ~self.lethal[rows, cols]

    def min_clearance(self, points_xy) -> float:
        """Smallest exact distance [m] from the points to an obstacle cell centre (inf if none)."""
        p = np.asarray(points_xy, dtype=float).reshape(-1, 2)
        if self._kdtree is None:
            # The nearest obstacle cell to a point outside the obstacles is always on the
            # obstacle boundary, so the tree holds boundary cells only.
            inner = ndimage.binary_erosion(self.obstacle, structure=np.ones((3, 3)),
                                           border_value=1)
            rows, cols = np.nonzero(self.obstacle & ~inner)
            self._kdtree = cKDTree(self.cell_to_world(rows, cols)) if rows.size else False
        if self._kdtree is False or p.shape[0] == 0:
            return math.inf
        clearance = self._kdtree.query(p)[0]
        # A point in an obstacle cell is nearest to that cell's own centre (grid Voronoi).
        rows, cols, on_map = self.world_to_cell(p)
        inside = on_map & self.obstacle[rows, cols]
        own_centre = self.cell_to_world(rows[inside], cols[inside])
        clearance[inside] = np.hypot(*(p[inside] - own_centre).T)
        return float(clearance.min())

    def to_occupancy(self) -> np.ndarray:
        """int8 (H, W) for publishing: 100 lethal, 1..99 soft band, 0 free, -1 unknown."""
        out = np.zeros(self.shape, dtype=np.int8)
        band_peak = self.config.obstacle_cost_weight
        if band_peak > 0.0:
            band = np.clip(self._band_cost() / band_peak, 0.0, 1.0)
            out[:] = np.ceil(band * 99.0).astype(np.int8)
        out[self.unknown & ~self.obstacle & (out == 0)] = UNKNOWN_OCCUPANCY
        out[self.lethal] = LETHAL_OCCUPANCY
        return out

    def _band_cost(self, distance: Optional[np.ndarray] = None) -> np.ndarray:
        cfg = self.config
        distance = self.distance if distance is None else distance
        if cfg.inflation_radius <= 0.0:
            return np.zeros(distance.shape)
        band_edge = cfg.robot_radius + cfg.inflation_radius
        fraction = np.clip((band_edge - distance) / cfg.inflation_radius, 0.0, 1.0)
        return cfg.obstacle_cost_weight * fraction

    def _soft_cost(self, distance: Optional[np.ndarray] = None,
                   unknown: Optional[np.ndarray] = None) -> np.ndarray:
        cost = self._band_cost(distance)
        if not self.config.unknown_is_obstacle:
            unknown = self.unknown if unknown is None else unknown
            cost = cost + np.where(unknown, self.config.unknown_cost, 0.0)
        return cost


class LiveCostmap(Costmap):
    """
    A map's costmap plus live obstacle points, updated in place window by window.

    As Nav2's inflation layer does with the bounds its layers report, :meth:`set_points`
    finds the cells whose obstacle state changed (points added or removed since the last
    call), grows them by the reach of the inflation and re-runs the distance transform only
    in those windows. The lethal and soft-cost layers are then the same, bit for bit, as
    those of ``base.with_points(points)``, a full rebuild. The distance layer equals it
    wherever either is at most :attr:`exact_distance_m` (at least the band edge and the
    lethal distance), and is more than that elsewhere, so every threshold up to it
    (lethal, soft band, a goal clearance) reads the same.

    :attr:`version` counts the updates that changed a cell; :attr:`freed_version` is the
    version of the last one that freed an obstacle cell (a path may have become cheaper).
    """

    def __init__(self, base: Costmap, exact_distance_m: float = 0.0):
        if base.obstacle is not base.map_obstacle:      # start from the map alone
            base = Costmap(base.map_obstacle, base.unknown, base.resolution, base.origin_xy,
                           base.config)
        self.resolution, self.origin_xy, self.config = (base.resolution, base.origin_xy,
                                                        base.config)
        self.unknown = base.unknown
        self._map_obstacle = base.map_obstacle
        self.obstacle = base.obstacle.copy()
        self.distance = base.distance.copy()
        self.lethal_distance = base.lethal_distance
        self.lethal = base.lethal.copy()
        self.cost = base.cost.copy()
        self._kdtree = None
        self._coarse = {}
        cfg = base.config
        self.exact_distance_m = max(cfg.robot_radius + cfg.inflation_radius,
                                    self.lethal_distance, float(exact_distance_m))
        self._reach = int(math.ceil(self.exact_distance_m / self.resolution))
        self._live = np.zeros(0, dtype=np.int64)      # sorted flat indices of live cells
        self.version = 0
        self.freed_version = 0
        self.windows = 0                              # windows recomputed by the last update

    @property
    def live_cells(self) -> int:
        """Return the number of cells holding live points."""
        return int(self._live.size)

    def set_points(self, points_xy) -> int:
        """
        Make ``points_xy`` (M, 2) the live points, replacing the earlier ones, in place.

        Points off the map or non-finite are ignored. Return how many cells changed
        between obstacle and free (0: nothing was recomputed).
        """
        self.windows = 0
        if self.is_empty:
            return 0
        rows, cols, on_map = self.world_to_cell(np.asarray(points_xy, float).reshape(-1, 2))
        cells = np.unique(rows[on_map] * self.shape[1] + cols[on_map])
        added = np.setdiff1d(cells, self._live, assume_unique=True)
        removed = np.setdiff1d(self._live, cells, assume_unique=True)
        self._live = cells
        on_map_obstacle = self._map_obstacle.reshape(-1)
        added = added[~on_map_obstacle[added]]
        removed = removed[~on_map_obstacle[removed]]
        if added.size == 0 and removed.size == 0:
            return 0
        flat = self.obstacle.reshape(-1)
        flat[added] = True
        flat[removed] = False
        changed = np.concatenate([added, removed])
        for window in self._windows(changed):
            self._recompute(*window)
        self._kdtree = None
        self._coarse = {}
        self.version += 1
        if removed.size:
            self.freed_version = self.version
        return int(changed.size)

    def _windows(self, changed: np.ndarray):
        """(row0, row1, col0, col1) windows holding every cell within reach of ``changed``."""
        h, w = self.shape
        tile = _TILE_CELLS
        dirty = np.zeros((-(-h // tile), -(-w // tile)), dtype=bool)
        dirty[changed // w // tile, changed % w // tile] = True
        grow = -(-self._reach // tile)
        dirty = ndimage.binary_dilation(dirty, np.ones((2 * grow + 1,) * 2, dtype=bool))
        labels, _ = ndimage.label(dirty, np.ones((3, 3), dtype=bool))
        for rows, cols in ndimage.find_objects(labels):
            yield (rows.start * tile, min(rows.stop * tile, h),
                   cols.start * tile, min(cols.stop * tile, w))

    def _recompute(self, r0: int, r1: int, c0: int, c1: int) -> None:
        """Distance, lethal and cost in the window, from the obstacles within reach of it."""
        h, w = self.shape
        m = self._reach
        e0, e1, f0, f1 = max(r0 - m, 0), min(r1 + m, h), max(c0 - m, 0), min(c1 + m, w)
        obstacle = self.obstacle[e0:e1, f0:f1]
        inner = (slice(r0 - e0, r1 - e0), slice(c0 - f0, c1 - f0))
        distance = _distance_to_obstacles(obstacle, self.resolution)[inner]
        self.distance[r0:r1, c0:c1] = distance
        self.lethal[r0:r1, c0:c1] = distance <= self.lethal_distance
        self.cost[r0:r1, c0:c1] = self._soft_cost(distance, self.unknown[r0:r1, c0:c1])
        self.windows += 1


@numba.njit(cache=True)
def _pool_max(lethal, cost, factor):
    """Coarse (lethal: any, or off the map; cost: max) over ``factor`` x ``factor`` blocks."""
    h, w = lethal.shape
    ch, cw = -(-h // factor), -(-w // factor)
    coarse_lethal = np.zeros((ch, cw), dtype=np.bool_)
    coarse_cost = np.zeros((ch, cw))
    for r in range(ch * factor):
        for c in range(cw * factor):
            i, j = r // factor, c // factor
            if r >= h or c >= w:
                coarse_lethal[i, j] = True
            else:
                coarse_lethal[i, j] |= lethal[r, c]
                coarse_cost[i, j] = max(coarse_cost[i, j], cost[r, c])
    return coarse_lethal, coarse_cost


def _distance_to_obstacles(obstacle: np.ndarray, resolution: float) -> np.ndarray:
    """
    Metres from each cell centre to the nearest obstacle cell centre (inf without any).

    The transform runs in cells and is scaled after, so a distance depends only on the
    integer offset to the nearest obstacle: a window of the map gives the same floats.
    """
    if obstacle.size == 0 or not obstacle.any():
        return np.full(obstacle.shape, np.inf)
    return ndimage.distance_transform_edt(~obstacle) * resolution


def main():
    """Plot the layers of a small example map."""
    import matplotlib.pyplot as plt
    data = np.zeros((80, 120), dtype=np.int8)
    data[20:60, 40:44] = 100
    data[0:10, :] = -1
    data[50:55, 80:110] = 100
    costmap = Costmap.from_occupancy(data, 0.05, (0.0, 0.0), CostmapConfig())
    costmap = costmap.with_points([[1.0, 3.0], [1.05, 3.0], [5.0, 1.0]])
    extent = (0, data.shape[1] * 0.05, 0, data.shape[0] * 0.05)
    fig, axes = plt.subplots(1, 3, figsize=(14, 4))
    for ax, (title, layer) in zip(axes, [('occupancy', data), ('cost', costmap.cost),
                                         ('published costmap', costmap.to_occupancy())]):
        ax.imshow(layer, origin='lower', extent=extent)
        ax.set_title(title)
    plt.show()


if __name__ == '__main__':
    main()
