"""
Conversions between ROS messages and numpy arrays, shared by every node.

``sensor_msgs_py`` is not on PyPI, so PointCloud2 packing lives here.
Every reader drops non-finite values and reports how many it dropped, except
:func:`pose_array_to_xy`, whose NaN rows mean "absent" (the simulator's people).
"""

from array import array
import math
from typing import Optional, Sequence, Tuple

from geometry_msgs.msg import Pose, PoseArray, PoseStamped, Quaternion
from nav_msgs.msg import OccupancyGrid, Path
import numpy as np
from sensor_msgs.msg import LaserScan, PointCloud2, PointField
from std_msgs.msg import Header

_FLOAT32 = PointField.FLOAT32
_NUMPY_OF_FIELD = {
    PointField.INT8: np.int8, PointField.UINT8: np.uint8,
    PointField.INT16: np.int16, PointField.UINT16: np.uint16,
    PointField.INT32: np.int32, PointField.UINT32: np.uint32,
    PointField.FLOAT32: np.float32, PointField.FLOAT64: np.float64,
}


def yaw_from_quaternion(q: Quaternion) -> float:
    """Return the yaw (rotation about z) of a quaternion; NaN if the quaternion is non-finite."""
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def quaternion_from_yaw(yaw: float) -> Quaternion:
    """Return the quaternion of a pure rotation about z."""
    return Quaternion(x=0.0, y=0.0, z=math.sin(yaw / 2.0), w=math.cos(yaw / 2.0))


def stamp_seconds(header: Header) -> Optional[float]:
    """Return a header's stamp in seconds, None when unset (zero)."""
    stamp = header.stamp
    return stamp.sec + 1e-9 * stamp.nanosec if stamp.sec or stamp.nanosec else None


def pointcloud2_to_xy(msg: PointCloud2, with_z: bool = False) -> Tuple[np.ndarray, int]:
    """
    Read the (M, 2) float64 x, y of a PointCloud2, and count the non-finite points dropped.

    ``with_z`` reads (M, 3) x, y, z instead (z = 0 for a cloud without a z field).
    """
    names = {f.name: f for f in msg.fields}
    cols = 3 if with_z else 2
    if 'x' not in names or 'y' not in names or msg.point_step == 0:
        return np.zeros((0, cols)), 0
    n = msg.width * msg.height
    if n == 0:
        return np.zeros((0, cols)), 0
    fields = [f for f in ('x', 'y', 'z')[:cols] if f in names]
    dtype = np.dtype({
        'names': fields,
        'formats': [_NUMPY_OF_FIELD[names[f].datatype] for f in fields],
        'offsets': [names[f].offset for f in fields],
        'itemsize': msg.point_step,
    }).newbyteorder('>' if msg.is_bigendian else '<')
    raw = bytes(msg.data)
    if msg.height > 1 and msg.row_step != msg.width * msg.point_step:
        rows = [raw[r * msg.row_step: r * msg.row_step + msg.width * msg.point_step]
                for r in range(msg.height)]
        raw = b''.join(rows)
    n = min(n, len(raw) // msg.point_step)
    arr = np.frombuffer(raw, dtype=dtype, count=n)
    points = np.zeros((n, cols))
    for i, f in enumerate(fields):
        points[:, i] = arr[f]
    finite = np.isfinite(points).all(axis=1)
    return points[finite], int(n - finite.sum())


def xy_to_pointcloud2(points: np.ndarray, header: Header, z: float = 0.0) -> PointCloud2:
    """Pack a dense float32 PointCloud2 (fields x, y, z; ``z`` for 2-D points) of (M, 2|3)."""
    pts = np.asarray(points, dtype=np.float32)
    pts = pts.reshape(-1, pts.shape[-1] if pts.ndim == 2 else 2)
    xyz = np.full((pts.shape[0], 3), z, dtype='<f4')
    xyz[:, :min(3, pts.shape[1])] = pts[:, :3]
    msg = PointCloud2(header=header, height=1, width=int(xyz.shape[0]),
                      is_bigendian=False, point_step=12, row_step=12 * int(xyz.shape[0]),
                      is_dense=True)
    msg.fields = [PointField(name=n, offset=4 * i, datatype=_FLOAT32, count=1)
                  for i, n in enumerate('xyz')]
    msg.data = xyz.tobytes()
    return msg


def occupancy_grid(cells: np.ndarray, resolution: float, origin_xy_yaw: Sequence[float],
                   header: Header) -> OccupancyGrid:
    """Build a nav_msgs/OccupancyGrid from (H, W) int8 cells, row 0 at the origin."""
    cells = np.ascontiguousarray(cells, dtype=np.int8)
    msg = OccupancyGrid(header=header)
    msg.info.resolution = float(resolution)
    msg.info.height, msg.info.width = (int(v) for v in cells.shape)
    msg.info.origin.position.x = float(origin_xy_yaw[0])
    msg.info.origin.position.y = float(origin_xy_yaw[1])
    msg.info.origin.orientation = quaternion_from_yaw(float(origin_xy_yaw[2]))
    msg.data = array('b', cells.tobytes())
    return msg


def occupancy_grid_cells(msg: OccupancyGrid) -> Tuple[np.ndarray, Tuple[float, float], float]:
    """
    Read an OccupancyGrid as ``(cells (H, W) int8, origin_xy, resolution)``, row 0 at the origin.

    Raises ValueError when the cell count does not match width x height.
    """
    info = msg.info
    if len(msg.data) != info.width * info.height:
        raise ValueError(f'{len(msg.data)} cells for {info.width}x{info.height}')
    cells = np.asarray(msg.data, dtype=np.int8).reshape(info.height, info.width)
    return cells, (info.origin.position.x, info.origin.position.y), float(info.resolution)


def laserscan_to_xy(msg: LaserScan) -> np.ndarray:
    """Convert the valid returns of a LaserScan to (M, 2) points in the scan's frame."""
    ranges = np.asarray(msg.ranges, dtype=np.float64)
    angles = msg.angle_min + msg.angle_increment * np.arange(ranges.size)
    ok = np.isfinite(ranges) & (ranges >= msg.range_min) & (ranges <= msg.range_max)
    return np.column_stack([ranges[ok] * np.cos(angles[ok]), ranges[ok] * np.sin(angles[ok])])


def path_to_array(msg: Path) -> Tuple[np.ndarray, int]:
    """Read (K, 3) x, y, yaw of a nav_msgs/Path, with the count of non-finite poses dropped."""
    if not msg.poses:
        return np.zeros((0, 3)), 0
    arr = np.array([[p.pose.position.x, p.pose.position.y,
                     yaw_from_quaternion(p.pose.orientation)] for p in msg.poses])
    finite = np.isfinite(arr).all(axis=1)
    return arr[finite], int((~finite).sum())


def array_to_path(points: Sequence, header: Header) -> Path:
    """Build a nav_msgs/Path from (K, 2) or (K, >=3) x, y[, yaw] rows (yaw 0 when absent)."""
    msg = Path(header=header)
    rows = np.asarray(points, dtype=float)
    for row in (rows.reshape(-1, rows.shape[-1]) if rows.size else ()):
        pose = PoseStamped(header=header)
        pose.pose.position.x = float(row[0])
        pose.pose.position.y = float(row[1])
        pose.pose.orientation = quaternion_from_yaw(float(row[2]) if row.size > 2 else 0.0)
        msg.poses.append(pose)
    return msg


def xy_to_pose_array(points: np.ndarray, header: Header) -> PoseArray:
    """Pack (P, 2) positions (NaN rows: absent, kept so that the index names the same one)."""
    msg = PoseArray(header=header)
    for x, y in np.asarray(points, dtype=float).reshape(-1, 2):
        pose = Pose()
        pose.position.x, pose.position.y = float(x), float(y)
        msg.poses.append(pose)
    return msg


def pose_array_to_xy(msg: PoseArray) -> np.ndarray:
    """Return the (P, 2) positions of a PoseArray, NaN rows included (absent)."""
    return np.array([[p.position.x, p.position.y] for p in msg.poses],
                    dtype=float).reshape(-1, 2)
