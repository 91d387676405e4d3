"""
What one obstacle sensor's points become before tracking: robot frame, cropped, thinned.

A sensor (a 3-D lidar, a depth camera, a 2-D scanner) is mounted on the robot at
``(x, y, z, roll, pitch, yaw)`` in the robot's footprint frame, whose z = 0 is the floor
under the robot (REP 105's ``base_footprint``). Its points are moved into that frame,
kept within a height band above the floor (the floor itself and the ceiling leave) and
within the sensor's range limits, projected onto the floor and thinned on a grid of
``voxel_m`` cells, one point (the cell's centroid) per occupied cell. So what the tracks
and the solver see is bounded by the area seen, not by the sensor's point count.
"""

from dataclasses import dataclass
import math
from typing import Tuple

import numpy as np

# Above this many cells the grid thinning sorts the cells instead of counting into a
# dense grid (a very sparse cloud over a very large area).
DENSE_GRID_MAX_CELLS = 4_000_000


@dataclass(frozen=True)
class Mounting:
    """A sensor's pose in the robot's footprint frame: position [m] and roll, pitch, yaw [rad]."""

    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    roll: float = 0.0
    pitch: float = 0.0
    yaw: float = 0.0

    def rotation(self) -> np.ndarray:
        """Return the (3, 3) rotation from the sensor frame to the footprint frame (ZYX)."""
        cr, sr = math.cos(self.roll), math.sin(self.roll)
        cp, sp = math.cos(self.pitch), math.sin(self.pitch)
        cy, sy = math.cos(self.yaw), math.sin(self.yaw)
        return np.array([
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr]])


@dataclass(frozen=True)
class Crop:
    """The part of a sensor's view that holds obstacles: a height band and a range band."""

    min_height_m: float = 0.05      # above the floor: the floor's own returns leave
    max_height_m: float = 2.0       # above the robot's height nothing can be hit
    min_range_m: float = 0.0        # from the sensor: its own mount and the robot's body
    max_range_m: float = 30.0


def to_footprint(points: np.ndarray, mounting: Mounting) -> np.ndarray:
    """Move (M, 2|3) sensor-frame points (z = 0 where absent) into the footprint frame."""
    p = _as_xyz(points)
    rotation = mounting.rotation()
    out = np.empty_like(p)
    # column by column, not a matrix product: BLAS would spread it over threads that
    # compete with the control loop for the cores (19 ms against 4.5 ms at 60 000 points)
    with np.errstate(invalid='ignore'):                # a NaN row stays NaN
        for row, offset in enumerate((mounting.x, mounting.y, mounting.z)):
            r = rotation[row]
            out[:, row] = r[0] * p[:, 0] + r[1] * p[:, 1] + r[2] * p[:, 2] + offset
    return out


def thin(points_xy: np.ndarray, cell_m: float) -> np.ndarray:
    """
    Return one point per occupied ``cell_m`` grid cell of (M, 2) points: the cell's centroid.

    The grid is fixed to the frame (cell edges at multiples of ``cell_m``), so a still
    scene thins to the same points scan after scan. ``cell_m`` <= 0 returns the points as
    they are (float64). Cells come out in row-major order.
    """
    p = np.asarray(points_xy).reshape(-1, 2)
    if cell_m <= 0.0 or len(p) == 0:
        return p.astype(float)
    low = np.floor(p.min(axis=0) / cell_m)
    cells = (p * (1.0 / cell_m) - low).astype(np.int64)   # >= 0: truncation is floor
    width = int(cells[:, 0].max()) + 1
    size = width * (int(cells[:, 1].max()) + 1)
    keys = cells[:, 1] * width + cells[:, 0]
    if size <= DENSE_GRID_MAX_CELLS:
        counts = np.bincount(keys, minlength=size)
        occupied = np.flatnonzero(counts)
        sums_x = np.bincount(keys, weights=p[:, 0], minlength=size)[occupied]
        sums_y = np.bincount(keys, weights=p[:, 1], minlength=size)[occupied]
        counts = counts[occupied]
    else:
        occupied, inverse, counts = np.unique(keys, return_inverse=True, return_counts=True)
        sums_x = np.bincount(inverse, weights=p[:, 0], minlength=len(occupied))
        sums_y = np.bincount(inverse, weights=p[:, 1], minlength=len(occupied))
    return np.column_stack([sums_x / counts, sums_y / counts])


def obstacle_points(points: np.ndarray, mounting: Mounting, band: Crop,
                    cell_m: float) -> Tuple[np.ndarray, int]:
    """
    Return a sensor's obstacle points on the floor plane (K, 2) in the footprint frame.

    Also returns how many points were non-finite (they are dropped). The cloud is moved
    into the footprint frame, cropped to the height band and the range band (the range
    measured from the sensor), projected onto the floor and thinned on the grid.
    """
    p = _as_xyz(points)
    with np.errstate(invalid='ignore', over='ignore'):
        range_sq = np.einsum('ij,ij->i', p, p)        # a rotation keeps the sensor's range
        fp = to_footprint(p, mounting)
        z = fp[:, 2]
        keep = ((z >= band.min_height_m) & (z <= band.max_height_m)     # NaN: never kept
                & (range_sq >= band.min_range_m ** 2) & (range_sq <= band.max_range_m ** 2))
    non_finite = len(p) - int(np.count_nonzero(np.isfinite(range_sq) & np.isfinite(z)))
    return thin(fp[keep, :2], cell_m), non_finite


def _as_xyz(points) -> np.ndarray:
    """Return (M, 3) float32 or float64 points (a cloud's own float type; z = 0 if absent)."""
    p = np.asarray(points)
    if p.dtype not in (np.float32, np.float64):
        p = p.astype(float)
    p = p.reshape(-1, p.shape[-1] if p.ndim == 2 else 2)
    if p.shape[1] < 3:
        p = np.column_stack([p[:, :2], np.zeros(len(p), dtype=p.dtype)])
    return p[:, :3]
