"""The goal's cost-to-go as the heuristic of replans: as cheap a path, fewer expansions."""

import time

from a_star_mpc_planner.planning.a_star import _astar_grid, _astar_search
from a_star_mpc_planner.planning.cost_to_go import cost_to_go, CostToGoCache
from a_star_mpc_planner.planning.costmap import Costmap
from hypothesis import given, settings, strategies as st
import numpy as np

RES = 0.05
SQRT2 = np.sqrt(2.0)


def _grid_cost(cost, cells):
    steps = np.abs(np.diff(cells, axis=0)).sum(axis=1)
    entered = 1.0 + cost[cells[1:, 0], cells[1:, 1]]
    return float(np.sum(np.where(steps == 2, SQRT2, 1.0) * entered))


def _map(seed):
    rng = np.random.default_rng(seed)
    data = np.zeros((70, 110), np.int8)
    for _ in range(12):
        r, c = rng.integers(0, 70), rng.integers(0, 110)
        data[r:r + rng.integers(2, 25), c:c + rng.integers(2, 25)] = 100
    data[:6, :6] = data[-6:, -6:] = 0
    return Costmap.from_occupancy(data, RES, (0.0, 0.0))


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), points=st.lists(
    st.tuples(st.floats(0.0, 110 * RES), st.floats(0.0, 70 * RES)), max_size=30))
def test_a_search_with_the_maps_cost_to_go_is_as_cheap_on_the_live_costmap(seed, points):
    base = _map(seed)
    live = base.with_points(np.array(points, float).reshape(-1, 2))
    start, goal = (2, 2), (67, 107)
    table = cost_to_go(base, goal)
    plain, plain_expanded = _astar_grid(live.lethal, live.cost, *start, *goal)
    cached, cached_expanded = _astar_search(live.lethal, live.cost, *start, *goal,
                                            table.values)
    assert (plain.shape[0] == 0) == (cached.shape[0] == 0)      # reachable the same
    if plain.shape[0]:
        np.testing.assert_allclose(_grid_cost(live.cost, cached),
                                   _grid_cost(live.cost, plain), rtol=1e-9)
        assert not live.lethal[cached[1:, 0], cached[1:, 1]].any()
        if not points and not base.lethal[start]:     # the map itself: the table is exact
            np.testing.assert_allclose(table.values[start[0] * 110 + start[1]],
                                       _grid_cost(base.cost, plain), rtol=1e-9)
        assert cached_expanded <= plain_expanded


def test_the_cache_keeps_one_map_and_goal_and_restarts_on_a_new_one():
    base, other = _map(1), _map(2)
    cache = CostToGoCache(background=False)
    first = cache.get(base, (60, 100))
    assert first is not None and first.goal_cell == (60, 100)
    assert cache.get(base, (60, 100)) is first
    assert cache.get(other, (60, 100)) is not first            # another map object
    assert cache.get(other, (61, 100)).goal_cell == (61, 100)
    background = CostToGoCache()
    assert background.get(base, (60, 100)) is None              # started, not waited for
    deadline = time.monotonic() + 120.0                         # a bound for a hung thread
    while background.get(base, (60, 100)) is None and time.monotonic() < deadline:
        time.sleep(0.01)
    np.testing.assert_array_equal(background.get(base, (60, 100)).values, first.values)
