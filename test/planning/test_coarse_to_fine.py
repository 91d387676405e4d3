"""Coarse-to-fine search of long plans: as safe and as complete as the full-grid search."""

from a_star_mpc_planner.planning.a_star import path_is_collision_free, plan_path, PlannerConfig
from a_star_mpc_planner.planning.costmap import Costmap
import numpy as np

RES = 0.05
FULL = PlannerConfig(coarse_factor=1)


def _racks(gap_cells: int = 0) -> Costmap:
    """40 m x 8 m: walls, rack rows with cross aisles; gap_cells > 0 adds a wall with a slit."""
    data = np.zeros((160, 800), np.int8)
    data[[0, -1], :] = 100
    data[:, [0, -1]] = 100
    for row in (40, 100):
        for col in range(60, 740, 140):
            data[row:row + 20, col:col + 100] = 100
    if gap_cells:
        data[:, 400:404] = 100
        data[80:80 + gap_cells, 400:404] = 0
    return Costmap.from_occupancy(data, RES, (0.0, 0.0))


def test_a_long_plan_goes_coarse_to_fine_and_stays_close_to_the_full_search():
    costmap = _racks()
    start, goal = (1.0, 1.0), (39.0, 7.0)
    full, fast = plan_path(costmap, start, goal, FULL), plan_path(costmap, start, goal)
    assert full.success and fast.success
    assert path_is_collision_free(costmap, fast.path)
    assert fast.expanded_cells < 0.6 * full.expanded_cells
    assert fast.length_m <= 1.05 * full.length_m
    np.testing.assert_allclose(fast.path[[0, -1]], [start, goal])
    short = plan_path(costmap, (1.0, 1.0), (10.0, 1.0))           # below coarse_min_distance
    assert short.expanded_cells == plan_path(costmap, (1.0, 1.0), (10.0, 1.0),
                                             FULL).expanded_cells


def test_a_slit_the_coarse_grid_cannot_see_falls_back_to_the_full_grid():
    costmap = _racks(gap_cells=11)          # 0.55 m: 3 rows of free cells, no free 4x4 block
    coarse_lethal, _ = costmap.coarse_layers(4)
    assert coarse_lethal[:, 100].all()      # the coarse grid sees a closed wall
    start, goal = (2.0, 4.0), (38.0, 4.0)
    fast = plan_path(costmap, start, goal)
    assert fast.success and path_is_collision_free(costmap, fast.path)
    assert fast.length_m <= 1.05 * plan_path(costmap, start, goal, FULL).length_m
    closed = _racks(gap_cells=6)            # 0.3 m: no free cell at all
    result = plan_path(closed, start, goal)
    assert not result.success and 'not reachable' in result.reason
