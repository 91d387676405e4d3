"""
A generated warehouse map and the in-process figures of issue 23 (imported by bench_planner).

The map is 1006 x 1674 cells at 0.05 m (50 m x 84 m, the size of Nav2's warehouse map):
outer walls, an open dock area (14 m) with pallets at one end, and rows of racks (1.1 m
deep, 10-16 m long, 3 m cross aisles) with 2.6 m aisles between them. Generated in code.

Each figure is measured with the new code and with today's in the same run:

- a live-obstacle update: ``LiveCostmap.set_points`` against ``Costmap.with_points`` (the
  full rebuild that today's replanner does for every check and every plan); the costs
  are asserted identical on every update;
- a full plan across the map: ``plan_path`` with coarse to fine against the full-grid
  search (``coarse_factor=1``, today's search);
- a periodic replan to the same goal with the path still valid: the Replanner's skip
  check (scan in, costmap updated, path checked) against what today's periodic replan
  costs (``with_points`` and a full-grid plan);
- a replan to the same goal with the path blocked: the scan and the replan on the live
  costmap with the goal's cost-to-go as the heuristic (computed once per goal, on a
  thread of its own, after the first plan), against ``with_points`` and a full-grid plan.
"""

import time

import numpy as np

from a_star_mpc_planner.planning.a_star import path_is_collision_free, plan_path, PlannerConfig
from a_star_mpc_planner.planning.a_star_node_config import AStarNodeConfig
from a_star_mpc_planner.planning.costmap import Costmap, CostmapConfig, LiveCostmap
from a_star_mpc_planner.planning.replanner import Replanner

RES = 0.05
ROWS, COLS = 1006, 1674
# Start and goal pairs across the map (m): corner to corner, and dock to the far aisles.
CROSSINGS = [((2.0, 2.0), (82.0, 48.0)), ((2.0, 46.0), (82.0, 3.0)),
             ((5.0, 25.0), (80.0, 46.5))]
TODAY = PlannerConfig(coarse_factor=1)


def warehouse_map(seed: int = 0) -> np.ndarray:
    """int8 (ROWS, COLS) occupancy, row 0 at the bottom: racks, aisles, a dock, pallets."""
    rng = np.random.default_rng(seed)

    def cells(metres):
        return int(round(metres / RES))
    data = np.zeros((ROWS, COLS), np.int8)
    wall = cells(0.2)
    data[:wall, :] = data[-wall:, :] = 100
    data[:, :wall] = data[:, -wall:] = 100
    dock, rack, aisle = cells(14.0), cells(1.1), cells(2.6)
    row = cells(2.0)
    while row + rack < ROWS - cells(2.0):
        col = dock
        while col < COLS - cells(3.0):
            end = min(col + cells(rng.uniform(10.0, 16.0)), COLS - cells(3.0))
            data[row:row + rack, col:end] = 100
            col = end + cells(3.0)                  # cross aisle
        row += rack + aisle
    for _ in range(40):                             # pallets in the dock
        r, c = rng.integers(cells(4.0), ROWS - cells(4.0)), rng.integers(cells(4.0), dock)
        data[r:r + cells(1.2), c:c + cells(1.0)] = 100
    return data


def warehouse_costmap(seed: int = 0) -> Costmap:
    """Return the warehouse map's costmap (default CostmapConfig)."""
    return Costmap.from_occupancy(warehouse_map(seed), RES, (0.0, 0.0), CostmapConfig())


def crossings(costmap: Costmap):
    """CROSSINGS, each point moved to the nearest cell at least 0.6 m from an obstacle."""
    clear = np.argwhere(costmap.distance >= 0.6)
    centres = costmap.cell_to_world(clear[:, 0], clear[:, 1])

    def snap(xy):
        return centres[np.argmin(np.hypot(*(centres - xy).T))]
    return [(snap(start), snap(goal)) for start, goal in CROSSINGS]


def _clusters(rng, costmap: Costmap, count: int, avoid=()) -> np.ndarray:
    """
    ``count`` points in person-sized clusters (10 points in 0.4 m) at random free spots.

    No cluster comes within 3 m of a point of ``avoid``.
    """
    free = np.argwhere(~costmap.lethal)
    points = []
    while len(points) < count:
        centre = costmap.cell_to_world(*free[rng.integers(len(free))])[0]
        if any(np.hypot(*(centre - np.asarray(xy))) < 3.0 for xy in avoid):
            continue
        n = min(10, count - len(points))
        points.extend(centre + rng.uniform(-0.2, 0.2, (n, 2)))
    return np.array(points)


def _timed(fn, *args):
    t0 = time.perf_counter()
    out = fn(*args)
    return (time.perf_counter() - t0) * 1e3, out


def live_updates(costmap: Costmap, counts=(1, 10, 100), updates: int = 30, seed: int = 0):
    """Time live updates, {count: (new ms list, today ms list)}; each moves every point."""
    rng = np.random.default_rng(seed)
    out = {}
    for count in counts:
        live, new, today = LiveCostmap(costmap), [], []
        for _ in range(updates):
            points = _clusters(rng, costmap, count)
            new.append(_timed(live.set_points, points)[0])
            ms, full = _timed(costmap.with_points, points)
            today.append(ms)
            assert np.array_equal(live.cost, full.cost) and np.array_equal(live.lethal,
                                                                           full.lethal)
        out[count] = (new, today)
    return out


def full_plans(costmap: Costmap, repeats: int = 3):
    """Time plans across the map: (new ms, today ms, new lengths, today lengths) lists."""
    new, today, new_len, today_len = [], [], [], []
    for start, goal in crossings(costmap):
        for _ in range(repeats):
            fresh = Costmap(costmap.map_obstacle, costmap.unknown, RES, (0.0, 0.0),
                            costmap.config)             # no cached coarse layers
            ms, result = _timed(plan_path, fresh, start, goal)
            assert result.success, result.reason
            new.append(ms)
            new_len.append(result.length_m)
            ms, result = _timed(plan_path, costmap, start, goal, TODAY)
            today.append(ms)
            today_len.append(result.length_m)
    return new, today, new_len, today_len


def same_goal_replans(costmap: Costmap, repeats: int = 10, seed: int = 1):
    """Time replans to the same goal: {'valid': (new, today), 'blocked': ...} ms lists."""
    rng = np.random.default_rng(seed)
    start, goal = crossings(costmap)[0]
    replanner = Replanner(AStarNodeConfig(replan_rate_hz=1.0, obstacle_timeout=60.0))
    replanner.on_map(costmap)
    replanner.on_pose(start)
    replanner.on_goal(goal)
    assert replanner.update(0.0).state == 'PLANNED'
    deadline = time.monotonic() + 120.0          # the goal's cost-to-go, off this thread
    while not replanner.cost_to_go_ready and time.monotonic() < deadline:
        time.sleep(0.01)
    valid, blocked = ([], []), ([], [])
    scan = np.zeros((0, 2))          # the scene so far: each scan adds a cluster, frees none
    for k in range(repeats):
        now = 1.0 + 2.0 * k
        path = replanner.path
        pose = path[50]                                  # 5 m on along the current path
        replanner.on_pose(pose)
        away = _clusters(rng, costmap, 10, (pose, goal))
        while not path_is_collision_free(costmap.with_points(np.vstack([scan, away])), path):
            away = _clusters(rng, costmap, 10, (pose, goal))
        scan = np.vstack([scan, away])
        t0 = time.perf_counter()
        replanner.on_obstacles(now - 0.5, scan)         # a scan that leaves the path free
        skipped = replanner.update(now) is None
        valid[0].append((time.perf_counter() - t0) * 1e3)
        assert skipped
        ms, full = _timed(costmap.with_points, scan)
        valid[1].append(ms + _timed(plan_path, full, pose, goal, TODAY)[0])
        ahead = path[90]
        scan = np.vstack([scan, ahead + rng.uniform(-0.15, 0.15, (10, 2))])
        t0 = time.perf_counter()
        assert replanner.on_obstacles(now + 0.5, scan)  # a person steps onto the path
        outcome = replanner.update(now + 0.5)
        blocked[0].append((time.perf_counter() - t0) * 1e3)
        assert outcome.state == 'PLANNED', outcome.reason
        ms, full = _timed(costmap.with_points, scan)
        blocked[1].append(ms + _timed(plan_path, full, pose, goal, TODAY)[0])
    return {'valid': valid, 'blocked': blocked}
