"""Costmap layers: lethal core, soft band, unknown cells, live points, published grid."""

import math

from a_star_mpc_planner.planning.costmap import Costmap, CostmapConfig
import numpy as np
import pytest

RES = 0.05


def _single_obstacle_map(config=CostmapConfig(), size=81):
    data = np.zeros((size, size), dtype=np.int8)
    data[size // 2, size // 2] = 100
    return Costmap.from_occupancy(data, RES, (-size * RES / 2, -size * RES / 2), config)


def test_cell_world_round_trip_and_row_zero_at_the_bottom():
    costmap = Costmap.from_occupancy(np.zeros((10, 20), np.int8), RES, (1.0, -2.0))
    xy = costmap.cell_to_world([0, 9], [0, 19])
    np.testing.assert_allclose(xy, [[1.025, -1.975], [1.975, -1.525]])
    rows, cols, on_map = costmap.world_to_cell(xy)
    assert rows.tolist() == [0, 9] and cols.tolist() == [0, 19] and on_map.all()
    _, _, on_map = costmap.world_to_cell([[0.99, -1.9], [1.5, -1.49], [np.nan, 0.0]])
    assert not on_map.any()


def test_lethal_core_is_robot_radius_from_any_point_of_a_free_cell():
    config = CostmapConfig(robot_radius=0.3, inflation_radius=0.4)
    costmap = _single_obstacle_map(config)
    obstacle_xy = np.zeros((1, 2)) + costmap.cell_to_world(40, 40)
    rows, cols = np.nonzero(~costmap.lethal)
    # The corners of every free cell clear robot_radius, so the whole cell does.
    for du, dv in ((-0.5, -0.5), (-0.5, 0.5), (0.5, -0.5), (0.5, 0.5)):
        corners = costmap.cell_to_world(rows + dv, cols + du)
        assert np.hypot(*(corners - obstacle_xy).T).min() >= 0.3 - 1e-9
    # ... and the lethal core is no fatter than it needs to be.
    lethal_rows, lethal_cols = np.nonzero(costmap.lethal)
    centres = costmap.cell_to_world(lethal_rows, lethal_cols)
    assert np.hypot(*(centres - obstacle_xy).T).max() <= 0.3 + RES * math.sqrt(0.5) + 1e-9


def test_soft_band_falls_with_distance_and_ends_at_its_edge():
    config = CostmapConfig(robot_radius=0.2, inflation_radius=0.5, obstacle_cost_weight=4.0)
    costmap = _single_obstacle_map(config)
    row = costmap.cost[40, 41:]          # cells east of the obstacle
    distance = costmap.distance[40, 41:]
    free = ~costmap.lethal[40, 41:]
    assert np.all(np.diff(row[free]) <= 0.0)
    assert row[free][0] > 3.0            # just outside the core: near the full weight
    assert np.all(row[distance >= 0.7] == 0.0)
    assert np.all(row[(distance > 0.25) & (distance < 0.65)] > 0.0)
    assert costmap.cost.max() <= 4.0


def test_unknown_cells_follow_the_parameter():
    data = np.zeros((20, 20), dtype=np.int8)
    data[:, 10:] = -1
    as_obstacle = Costmap.from_occupancy(data, RES, (0, 0), CostmapConfig(
        unknown_is_obstacle=True))
    assert as_obstacle.lethal[:, 10:].all() and as_obstacle.lethal[:, 8].all()
    traversable = Costmap.from_occupancy(data, RES, (0, 0), CostmapConfig(
        unknown_is_obstacle=False, unknown_cost=2.5))
    assert not traversable.lethal.any()
    assert np.all(traversable.cost[:, 10:] == 2.5) and np.all(traversable.cost[:, :10] == 0)
    assert np.all(traversable.to_occupancy()[:, 10:] == -1)


def test_occupied_threshold_decides_obstacles():
    data = np.full((30, 30), 50, dtype=np.int8)
    assert not Costmap.from_occupancy(data, RES, (0, 0), CostmapConfig(
        occupied_threshold=65)).lethal.any()
    assert Costmap.from_occupancy(data, RES, (0, 0), CostmapConfig(
        occupied_threshold=50)).lethal.all()


def test_with_points_marks_live_obstacles_and_replaces_earlier_ones():
    base = Costmap.from_occupancy(np.zeros((40, 40), np.int8), RES, (0.0, 0.0))
    live = base.with_points([[1.0, 1.0], [50.0, 50.0], [np.nan, 1.0]])
    assert not base.lethal.any()                      # the original is unchanged
    assert live.obstacle.sum() == 1 and live.obstacle[20, 20]
    assert not live.is_free_xy([[1.0, 1.0 + CostmapConfig().robot_radius]])[0]
    assert live.is_free_xy([[1.0, 1.0 + 0.4]])[0]
    moved = live.with_points([[0.33, 0.33]])
    assert moved.obstacle.sum() == 1 and moved.obstacle[6, 6]


def test_min_clearance_is_exact_distance_to_obstacle_cell_centres():
    data = np.zeros((40, 40), dtype=np.int8)
    data[10:30, 10:30] = 100
    costmap = Costmap.from_occupancy(data, RES, (0.0, 0.0))
    edge_centre_x = 0.5 + RES / 2.0       # centre of the leftmost obstacle column
    assert costmap.min_clearance([[edge_centre_x - 0.3, 1.025]]) == pytest.approx(0.3)
    assert costmap.min_clearance([[1.0, 1.0]]) == pytest.approx(0.0, abs=RES)
    free = Costmap.from_occupancy(np.zeros((5, 5), np.int8), RES, (0, 0))
    assert free.min_clearance([[0.1, 0.1]]) == math.inf


def test_published_grid_grades_the_band_and_marks_lethal():
    grid = _single_obstacle_map(CostmapConfig(robot_radius=0.2, inflation_radius=0.5))
    occupancy = grid.to_occupancy()
    assert occupancy.dtype == np.int8 and occupancy.shape == grid.shape
    assert np.all(occupancy[grid.lethal] == 100)
    band = occupancy[~grid.lethal]
    assert band.min() == 0 and 0 < band.max() < 100
    assert np.all(np.diff(occupancy[40, 41:][~grid.lethal[40, 41:]].astype(int)) <= 0)


def test_bad_input_raises_a_clear_error_and_empty_map_is_allowed():
    with pytest.raises(ValueError, match='2-D'):
        Costmap.from_occupancy(np.zeros(10, np.int8), RES, (0, 0))
    with pytest.raises(ValueError, match='resolution'):
        Costmap.from_occupancy(np.zeros((3, 3), np.int8), float('nan'), (0, 0))
    with pytest.raises(ValueError, match='resolution'):
        Costmap.from_occupancy(np.zeros((3, 3), np.int8), 0.0, (0, 0))
    with pytest.raises(ValueError, match='origin'):
        Costmap.from_occupancy(np.zeros((3, 3), np.int8), RES, (float('inf'), 0))
    empty = Costmap.from_occupancy(np.zeros((0, 0), np.int8), RES, (0, 0))
    assert empty.is_empty and not empty.is_free_xy([[0.0, 0.0]]).any()
    assert empty.to_occupancy().shape == (0, 0)
