"""LiveCostmap: in-place, windowed live-point updates equal to the full rebuild."""

from a_star_mpc_planner.planning.costmap import Costmap, CostmapConfig, LiveCostmap
from hypothesis import given, settings, strategies as st
import numpy as np

RES = 0.05


def _map(seed: int, shape=(90, 130)) -> np.ndarray:
    rng = np.random.default_rng(seed)
    data = np.zeros(shape, dtype=np.int8)
    for _ in range(6):
        r, c = rng.integers(0, shape[0]), rng.integers(0, shape[1])
        data[r:r + rng.integers(1, 12), c:c + rng.integers(1, 12)] = 100
    data[rng.random(shape) < 0.01] = -1
    return data


def _assert_same(live: LiveCostmap, full: Costmap):
    np.testing.assert_array_equal(live.obstacle, full.obstacle)
    np.testing.assert_array_equal(live.lethal, full.lethal)
    np.testing.assert_array_equal(live.cost, full.cost)           # bit for bit
    np.testing.assert_array_equal(live.to_occupancy(), full.to_occupancy())
    near = (full.distance <= live.exact_distance_m) | (live.distance <= live.exact_distance_m)
    np.testing.assert_array_equal(live.distance[near], full.distance[near])
    assert (live.distance[~near] > live.exact_distance_m).all()


_points = st.lists(st.tuples(st.floats(-0.3, 130 * RES + 0.3), st.floats(-0.3, 90 * RES + 0.3)),
                   max_size=25)


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 1000), updates=st.lists(_points, min_size=1, max_size=6),
       robot_radius=st.sampled_from([0.0, 0.2, 0.35]),
       inflation_radius=st.sampled_from([0.0, 0.02, 0.5, 1.3]),
       unknown_is_obstacle=st.booleans(), clearance=st.sampled_from([0.0, 0.35, 2.0]))
def test_random_updates_give_the_full_rebuilds_costs(seed, updates, robot_radius,
                                                     inflation_radius, unknown_is_obstacle,
                                                     clearance):
    config = CostmapConfig(robot_radius=robot_radius, inflation_radius=inflation_radius,
                           unknown_is_obstacle=unknown_is_obstacle)
    base = Costmap.from_occupancy(_map(seed), RES, (0.0, 0.0), config)
    live = LiveCostmap(base, exact_distance_m=clearance)
    for points in updates:
        live.set_points(np.array(points, dtype=float).reshape(-1, 2))
        _assert_same(live, base.with_points(np.array(points, dtype=float).reshape(-1, 2)))
    live.set_points(np.zeros((0, 2)))                     # all gone: back to the map
    _assert_same(live, base)


def test_an_update_recomputes_only_windows_near_the_change_and_counts_versions():
    base = Costmap.from_occupancy(np.zeros((400, 600), np.int8), RES, (0.0, 0.0))
    live = LiveCostmap(base)
    person = np.array([[10.02 + dx, 10.02 + dy] for dx in (0, 0.1) for dy in (0, 0.1)])
    assert live.set_points(person) == 4 and live.windows == 1
    assert (live.version, live.freed_version) == (1, 0)
    changed = np.argwhere(live.cost != base.cost)
    reach = live.exact_distance_m / RES + 2
    assert np.abs(changed - [200, 200]).max() <= reach          # around the person only
    assert live.set_points(person + 1e-3) == 0 and live.version == 1   # same cells: no work
    assert live.set_points(person + [5.0, 0.0]) == 8 and live.windows == 2
    assert live.freed_version == live.version == 2
    assert base.lethal.sum() == 0                               # the base is not touched
    assert live.with_points(np.zeros((0, 2))).lethal.sum() == 0   # a full rebuild, map only


def test_points_on_map_obstacles_and_off_the_map_change_nothing():
    data = np.zeros((40, 40), np.int8)
    data[10:20, 10:20] = 100
    live = LiveCostmap(Costmap.from_occupancy(data, RES, (0.0, 0.0)))
    assert live.set_points([[0.75, 0.75], [-1.0, 0.5], [np.nan, 0.3], [9.0, 9.0]]) == 0
    assert live.version == 0 and live.live_cells == 1
