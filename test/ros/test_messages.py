"""Message conversions: round trips and non-finite handling."""

import math

from a_star_mpc_planner.ros.messages import (array_to_path, occupancy_grid, path_to_array,
                                             pointcloud2_to_xy, quaternion_from_yaw,
                                             xy_to_pointcloud2, yaw_from_quaternion)
from nav_msgs.msg import OccupancyGrid
import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from std_msgs.msg import Header

pytestmark = pytest.mark.ros      # rclpy / DDS: deselect with -m 'not ros'


def test_pointcloud_round_trip_drops_non_finite():
    pts = np.array([[1.0, 2.0], [np.nan, 0.0], [-3.5, 0.25]])
    xy, dropped = pointcloud2_to_xy(xy_to_pointcloud2(pts, Header(frame_id='map')))
    assert dropped == 1
    np.testing.assert_allclose(xy, pts[[0, 2]])


def test_empty_cloud_and_path():
    xy, dropped = pointcloud2_to_xy(xy_to_pointcloud2(np.zeros((0, 2)), Header()))
    assert xy.shape == (0, 2) and dropped == 0
    arr, dropped = path_to_array(array_to_path([], Header()))
    assert arr.shape == (0, 3) and dropped == 0


def test_path_round_trip_keeps_yaw():
    rows = np.array([[0.0, 0.0, 0.5], [1.0, 1.0, -2.0]])
    arr, _ = path_to_array(array_to_path(rows, Header()))
    np.testing.assert_allclose(arr, rows, atol=1e-12)


def test_yaw_quaternion_round_trip():
    for yaw in (-3.0, -0.5, 0.0, 1.2, 3.1):
        assert math.isclose(yaw_from_quaternion(quaternion_from_yaw(yaw)), yaw, abs_tol=1e-12)


def test_occupancy_grid_keeps_cells_row_major_geometry_and_header():
    cells = np.array([[0, 100, -1], [50, 0, 0]], dtype=np.int8)     # 2 rows, 3 columns
    msg = occupancy_grid(cells, 0.05, (1.5, -2.0, 0.3), Header(frame_id='map'))
    msg = deserialize_message(serialize_message(msg), OccupancyGrid)    # as DDS carries it
    assert (msg.info.height, msg.info.width) == (2, 3)
    assert msg.header.frame_id == 'map'
    assert math.isclose(msg.info.resolution, 0.05, rel_tol=1e-6)
    assert (msg.info.origin.position.x, msg.info.origin.position.y) == (1.5, -2.0)
    assert math.isclose(yaw_from_quaternion(msg.info.origin.orientation), 0.3)
    np.testing.assert_array_equal(np.asarray(msg.data, dtype=np.int8).reshape(2, 3), cells)


def test_pointcloud_with_z_reads_the_third_column():
    pts = np.array([[1.0, 2.0, 0.01], [3.0, 4.0, 0.5]])
    xyz, dropped = pointcloud2_to_xy(xy_to_pointcloud2(pts, Header()), with_z=True)
    assert dropped == 0
    np.testing.assert_allclose(xyz, pts, atol=1e-6)
    flat = xy_to_pointcloud2(pts[:, :2], Header())
    flat.fields = flat.fields[:2]                   # a cloud without a z field: z = 0
    xyz, _ = pointcloud2_to_xy(flat, with_z=True)
    np.testing.assert_allclose(xyz, [[1.0, 2.0, 0.0], [3.0, 4.0, 0.0]], atol=1e-6)
