"""
Static map structure: which obstacle points lie on a wall of the static map (no ROS).

:class:`StaticMapMask` is the distance transform of an occupancy grid's occupied cells;
the moving-obstacle tracks never track a point it calls static, so walls never become
moving obstacles.
"""

import math
from typing import Sequence

import numpy as np
from scipy import ndimage


class StaticMapMask:
    """
    Tell whether points lie on static map structure (within a margin of an occupied cell).

    ``occupied`` is a bool (H, W) grid with row 0 at the bottom (the OccupancyGrid
    convention); cell ``(row, col)`` spans ``origin + (col, row) * resolution`` onwards.
    A point is static when its cell's centre is within ``margin_m`` of an occupied cell's
    centre. Points off the grid or non-finite are not static.
    """

    def __init__(self, occupied: np.ndarray, origin_xy: Sequence[float], resolution: float,
                 margin_m: float = 0.15):
        occupied = np.asarray(occupied, dtype=bool)
        if occupied.ndim != 2:
            raise ValueError(f'occupied grid must be 2-D (H, W), got shape {occupied.shape}')
        if not (math.isfinite(resolution) and resolution > 0.0):
            raise ValueError(f'resolution must be finite and > 0, got {resolution!r}')
        self.origin_xy = (float(origin_xy[0]), float(origin_xy[1]))
        self.resolution = float(resolution)
        if occupied.size == 0 or not occupied.any():
            self.static = np.zeros(occupied.shape, dtype=bool)
        else:
            distance = ndimage.distance_transform_edt(~occupied, sampling=self.resolution)
            self.static = distance <= margin_m

    @classmethod
    def from_occupancy(cls, data, origin_xy: Sequence[float], resolution: float,
                       margin_m: float = 0.15, occupied_threshold: int = 65) -> 'StaticMapMask':
        """Build the mask of an OccupancyGrid's (H, W) data (values >= threshold occupied)."""
        grid = np.asarray(data)
        return cls(grid >= occupied_threshold, origin_xy, resolution, margin_m)

    def __call__(self, points_xy) -> np.ndarray:
        """Tell for each point (M, 2) whether it lies on static structure."""
        p = np.asarray(points_xy, dtype=float).reshape(-1, 2)
        with np.errstate(invalid='ignore'):
            cols = np.floor((p[:, 0] - self.origin_xy[0]) / self.resolution)
            rows = np.floor((p[:, 1] - self.origin_xy[1]) / self.resolution)
        height, width = self.static.shape
        on_grid = (np.isfinite(cols) & np.isfinite(rows) & (cols >= 0) & (cols < width)
                   & (rows >= 0) & (rows < height))
        out = np.zeros(len(p), dtype=bool)
        out[on_grid] = self.static[rows[on_grid].astype(np.int64),
                                   cols[on_grid].astype(np.int64)]
        return out
