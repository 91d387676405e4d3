"""
Plan times on 20 m x 20 m maps at 0.05 m (400 x 400): the planner against plain alternatives.

Each map has random clutter (boxes and discs) and a few long walls with one gap each; start
and goal are opposite corners. Measured on the same maps, in the same run:

- ``plan_path``: the package's planner, whole pipeline (numba A*, shortcuts, smoothing,
  resampling), and its A* search alone;
- a plain pure-Python A* (dicts + heapq) with the same moves, corner rule and costs: the
  baseline that timings are quoted against;
- scipy's compiled Dijkstra (``scipy.sparse.csgraph``) on a graph built with numpy, the
  vectorised alternative (it has no goal-directed stop, and the graph changes with every
  costmap, so both its build and its search count).

All three searches must agree on the optimal path cost. The costmap build (distance
transform) is timed separately, since the node does it once per map or obstacle update.

Compiled search libraries from PyPI are timed too when they are importable (they are not
dependencies of the package): pyastar2d and scikit-image's ``MCP_Geometric``. Their step
costs differ from ours, so only their times and whether they cut blocked corners are shown.

Then, on a generated 1006 x 1674 warehouse map (``benchmarks/warehouse.py``), the figures
of issue 23, each against today's code in the same run: a live-obstacle update for 1, 10
and 100 changed points, a full plan across the map, a replan to the same goal (path still
valid, and blocked), and a_star_node's CPU at 10 Hz of scans over DDS
(``benchmarks/planner_node_cpu.py``, today's node from a ``git archive``).

    python benchmarks/bench_planner.py [--maps 20] [--baseline-maps 5] [--seed 0]
        [--sections random warehouse node] [--node-seconds 15]
    # with the optional libraries, e.g.:
    pip install --target /tmp/benchdeps --no-deps pyastar2d==1.1.4 scikit-image==0.26.0 \
        lazy-loader==0.6 networkx==3.6.1 imageio==2.38.2 tifffile==2026.3.3
    PYTHONPATH=/tmp/benchdeps python benchmarks/bench_planner.py
"""

import argparse
import heapq
import math
import os
import sys
import time

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

sys.path[:0] = [os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                os.path.dirname(os.path.abspath(__file__))]
from a_star_mpc_planner.planning.a_star import _astar_grid, plan_path, PlannerConfig  # noqa: E402
from a_star_mpc_planner.planning.costmap import Costmap, CostmapConfig  # noqa: E402
import warehouse  # noqa: E402

RES = 0.05
SIZE = 400
MOVES = [(1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1)]


def make_map(rng: np.random.Generator) -> np.ndarray:
    """400 x 400 occupancy: clutter plus three long walls, corners kept free."""
    data = np.zeros((SIZE, SIZE), dtype=np.int8)
    for _ in range(60):                                   # boxes 0.2-1.0 m
        r, c = rng.integers(0, SIZE, 2)
        h, w = rng.integers(4, 20, 2)
        data[r:r + h, c:c + w] = 100
    rows, cols = np.mgrid[0:SIZE, 0:SIZE]
    for _ in range(40):                                   # discs up to 0.4 m radius
        r, c = rng.integers(0, SIZE, 2)
        data[(rows - r) ** 2 + (cols - c) ** 2 <= rng.integers(2, 8) ** 2] = 100
    for k, col in enumerate((100, 200, 300)):             # walls 16 m long, one 1.2 m gap
        if k % 2 == 0:
            data[0:320, col:col + 4] = 100
        else:
            data[80:SIZE, col:col + 4] = 100
        gap = rng.integers(40, 280) + (80 if k % 2 else 0)
        data[gap:gap + 24, col:col + 4] = 0
    data[0:30, 0:30] = 0
    data[-30:, -30:] = 0
    return data


def pure_python_astar(lethal, cost, start, goal):
    """Textbook A* over dicts: the same moves, corner rule, step costs and heuristic."""
    h, w = lethal.shape
    lethal_l, cost_l = lethal.tolist(), cost.tolist()

    def octile(cell):
        dr, dc = abs(cell[0] - goal[0]), abs(cell[1] - goal[1])
        return dr + dc + (math.sqrt(2.0) - 2.0) * min(dr, dc)

    g = {start: 0.0}
    parent = {start: None}
    closed = set()
    open_heap = [(octile(start), 0.0, start)]
    while open_heap:
        _, _, cell = heapq.heappop(open_heap)
        if cell in closed:
            continue
        closed.add(cell)
        if cell == goal:
            break
        r, c = cell
        for dr, dc in MOVES:
            nr, nc = r + dr, c + dc
            if not (0 <= nr < h and 0 <= nc < w) or lethal_l[nr][nc] or (nr, nc) in closed:
                continue
            diagonal = dr != 0 and dc != 0
            if diagonal and (lethal_l[r + dr][c] or lethal_l[r][c + dc]):
                continue
            new_g = g[cell] + (math.sqrt(2.0) if diagonal else 1.0) * (1.0 + cost_l[nr][nc])
            if new_g < g.get((nr, nc), math.inf):
                g[(nr, nc)] = new_g
                parent[(nr, nc)] = cell
                heapq.heappush(open_heap, (new_g + octile((nr, nc)), octile((nr, nc)),
                                           (nr, nc)))
    return g.get(goal, math.inf)


def scipy_dijkstra(lethal, cost, start, goal):
    """Graph of free cells (same moves and corner rule) built with numpy, then csgraph."""
    h, w = lethal.shape
    free = ~lethal
    index = np.arange(h * w).reshape(h, w)
    sources, targets, weights = [], [], []
    for dr, dc in MOVES:
        src = (slice(max(0, -dr), h - max(0, dr)), slice(max(0, -dc), w - max(0, dc)))
        dst = (slice(max(0, dr), h - max(0, -dr)), slice(max(0, dc), w - max(0, -dc)))
        ok = free[src] & free[dst]
        if dr and dc:     # both side cells free: no corner cutting
            ok &= free[(dst[0], src[1])] & free[(src[0], dst[1])]
        step = math.sqrt(2.0) if dr and dc else 1.0
        sources.append(index[src][ok])
        targets.append(index[dst][ok])
        weights.append(step * (1.0 + cost[dst][ok]))
    graph = coo_matrix((np.concatenate(weights), (np.concatenate(sources),
                                                  np.concatenate(targets))),
                       shape=(h * w, h * w)).tocsr()
    distances = dijkstra(graph, indices=start[0] * w + start[1])
    return distances[goal[0] * w + goal[1]]


def optional_searches():
    """{name: search(lethal, cost, start, goal) -> cell path or None} for importable libraries."""
    searches = {}
    try:
        import pyastar2d

        def pyastar2d_search(lethal, cost, start, goal):
            # Step cost = weight of the cell entered, the same for diagonal and straight steps.
            weights = (1.0 + cost).astype(np.float32)
            weights[lethal] = np.inf
            return pyastar2d.astar_path(weights, start, goal, allow_diagonal=True)
        searches['pyastar2d 8-connected'] = pyastar2d_search
    except ImportError:
        pass
    try:
        from skimage.graph import MCP_Geometric

        def mcp_search(lethal, cost, start, goal):
            # Dijkstra; step cost = step length * mean of the two cells' costs.
            costs = 1.0 + cost
            costs[lethal] = np.inf
            mcp = MCP_Geometric(costs, fully_connected=True)
            totals, _ = mcp.find_costs([start], [goal])
            return mcp.traceback(goal) if np.isfinite(totals[goal]) else None
        searches['skimage MCP_Geometric'] = mcp_search
    except ImportError:
        pass
    return searches


def cuts_corners(search) -> bool:
    """Whether ``search`` crosses a diagonal line of lethal cells that touch only at corners."""
    lethal = np.zeros((40, 40), dtype=bool)
    lethal[np.arange(40), np.arange(40)[::-1]] = True
    path = search(lethal, np.zeros((40, 40)), (5, 5), (34, 34))
    return path is not None and len(path) > 0


def numba_search(lethal, cost, start, goal):
    cells, _ = _astar_grid(lethal, cost, *start, *goal)
    return cells if cells.shape[0] else None


def grid_path_cost(cost, cells):
    """Cost of a cell path under the A* step cost: step length * (1 + cost of the cell entered)."""
    steps = np.diff(cells, axis=0)
    lengths = np.where(np.abs(steps).sum(axis=1) == 2, math.sqrt(2.0), 1.0)
    return float(np.sum(lengths * (1.0 + cost[cells[1:, 0], cells[1:, 1]])))


def percentiles(values):
    return np.percentile(values, 50), np.percentile(values, 95)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--maps', type=int, default=20)
    parser.add_argument('--baseline-maps', type=int, default=5)
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--sections', nargs='+', default=['random', 'warehouse', 'node'],
                        choices=['random', 'warehouse', 'node'])
    parser.add_argument('--node-seconds', type=float, default=15.0)
    args = parser.parse_args()
    if 'random' in args.sections:
        random_maps(args)
    if 'warehouse' in args.sections:
        warehouse_figures(args.seed)
    if 'node' in args.sections:
        import planner_node_cpu
        planner_node_cpu.run(args.node_seconds, 10.0, planner_node_cpu.BASELINE_REF)


def _row(label, new, today, unit='ms'):
    """One figure: new p50/p95, today's p50/p95, and today's p50 / the new p50."""
    (n50, n95), (t50, t95) = percentiles(new), percentiles(today)
    print(f'{label:44s} {n50:8.2f} {n95:8.2f} {t50:9.2f} {t95:9.2f} {t50 / n50:8.1f}x')
    return n50, t50


def warehouse_figures(seed: int):
    """Print the in-process figures of issue 23 on the warehouse map."""
    costmap = warehouse.warehouse_costmap(seed)
    plan_path(costmap, (1.0, 1.0), (1.5, 1.5))            # numba kernels loaded
    print(f'\nwarehouse map {costmap.shape} at {RES} m (seed {seed}); load average '
          f'{os.getloadavg()[0]:.2f} on {os.cpu_count()} cores')
    print(f'{"figure [ms]":44s} {"new p50":>8s} {"new p95":>8s} {"today p50":>9s} '
          f'{"today p95":>9s} {"speed-up":>9s}')
    targets = []
    for count, (new, today) in warehouse.live_updates(costmap, seed=seed).items():
        n50, t50 = _row(f'live-obstacle update, {count} changed points', new, today)
        if count == 10:
            targets.append(('live update (10 points) <= 5 ms p50 and >= 20x',
                            n50 <= 5.0 and t50 / n50 >= 20.0))
    new, today, new_len, today_len = warehouse.full_plans(costmap)
    n50, t50 = _row('full plan across the map', new, today)
    targets.append(('full plan >= 3x faster', t50 / n50 >= 3.0))
    replans = warehouse.same_goal_replans(costmap, seed=seed + 1)
    n50, _ = _row('replan to the same goal, path still valid', *replans['valid'])
    targets.append(('replan with a valid path skipped or <= 10 ms', n50 <= 10.0))
    _row('replan to the same goal, path blocked', *replans['blocked'])
    print(f'mean path length: new {np.mean(new_len):.2f} m, today {np.mean(today_len):.2f} m '
          '(coarse to fine searches a corridor round the coarse path); the costs of every '
          'live update were asserted identical to the full rebuild')
    for label, met in targets:
        print(f'target {label}: {"met" if met else "NOT met"}')


def random_maps(args):
    """Print the search comparison on random 400 x 400 maps."""
    rng = np.random.default_rng(args.seed)
    config, planner = CostmapConfig(), PlannerConfig()
    start_xy, goal_xy = (0.5, 0.5), (SIZE * RES - 0.5, SIZE * RES - 0.5)

    warm = Costmap.from_occupancy(np.zeros((8, 8), np.int8), RES, (0.0, 0.0), config)
    t0 = time.perf_counter()
    plan_path(warm, (0.1, 0.1), (0.3, 0.3), planner)
    print(f'numba kernels ready (compile or cache load): {time.perf_counter() - t0:.2f} s')

    extra = optional_searches()
    times = {k: [] for k in ('costmap', 'plan', 'search', 'python', 'scipy', *extra)}
    lengths, failures = [], 0
    for k in range(args.maps):
        data = make_map(rng)
        t0 = time.perf_counter()
        costmap = Costmap.from_occupancy(data, RES, (0.0, 0.0), config)
        times['costmap'].append((time.perf_counter() - t0) * 1e3)
        result = plan_path(costmap, start_xy, goal_xy, planner)
        if not result.success:
            failures += 1
            print(f'map {k}: {result.reason}')
            continue
        times['plan'].append(result.plan_ms)
        lengths.append(result.length_m)
        start = tuple(int(v) for v in np.floor(np.array(start_xy) / RES))[::-1]
        goal = tuple(int(v) for v in np.floor(np.array(goal_xy) / RES))[::-1]
        t0 = time.perf_counter()
        cells, _ = _astar_grid(costmap.lethal, costmap.cost, *start, *goal)
        times['search'].append((time.perf_counter() - t0) * 1e3)
        t0 = time.perf_counter()
        scipy_cost = scipy_dijkstra(costmap.lethal, costmap.cost, start, goal)
        times['scipy'].append((time.perf_counter() - t0) * 1e3)
        assert math.isclose(grid_path_cost(costmap.cost, cells), scipy_cost, rel_tol=1e-9)
        for name, search in extra.items():
            t0 = time.perf_counter()
            assert search(costmap.lethal, costmap.cost.copy(), start, goal) is not None, name
            times[name].append((time.perf_counter() - t0) * 1e3)
        if k < args.baseline_maps:
            t0 = time.perf_counter()
            python_cost = pure_python_astar(costmap.lethal, costmap.cost, start, goal)
            times['python'].append((time.perf_counter() - t0) * 1e3)
            assert math.isclose(python_cost, scipy_cost, rel_tol=1e-9), (python_cost,
                                                                         scipy_cost)

    print(f'{args.maps} maps {SIZE}x{SIZE} at {RES} m, seed {args.seed}; '
          f'{failures} without a path; mean path length {np.mean(lengths):.1f} m; '
          f'load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores')
    baseline = np.median(times['python']) if times['python'] else math.nan
    rows = [('pure-Python A* (baseline)', 'python'), ('scipy csgraph Dijkstra + graph', 'scipy'),
            *[(name, name) for name in extra],
            ('numba A* search only', 'search'), ('plan_path (whole pipeline)', 'plan'),
            ('costmap build (EDT, separate)', 'costmap')]
    print(f'{"":32s} {"n":>3s} {"p50 ms":>9s} {"p95 ms":>9s} {"p50 / baseline p50":>19s}')
    for label, key in rows:
        if not times[key]:
            continue
        p50, p95 = percentiles(times[key])
        print(f'{label:32s} {len(times[key]):3d} {p50:9.1f} {p95:9.1f} {p50 / baseline:19.4f}')
    print('cuts a diagonal between two lethal cells: numba A* '
          f'{"yes" if cuts_corners(numba_search) else "no"}; '
          + '; '.join(f'{name} {"yes" if cuts_corners(search) else "no"}'
                      for name, search in extra.items()))
    missing = {'pyastar2d 8-connected', 'skimage MCP_Geometric'} - set(extra)
    if missing:
        print('not installed, not timed: ' + ', '.join(sorted(missing)))
    p50 = percentiles(times['plan'])[0]
    print(f'target p50 <= 50 ms for plan_path: {"met" if p50 <= 50.0 else "NOT met"} '
          f'({p50:.1f} ms)')


if __name__ == '__main__':
    main()
