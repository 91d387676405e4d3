"""A sensor's points before tracking: the mounting, the height and range bands, the thinning."""

import math

import numpy as np
import pytest

from a_star_mpc_planner.perception.sensor_points import (Crop, Mounting, obstacle_points, thin,
                                                         to_footprint)

HEAD = Mounting(x=0.05, z=1.2)          # a 3-D lidar on a humanoid's head


def corridor_cloud(n=20000, seed=0):
    """Return a head lidar's view of a 2 m corridor: 60 % floor returns, the rest walls."""
    rng = np.random.default_rng(seed)
    n_floor = int(0.6 * n)
    floor = np.column_stack([rng.uniform(0.5, 8.0, n_floor), rng.uniform(-1.0, 1.0, n_floor),
                             np.full(n_floor, -1.2) + rng.normal(0.0, 0.01, n_floor)])
    n_wall = n - n_floor
    walls = np.column_stack([rng.uniform(0.5, 8.0, n_wall),
                             np.where(rng.random(n_wall) < 0.5, -1.0, 1.0),
                             rng.uniform(-1.2, 0.8, n_wall)])
    return np.vstack([floor, walls]).astype(np.float32)


def test_the_floor_leaves_and_the_walls_stay_for_a_head_mounted_lidar():
    points, non_finite = obstacle_points(corridor_cloud(), HEAD, Crop(), 0.05)
    assert non_finite == 0 and len(points) > 100
    assert np.allclose(np.abs(points[:, 1]), 1.0, atol=0.05)     # only the walls, no floor
    # in the lidar's own frame the floor is at z = -1.2: a band there would keep it
    in_sensor_frame, _ = obstacle_points(corridor_cloud(), Mounting(), Crop(-10.0, 10.0), 0.05)
    assert np.mean(np.abs(in_sensor_frame[:, 1]) < 0.9) > 0.5


def test_the_mounting_moves_and_turns_the_points():
    ahead = np.array([[1.0, 0.0, 0.0]])
    pitched = to_footprint(ahead, Mounting(z=1.0, pitch=math.radians(30.0)))   # looks down
    assert np.allclose(pitched, [[math.cos(math.radians(30.0)), 0.0,
                                  1.0 - math.sin(math.radians(30.0))]])
    turned = to_footprint(ahead, Mounting(x=0.2, y=0.1, yaw=math.pi / 2))
    assert np.allclose(turned, [[0.2, 1.1, 0.0]])
    rolled = to_footprint(np.array([[0.0, 1.0, 0.0]]), Mounting(roll=math.pi / 2))
    assert np.allclose(rolled, [[0.0, 0.0, 1.0]])


def test_the_range_band_is_measured_from_the_sensor():
    cloud = np.array([[0.1, 0.0, 0.0], [1.0, 0.0, 0.0], [5.0, 0.0, 0.0]])
    mounting = Mounting(x=2.0, z=0.5)
    points, _ = obstacle_points(cloud, mounting, Crop(0.05, 2.0, 0.3, 4.0), 0.0)
    assert np.allclose(points, [[3.0, 0.0]])


def test_thinning_keeps_one_centroid_per_cell_on_a_grid_fixed_to_the_frame():
    pts = np.array([[0.01, 0.01], [0.03, 0.03], [0.12, 0.0], [0.13, 0.02]])
    assert np.allclose(thin(pts, 0.1), [[0.02, 0.02], [0.125, 0.01]])
    shifted = np.vstack([pts, [[-0.31, 0.04]]])       # another cell further down: same grid
    assert np.allclose(thin(shifted, 0.1), [[-0.31, 0.04], [0.02, 0.02], [0.125, 0.01]])
    assert np.array_equal(thin(pts, 0.0), pts)


@pytest.mark.parametrize('n', [20000, 60000, 300000])
def test_the_thinned_cloud_is_bounded_by_the_area_seen_not_the_point_count(n):
    points, _ = obstacle_points(corridor_cloud(n), HEAD, Crop(), 0.05)
    # two 7.5 m walls on 5 cm cells: at most 2 x 150 cells, whatever the density
    assert len(points) <= 2 * 151


def test_non_finite_points_are_dropped_and_counted():
    cloud = corridor_cloud(1000)
    cloud[:7, 0] = np.nan
    cloud[7:9, 2] = np.inf
    points, non_finite = obstacle_points(cloud, HEAD, Crop(), 0.05)
    assert non_finite == 9 and np.isfinite(points).all()
