"""A* planner: geometry of the path, its safety margin, and every hard case."""

import math

from a_star_mpc_planner.planning.a_star import (path_is_collision_free, plan_path, PlannerConfig,
                                                points_near_path)
from a_star_mpc_planner.planning.costmap import Costmap, CostmapConfig
from hypothesis import given, HealthCheck, settings, strategies as st
import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree

RES = 0.05
CONFIG = PlannerConfig()


def _costmap(data, config=CostmapConfig()):
    return Costmap.from_occupancy(np.asarray(data, np.int8), RES, (0.0, 0.0), config)


def _dense(path, step=RES / 8):
    """Points along the polyline at most ``step`` apart, vertices included."""
    out = [path[:1]]
    for a, b in zip(path[:-1], path[1:]):
        n = max(1, int(math.ceil(np.hypot(*(b - a)) / step)))
        out.append(a + (b - a) * np.linspace(0, 1, n + 1)[1:, None])
    return np.vstack(out)


def _clearance(costmap, path):
    """Smallest distance from any point of the polyline to an obstacle cell centre."""
    rows, cols = np.nonzero(costmap.obstacle)
    if rows.size == 0:
        return math.inf
    return float(cKDTree(costmap.cell_to_world(rows, cols)).query(_dense(path))[0].min())


def _assert_good_path(costmap, result, start, goal):
    assert result.success, result.reason
    assert result.reason == ''
    path = result.path
    assert path.ndim == 2 and path.shape[1] == 2 and path.shape[0] >= 2
    np.testing.assert_allclose(path[0], start, atol=1e-9)
    np.testing.assert_allclose(path[-1], goal, atol=1e-9)
    steps = np.hypot(*np.diff(path, axis=0).T)
    assert steps.max() <= CONFIG.path_spacing + 1e-9
    assert math.isclose(result.length_m, steps.sum())
    assert path_is_collision_free(costmap, path)
    assert _clearance(costmap, path) >= costmap.config.robot_radius - 1e-9


def test_free_map_gives_a_straight_evenly_spaced_path():
    costmap = _costmap(np.zeros((100, 200)))
    start, goal = np.array([0.6, 0.7]), np.array([9.3, 4.1])
    result = plan_path(costmap, start, goal, CONFIG)
    _assert_good_path(costmap, result, start, goal)
    direction = (goal - start) / np.hypot(*(goal - start))
    offsets = (result.path - start) @ np.array([-direction[1], direction[0]])
    assert np.abs(offsets).max() < 1e-6                     # on the straight line
    assert math.isclose(result.length_m, np.hypot(*(goal - start)), rel_tol=1e-9)
    steps = np.hypot(*np.diff(result.path, axis=0).T)
    assert steps.max() - steps.min() < 1e-9                 # one fixed spacing


def test_wall_with_a_gap_is_threaded():
    data = np.zeros((120, 120))
    data[:, 58:62] = 100
    data[80:100, 58:62] = 0                   # 1 m gap at y in [4, 5]
    costmap = _costmap(data)
    start, goal = np.array([1.0, 1.0]), np.array([5.0, 1.0])
    result = plan_path(costmap, start, goal, CONFIG)
    _assert_good_path(costmap, result, start, goal)
    at_wall = result.path[np.abs(result.path[:, 0] - 3.0) < 0.1]
    assert at_wall.size and np.all((at_wall[:, 1] > 4.0) & (at_wall[:, 1] < 5.0))


def test_full_wall_fails_with_a_reason():
    data = np.zeros((60, 60))
    data[:, 30] = 100
    result = plan_path(_costmap(data), (0.5, 0.5), (2.5, 0.5), CONFIG)
    assert not result.success
    assert 'no path' in result.reason
    assert result.path.shape == (0, 2)


def test_never_cuts_a_diagonal_past_a_blocked_corner():
    # With robot_radius 0 the lethal cells are the obstacle cells. A diagonal line of
    # cells touching only at their corners is a wall: no step may squeeze between two.
    exact = CostmapConfig(robot_radius=0.0, inflation_radius=0.0)
    data = np.zeros((40, 40))
    data[np.arange(40), np.arange(40)[::-1]] = 100
    costmap = _costmap(data, exact)
    assert costmap.lethal.sum() == 40
    result = plan_path(costmap, (0.3, 0.3), (1.7, 1.7), CONFIG)
    assert not result.success and 'no path' in result.reason
    # One cell of the diagonal removed and its 4-neighbours cleared: a real gap, used.
    data[20, 19] = 0
    result = plan_path(_costmap(data, exact), (0.3, 0.3), (1.7, 1.7), CONFIG)
    assert result.success, result.reason
    assert path_is_collision_free(_costmap(data, exact), result.path)


def test_soft_band_keeps_a_margin_where_there_is_room():
    data = np.zeros((80, 160))
    data[36:44, 70:90] = 100                  # a block just below the straight line
    start, goal = np.array([1.0, 2.5]), np.array([7.0, 2.5])
    hugging = _costmap(data, CostmapConfig(obstacle_cost_weight=0.0))
    keeping = _costmap(data, CostmapConfig(obstacle_cost_weight=5.0, inflation_radius=0.6))
    tight = plan_path(hugging, start, goal, CONFIG)
    wide = plan_path(keeping, start, goal, CONFIG)
    _assert_good_path(hugging, tight, start, goal)
    _assert_good_path(keeping, wide, start, goal)
    assert _clearance(keeping, wide.path) > _clearance(hugging, tight.path) + 0.15


def test_start_inside_an_obstacle_plans_out_from_the_nearest_free_cell():
    data = np.zeros((80, 80))
    data[30:50, 30:50] = 100
    costmap = _costmap(data)
    result = plan_path(costmap, (1.55, 2.0), (3.5, 3.5), CONFIG)   # just inside the block
    assert result.success, result.reason
    assert 0.0 < result.start_moved_m <= CONFIG.start_escape_radius
    assert path_is_collision_free(costmap, result.path)
    assert result.path[0, 0] < 1.5                                 # left of the block
    deep = plan_path(costmap, (2.0, 2.0), (3.5, 3.5), PlannerConfig(start_escape_radius=0.3))
    assert not deep.success and 'start is inside an obstacle' in deep.reason


def test_goal_inside_an_obstacle_uses_a_free_cell_within_tolerance_or_fails():
    data = np.zeros((80, 80))
    data[30:50, 30:50] = 100
    costmap = _costmap(data)
    near_edge = np.array([1.55, 2.0])
    result = plan_path(costmap, (0.5, 0.5), near_edge, PlannerConfig(goal_tolerance=0.5))
    assert result.success, result.reason
    assert 0.0 < result.goal_moved_m <= 0.5
    assert np.hypot(*(result.path[-1] - near_edge)) == result.goal_moved_m
    assert path_is_collision_free(costmap, result.path)
    deep = plan_path(costmap, (0.5, 0.5), (2.0, 2.0), PlannerConfig(goal_tolerance=0.3))
    assert not deep.success and 'goal is inside an obstacle' in deep.reason


def test_a_free_goal_too_close_to_an_obstacle_moves_to_goal_clearance():
    """The path must end where the controller's barrier lets the robot arrive."""
    data = np.zeros((80, 80))
    data[30:50, 30:50] = 100                       # a box, its left face at x = 1.5 m
    costmap = _costmap(data)
    tight = np.array([1.22, 2.0])                  # free (not lethal), 0.3 m from the box
    config = PlannerConfig(goal_clearance=0.4)
    result = plan_path(costmap, (0.5, 2.0), tight, config)
    assert result.success, result.reason
    assert 0.0 < result.goal_moved_m <= config.goal_tolerance
    assert costmap.min_clearance(result.path[-1:]) >= 0.4 - 1e-9
    assert plan_path(costmap, (0.5, 2.0), tight, PlannerConfig(goal_clearance=0.0)) \
        .goal_moved_m == 0.0                       # 0: only lethal goals move
    # nothing that clear within goal_tolerance: a free goal stays as it is
    stays = plan_path(costmap, (0.5, 2.0), tight, PlannerConfig(goal_clearance=1.5))
    assert stays.success and stays.goal_moved_m == 0.0


def test_off_map_empty_map_and_non_finite_inputs_fail_with_reasons():
    costmap = _costmap(np.zeros((20, 20)))
    for start, goal, words in [((0.5, 0.5), (5.0, 0.5), 'goal'),
                               ((-1.0, 0.5), (0.5, 0.5), 'start'),
                               ((0.5, 0.5), (np.nan, 0.5), 'not finite')]:
        result = plan_path(costmap, start, goal, CONFIG)
        assert not result.success and words in result.reason
        assert result.path.shape == (0, 2)
    assert 'off the map' in plan_path(costmap, (0.5, 0.5), (5.0, 0.5)).reason
    assert 'number pair' in plan_path(costmap, (0.5,), (0.6, 0.6)).reason
    assert 'number pair' in plan_path(costmap, 'here', (0.6, 0.6)).reason
    empty = plan_path(_costmap(np.zeros((0, 0))), (0.0, 0.0), (1.0, 1.0), CONFIG)
    assert not empty.success and 'empty map' in empty.reason
    everything = _costmap(np.full((20, 20), 100))
    assert not plan_path(everything, (0.5, 0.5), (0.6, 0.6), CONFIG).success


def test_start_equal_to_goal_gives_a_one_point_path():
    costmap = _costmap(np.zeros((20, 20)))
    result = plan_path(costmap, (0.5, 0.5), (0.5, 0.5), CONFIG)
    assert result.success and result.path.shape == (1, 2) and result.length_m == 0.0


def test_points_near_path_detects_an_obstacle_on_the_path_only():
    costmap = _costmap(np.zeros((60, 60)))
    path = plan_path(costmap, (0.5, 1.5), (2.5, 1.5), CONFIG).path
    assert points_near_path(costmap, path, [[1.5, 1.5 + 0.2]])
    assert not points_near_path(costmap, path, [[1.5, 2.5], [np.nan, 1.5]])
    blocked = costmap.with_points([[1.5, 1.5]])
    assert not path_is_collision_free(blocked, path)


_rectangles = st.lists(st.tuples(st.integers(0, 59), st.integers(0, 59),
                                 st.integers(1, 15), st.integers(1, 15)), max_size=10)
_cells = st.tuples(st.integers(0, 59), st.integers(0, 59))


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(rectangles=_rectangles, points=st.lists(_cells, max_size=40), start=_cells,
       goal=_cells, robot_radius=st.floats(0.0, 0.3), weight=st.floats(0.0, 10.0))
def test_random_maps_give_collision_free_paths_exactly_when_reachable(
        rectangles, points, start, goal, robot_radius, weight):
    data = np.zeros((60, 60))
    for row, col, height, width in rectangles:
        data[row:row + height, col:col + width] = 100
    config = CostmapConfig(robot_radius=robot_radius, obstacle_cost_weight=weight)
    costmap = _costmap(data, config).with_points(
        (np.array(points, float).reshape(-1, 2)[:, ::-1] + 0.5) * RES)
    start_xy, goal_xy = costmap.cell_to_world(*start)[0], costmap.cell_to_world(*goal)[0]
    result = plan_path(costmap, start_xy, goal_xy, PlannerConfig(goal_tolerance=0.0,
                                                                 start_escape_radius=0.0))
    free = ~costmap.lethal
    # Diagonal steps need both side cells free, so reachability is 4-connectivity.
    labels, _ = ndimage.label(free)
    reachable = free[start] and free[goal] and labels[start] == labels[goal]
    assert result.success == reachable, result.reason
    if result.success and start != goal:
        _assert_good_path(costmap, result, start_xy, goal_xy)
    elif result.success:
        assert result.path.shape == (1, 2)
    if result.success:
        assert _clearance(costmap, result.path) >= robot_radius - 1e-9
    else:
        assert result.reason and result.path.shape == (0, 2)
