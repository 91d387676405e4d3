"""
A* on an inflated costmap: grid search, shortcuts, smoothing and resampling (no ROS).

Pipeline of :func:`plan_path`, every step keeping the path collision-free (no point of it in
a lethal cell, so no point closer than ``robot_radius`` to an obstacle, see
:mod:`a_star_mpc_planner.planning.costmap`):

1. **Hard cases**: start or goal off the map, an empty map; a start in a lethal cell moves to
   the nearest free cell within ``start_escape_radius``, a goal in one to the nearest free
   cell within ``goal_tolerance``; otherwise the plan fails with a reason.
2. **A-star**, 8-connected. Step cost ``g += step_length * (1 + cost[next])``, with step length
   1 or sqrt(2) cells and ``cost`` the soft band, so the path keeps a margin where there is
   room. Heuristic: octile distance, admissible and consistent since every step costs at
   least its length. A diagonal step is refused when either cell beside it is lethal
   (no corner cutting).
3. **Shortcuts**: from each anchor, the grid path is replaced by a straight segment as far
   ahead as the segment crosses no lethal cell and costs no more than the stretch it
   replaces (same cost integral), so shortcuts do not throw the margin away.
4. **Smoothing**: each corner is rounded by a quadratic Bezier over at most
   ``smoothing_radius`` along its sides, halving the radius while the arc hits a lethal cell.
5. **Resampling** by arc length at a spacing of at most ``path_spacing``.

The search and the segment checks are compiled with numba (``cache=True``: the first call in
a fresh checkout compiles for a few seconds, later processes load the cache). Run
``python -m a_star_mpc_planner.planning.a_star`` to plot a plan.
"""

from dataclasses import dataclass, field
import heapq
import math
import time

import numba
import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree

from ..common.geometry import arc_lengths, points_at_arc_length
from ..common.param_fields import param
from .costmap import Costmap, CostmapConfig

SQRT2 = math.sqrt(2.0)
# 8-connected moves (d_row, d_col): 4 straight, then 4 diagonal. A* and the cost-to-go share
# them and :func:`grid_step_allowed`, so that the cost-to-go is the exact cost of A*'s steps.
GRID_MOVES = np.array([(1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1)],
                      dtype=np.int64)


@numba.njit(cache=True, nogil=True, inline='always')
def grid_step_allowed(lethal, row, col, d_row, d_col):
    """
    Whether the step (d_row, d_col) from (row, col) stays in bounds and off lethal cells.

    A diagonal step never cuts past a lethal corner (either side cell lethal); the rule is
    the same in both directions.
    """
    h, w = lethal.shape
    n_row, n_col = row + d_row, col + d_col
    if n_row < 0 or n_row >= h or n_col < 0 or n_col >= w or lethal[n_row, n_col]:
        return False
    if d_row != 0 and d_col != 0 and (lethal[row + d_row, col] or lethal[row, col + d_col]):
        return False
    return True


@dataclass(frozen=True)
class PlannerConfig:
    """Search and post-processing settings of :func:`plan_path`."""

    goal_tolerance: float = param(
        0.3, 'A goal in a lethal cell moves to the nearest free cell within this distance '
        '[m]; farther, planning fails', min=0.0, max=10.0)
    goal_clearance: float = param(
        0.35, 'A goal closer than this to an obstacle [m] moves (within goal_tolerance) to '
        'the nearest cell this clear, so that the controller, whose barrier keeps the robot '
        'mpc_obs_r from obstacle points, can reach the path end; 0 = only lethal goals move',
        min=0.0, max=10.0)
    start_escape_radius: float = param(
        1.0, 'A start in a lethal cell plans from the nearest free cell within this '
        'distance [m]; farther, planning fails', min=0.0, max=10.0)
    path_spacing: float = param(
        0.1, 'Largest distance between consecutive path points after resampling [m]',
        min=0.01, max=2.0)
    shortcut: bool = param(
        True, 'Replace grid stretches by straight segments where free and no costlier')
    smoothing_radius: float = param(
        0.4, 'Corners are rounded over at most this distance along each side [m] (0 = off)',
        min=0.0, max=5.0)
    coarse_factor: int = param(
        4, 'A long plan searches a grid this many times coarser first, then the full grid '
        'only in a corridor round the coarse path (1 = off: the full grid only)',
        min=1, max=16)
    coarse_min_distance: float = param(
        15.0, 'Straight-line start-goal distance from which a plan goes coarse to fine [m]',
        min=0.0, max=10000.0)
    corridor_width: float = param(
        0.5, 'The fine search keeps within this distance of the coarse path\'s cells [m]; '
        'if it finds no path there, the whole grid is searched', min=0.05, max=100.0)


@dataclass
class PlanResult:
    """Outcome of :func:`plan_path`. ``path`` is (K, 2) world x, y; empty on failure."""

    success: bool
    path: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    reason: str = ''            # '' on success, else why planning failed
    length_m: float = 0.0
    plan_ms: float = 0.0
    start_moved_m: float = 0.0  # start moved out of a lethal cell by this much
    goal_moved_m: float = 0.0   # goal moved out of a lethal cell by this much
    expanded_cells: int = 0     # A* expansions


def plan_path(costmap: Costmap, start_xy, goal_xy,
              config: PlannerConfig = PlannerConfig(), cost_to_go=None) -> PlanResult:
    """
    Plan a collision-free path from ``start_xy`` to ``goal_xy`` on ``costmap``.

    ``cost_to_go`` (a :class:`~.cost_to_go.CostToGo` of the goal's cell, computed on a
    costmap that ``costmap`` only adds obstacles to) becomes the A* heuristic: a full-grid
    search that expands little more than the path. It is ignored when the goal moves to
    another cell.
    """
    t0 = time.perf_counter()
    start, goal = _as_point(start_xy), _as_point(goal_xy)
    if start is None or goal is None:
        result = PlanResult(False, reason='start and goal must each be a number pair (x, y)')
    else:
        result = _plan(costmap, start, goal, config, cost_to_go)
    result.plan_ms = (time.perf_counter() - t0) * 1e3
    return result


def path_is_collision_free(costmap: Costmap, path) -> bool:
    """
    Check that every point of the polyline ``path`` (K, 2) is on the map in a free cell.

    Exact: every cell a segment passes through is checked. An empty path is trivially free.
    """
    path = np.asarray(path, dtype=float).reshape(-1, 2)
    if path.shape[0] == 0:
        return True
    if costmap.is_empty or not np.isfinite(path).all():
        return False
    if path.shape[0] == 1:
        return bool(costmap.is_free_xy(path)[0])
    return math.isfinite(_polyline_cost(costmap.lethal, costmap.cost, _to_grid(costmap, path)))


def points_near_path(costmap: Costmap, path, points_xy) -> bool:
    """Tell whether an obstacle point would make a cell on ``path`` lethal (conservative)."""
    path = np.asarray(path, dtype=float).reshape(-1, 2)
    points = np.asarray(points_xy, dtype=float).reshape(-1, 2)
    points = points[np.isfinite(points).all(axis=1)]
    if path.shape[0] == 0 or points.shape[0] == 0:
        return False
    dense = _densify(path, costmap.resolution / 2.0)
    # A point marks its cell, whose centre is up to res/sqrt(2) away; the path cells'
    # centres are up to res/sqrt(2) from the path; every path point is within res/4 of
    # a sample.
    reach = costmap.lethal_distance + costmap.resolution * (SQRT2 + 0.25)
    return bool(np.isfinite(cKDTree(dense).query(points, distance_upper_bound=reach)[0]).any())


def _plan(costmap: Costmap, start: np.ndarray, goal: np.ndarray,
          config: PlannerConfig, cost_to_go=None) -> PlanResult:
    if costmap.is_empty:
        return PlanResult(False, reason='empty map (no cells)')
    if not np.isfinite(start).all() or not np.isfinite(goal).all():
        return PlanResult(False, reason='start or goal is not finite')
    (s_row,), (s_col,), (s_on,) = costmap.world_to_cell(start)
    (g_row,), (g_col,), (g_on,) = costmap.world_to_cell(goal)
    if not s_on:
        return PlanResult(False, reason=f'start ({start[0]:.2f}, {start[1]:.2f}) is off the map')
    if not g_on:
        return PlanResult(False, reason=f'goal ({goal[0]:.2f}, {goal[1]:.2f}) is off the map')
    start_moved = goal_moved = 0.0
    if costmap.lethal[s_row, s_col]:
        found = _nearest_free_cell(costmap, start, s_row, s_col, config.start_escape_radius)
        if isinstance(found, str):
            return PlanResult(False, reason='start is inside an obstacle: ' + found)
        s_row, s_col, start, start_moved = found
    if costmap.lethal[g_row, g_col] or costmap.distance[g_row, g_col] < config.goal_clearance:
        found = _nearest_free_cell(costmap, goal, g_row, g_col, config.goal_tolerance,
                                   config.goal_clearance)
        if isinstance(found, str) and costmap.lethal[g_row, g_col]:
            found = _nearest_free_cell(costmap, goal, g_row, g_col, config.goal_tolerance)
        if isinstance(found, str) and costmap.lethal[g_row, g_col]:
            return PlanResult(False, reason='goal is inside an obstacle: ' + found)
        if not isinstance(found, str):      # else: free but tight, and nothing clearer near
            g_row, g_col, goal, goal_moved = found

    if (cost_to_go is not None and cost_to_go.goal_cell == (g_row, g_col)
            and cost_to_go.values.size == costmap.lethal.size):
        cells, expanded = _astar_search(costmap.lethal, costmap.cost, s_row, s_col, g_row,
                                        g_col, cost_to_go.values)
    else:
        cells, expanded = _search(costmap, s_row, s_col, g_row, g_col, config)
    if cells.shape[0] == 0:
        return PlanResult(False, reason='no path: the goal is not reachable from the start',
                          expanded_cells=expanded)
    # Grid coordinates: cell (r, c) has its centre at (u, v) = (c + 0.5, r + 0.5).
    uv = np.vstack([_to_grid(costmap, start[None]), cells[:, ::-1] + 0.5,
                    _to_grid(costmap, goal[None])])
    if config.shortcut:
        uv = uv[_shortcut_indices(costmap.lethal, costmap.cost, uv)]
    if config.smoothing_radius > 0.0:
        uv = _round_corners(costmap, uv, config.smoothing_radius / costmap.resolution)
    path = _from_grid(costmap, uv)
    resampled = _resample(path, config.path_spacing)
    if not path_is_collision_free(costmap, resampled):
        # A chord cut a tight corner: keep every vertex of the (checked) polyline.
        resampled = _resample_keeping_vertices(path, config.path_spacing)
    if not path_is_collision_free(costmap, resampled):    # never expected: refuse, not risk
        return PlanResult(False, reason='internal error: post-processed path not free',
                          expanded_cells=expanded)
    length = float(np.linalg.norm(np.diff(resampled, axis=0), axis=1).sum())
    return PlanResult(True, resampled, '', length, start_moved_m=start_moved,
                      goal_moved_m=goal_moved, expanded_cells=expanded)


def _nearest_free_cell(costmap: Costmap, point, row, col, radius, clearance=None):
    """
    (row, col, centre_xy, distance) of the allowed cell nearest ``point``, or a reason.

    Allowed cells are free (not lethal) and, with ``clearance``, at least that far from an
    obstacle. The nearest one to the cell's centre is searched in a window just wider than
    ``radius``, which holds it whenever it is close enough; the whole map is searched only
    to say how far it is when it is not.
    """
    reach = int(math.ceil(radius / costmap.resolution)) + 1
    h, w = costmap.shape
    r0, c0 = max(row - reach, 0), max(col - reach, 0)
    window = (slice(r0, min(row + reach + 1, h)), slice(c0, min(col + reach + 1, w)))
    allowed = _allowed(costmap, clearance, window)
    rows, cols = np.nonzero(allowed)
    if rows.size:
        k = int(np.argmin((rows + r0 - row) ** 2 + (cols + c0 - col) ** 2))
        f_row, f_col = int(rows[k] + r0), int(cols[k] + c0)
        centre = costmap.cell_to_world(f_row, f_col)[0]
        distance = float(np.hypot(*(centre - point)))
        if distance <= radius:
            return f_row, f_col, centre, distance
    allowed = _allowed(costmap, clearance, (slice(None), slice(None)))
    if not allowed.any():
        return 'every cell of the map is lethal'
    indices = ndimage.distance_transform_edt(~allowed, return_distances=False,
                                             return_indices=True)
    f_row, f_col = int(indices[0, row, col]), int(indices[1, row, col])
    distance = float(np.hypot(*(costmap.cell_to_world(f_row, f_col)[0] - point)))
    return f'nearest free cell is {distance:.2f} m away (limit {radius:.2f} m)'


def _allowed(costmap: Costmap, clearance, window) -> np.ndarray:
    allowed = ~costmap.lethal[window]
    if clearance is not None:
        allowed &= costmap.distance[window] >= clearance
    return allowed


def _search(costmap: Costmap, s_row, s_col, g_row, g_col, config: PlannerConfig):
    """
    Grid cells start..goal and the expansions: coarse to fine for long plans, else A*.

    Coarse to fine (as planning on a downsampled costmap does in Nav2's Smac planner): A*
    on :meth:`Costmap.coarse_layers`, then A* on the full grid inside a corridor round the
    coarse path. Either failing, the whole grid is searched, so a plan fails only when the
    goal is unreachable; the path may cost a little more than the optimum outside the
    corridor would.
    """
    factor, expanded = int(config.coarse_factor), 0
    far = (math.hypot(s_row - g_row, s_col - g_col) * costmap.resolution
           >= config.coarse_min_distance)
    if factor > 1 and far:
        lethal, cost = costmap.coarse_layers(factor)
        lethal = lethal.copy()
        lethal[s_row // factor, s_col // factor] = lethal[g_row // factor, g_col // factor] = 0
        coarse, expanded = _astar_grid(lethal, cost, s_row // factor, s_col // factor,
                                       g_row // factor, g_col // factor)
        if coarse.shape[0]:
            corridor = np.zeros(lethal.shape, dtype=bool)
            corridor[coarse[:, 0], coarse[:, 1]] = True
            grow = int(math.ceil(config.corridor_width / (costmap.resolution * factor)))
            corridor = ndimage.binary_dilation(corridor, np.ones((3, 3), bool), grow)
            h, w = costmap.shape
            outside = ~np.repeat(np.repeat(corridor, factor, 0), factor, 1)[:h, :w]
            cells, fine = _astar_grid(costmap.lethal | outside, costmap.cost, s_row, s_col,
                                      g_row, g_col)
            expanded += fine
            if cells.shape[0]:
                return cells, expanded
    cells, fine = _astar_grid(costmap.lethal, costmap.cost, s_row, s_col, g_row, g_col)
    return cells, expanded + fine


@numba.njit(cache=True)
def _astar_grid(lethal, cost, start_row, start_col, goal_row, goal_col):
    """8-connected A* over free cells; (K, 2) rows/cols start..goal (empty if none), count."""
    return _astar_search(lethal, cost, start_row, start_col, goal_row, goal_col, np.zeros(0))


@numba.njit(cache=True, nogil=True)
def _astar_search(lethal, cost, start_row, start_col, goal_row, goal_col, table):
    """
    :func:`_astar_grid` with the heuristic from ``table`` (h * w) when it is not empty.

    A table entry of inf marks a cell that cannot reach the goal: it is never entered.
    """
    h, w = lethal.shape
    use_table = table.size == h * w
    g = np.full(h * w, np.inf)
    parent = np.full(h * w, -1, dtype=np.int64)
    closed = np.zeros(h * w, dtype=np.bool_)
    start, goal = start_row * w + start_col, goal_row * w + goal_col
    g[start] = 0.0
    if use_table and not table[start] < np.inf:
        use_table = False       # a lethal start (the table covers free cells): plain A*
    h0 = table[start] if use_table else _octile(start_row, start_col, goal_row, goal_col)
    open_heap = [(h0, h0, start)]    # (f = g + h, h for tie-breaking, cell index)
    expanded = 0
    while len(open_heap) > 0:
        _, _, current = heapq.heappop(open_heap)
        if closed[current]:
            continue
        closed[current] = True
        expanded += 1
        if current == goal:
            break
        row, col = current // w, current % w
        for k in range(8):
            d_row, d_col = GRID_MOVES[k, 0], GRID_MOVES[k, 1]
            if not grid_step_allowed(lethal, row, col, d_row, d_col):
                continue
            n_row, n_col = row + d_row, col + d_col
            diagonal = d_row != 0 and d_col != 0
            neighbour = n_row * w + n_col
            if closed[neighbour]:
                continue
            step = SQRT2 if diagonal else 1.0
            g_new = g[current] + step * (1.0 + cost[n_row, n_col])
            if g_new < g[neighbour]:
                h_new = table[neighbour] if use_table else _octile(n_row, n_col, goal_row,
                                                                   goal_col)
                if not h_new < np.inf:
                    continue
                g[neighbour] = g_new
                parent[neighbour] = current
                heapq.heappush(open_heap, (g_new + h_new, h_new, neighbour))
    if not closed[goal]:
        return np.zeros((0, 2), dtype=np.int64), expanded
    count, node = 1, goal
    while node != start:
        node = parent[node]
        count += 1
    cells = np.empty((count, 2), dtype=np.int64)
    node = goal
    for i in range(count - 1, -1, -1):
        cells[i, 0], cells[i, 1] = node // w, node % w
        node = parent[node]
    return cells, expanded


@numba.njit(cache=True)
def _octile(row, col, goal_row, goal_col):
    """Octile distance in cells: the shortest 8-connected path length on an empty grid."""
    d_row, d_col = abs(row - goal_row), abs(col - goal_col)
    return (d_row + d_col) + (SQRT2 - 2.0) * min(d_row, d_col)


@numba.njit(cache=True)
def _segment_cost(lethal, cost, u0, v0, u1, v1):
    """
    Integral of (1 + cost) along the segment (grid units), inf if it touches a lethal cell.

    Walks every cell the segment passes through (Amanatides & Woo); where it passes
    exactly through a cell corner, both cells beside the corner count as touched.
    """
    h, w = lethal.shape
    col, row = int(math.floor(u0)), int(math.floor(v0))
    end_col, end_row = int(math.floor(u1)), int(math.floor(v1))
    du, dv = u1 - u0, v1 - v0
    length = math.sqrt(du * du + dv * dv)
    step_col = 1 if du > 0 else -1
    step_row = 1 if dv > 0 else -1
    t_max_u = ((col + 1 - u0) / du if du > 0 else (u0 - col) / -du) if du != 0 else np.inf
    t_max_v = ((row + 1 - v0) / dv if dv > 0 else (v0 - row) / -dv) if dv != 0 else np.inf
    t_delta_u = 1.0 / abs(du) if du != 0 else np.inf
    t_delta_v = 1.0 / abs(dv) if dv != 0 else np.inf
    total, t_prev = 0.0, 0.0
    for _ in range(abs(end_col - col) + abs(end_row - row) + 2):
        if row < 0 or row >= h or col < 0 or col >= w or lethal[row, col]:
            return np.inf
        if row == end_row and col == end_col:
            break
        t_next = min(t_max_u, t_max_v, 1.0)
        total += (t_next - t_prev) * length * (1.0 + cost[row, col])
        t_prev = t_next
        if t_next >= 1.0:
            break
        if abs(t_max_u - t_max_v) < 1e-12:     # through a corner: both side cells touched
            for side_row, side_col in ((row, col + step_col), (row + step_row, col)):
                if (side_row < 0 or side_row >= h or side_col < 0 or side_col >= w
                        or lethal[side_row, side_col]):
                    return np.inf
            col += step_col
            row += step_row
            t_max_u += t_delta_u
            t_max_v += t_delta_v
        elif t_max_u < t_max_v:
            col += step_col
            t_max_u += t_delta_u
        else:
            row += step_row
            t_max_v += t_delta_v
    return total + (1.0 - t_prev) * length * (1.0 + cost[row, col])


@numba.njit(cache=True)
def _shortcut_indices(lethal, cost, uv):
    """Return the indices of ``uv`` kept by greedy line-of-sight shortcuts costing no more."""
    n = uv.shape[0]
    stretch_cost = np.zeros(n)     # cost of the polyline from uv[0] to uv[k]
    for k in range(1, n):
        stretch_cost[k] = stretch_cost[k - 1] + _segment_cost(
            lethal, cost, uv[k - 1, 0], uv[k - 1, 1], uv[k, 0], uv[k, 1])
    keep = [0]
    anchor = 0
    while anchor < n - 1:
        reach = anchor + 1
        while reach + 1 < n:
            direct = _segment_cost(lethal, cost, uv[anchor, 0], uv[anchor, 1],
                                   uv[reach + 1, 0], uv[reach + 1, 1])
            if direct > stretch_cost[reach + 1] - stretch_cost[anchor] + 1e-9:
                break
            reach += 1
        keep.append(reach)
        anchor = reach
    return np.array(keep)


def _round_corners(costmap: Costmap, uv: np.ndarray, radius_cells: float) -> np.ndarray:
    """Replace each interior vertex by a free quadratic Bezier arc (grid units)."""
    if uv.shape[0] < 3:
        return uv
    out = [uv[0]]
    for k in range(1, uv.shape[0] - 1):
        before, corner, after = uv[k - 1], uv[k], uv[k + 1]
        len_in, len_out = np.hypot(*(corner - before)), np.hypot(*(after - corner))
        reach = min(radius_cells, len_in / 2.0, len_out / 2.0)
        arc = None
        while reach >= 0.25 and arc is None:
            a = corner + (before - corner) * (reach / len_in)
            b = corner + (after - corner) * (reach / len_out)
            t = np.linspace(0.0, 1.0, max(3, int(math.ceil(2.0 * reach)) + 1))[:, None]
            candidate = (1 - t) ** 2 * a + 2 * (1 - t) * t * corner + t ** 2 * b
            if math.isfinite(_polyline_cost(costmap.lethal, costmap.cost,
                                            np.vstack([out[-1], candidate]))):
                arc = candidate
            reach /= 2.0
        out.extend(arc if arc is not None else [corner])
    out.append(uv[-1])
    return np.array(out)


@numba.njit(cache=True)
def _polyline_cost(lethal, cost, uv):
    """Sum of :func:`_segment_cost` over the polyline ``uv`` (grid units); inf if blocked."""
    total = 0.0
    for k in range(uv.shape[0] - 1):
        total += _segment_cost(lethal, cost, uv[k, 0], uv[k, 1], uv[k + 1, 0], uv[k + 1, 1])
        if total == np.inf:
            break
    return total


def _resample(path: np.ndarray, spacing: float) -> np.ndarray:
    """Points along ``path`` at equal arc-length steps of at most ``spacing``."""
    s = arc_lengths(path)
    if s[-1] <= 0.0:
        return path[:1].copy()
    stations = np.linspace(0.0, s[-1], int(math.ceil(s[-1] / spacing)) + 1)
    return points_at_arc_length(path, stations, s)


def _resample_keeping_vertices(path: np.ndarray, spacing: float) -> np.ndarray:
    """Every vertex of ``path`` plus points on long segments, at most ``spacing`` apart."""
    pieces = [_resample(path[k:k + 2], spacing)[:-1] for k in range(path.shape[0] - 1)]
    return np.vstack(pieces + [path[-1:]])


def _densify(path: np.ndarray, step: float) -> np.ndarray:
    return path if path.shape[0] < 2 else _resample_keeping_vertices(path, step)


def _as_point(value):
    """Return the first two entries of ``value`` as a float (2,) array, or None."""
    try:
        point = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        return None
    return point[:2] if point.size >= 2 else None


def _to_grid(costmap: Costmap, xy: np.ndarray) -> np.ndarray:
    return (xy - np.asarray(costmap.origin_xy)) / costmap.resolution


def _from_grid(costmap: Costmap, uv: np.ndarray) -> np.ndarray:
    return uv * costmap.resolution + np.asarray(costmap.origin_xy)


def main():
    """Plan across a small map with a wall and a gap, and plot it."""
    import matplotlib.pyplot as plt
    data = np.zeros((100, 160), dtype=np.int8)
    data[:, 78:82] = 100
    data[60:72, 78:82] = 0
    data[20:40, 30:50] = 100
    costmap = Costmap.from_occupancy(data, 0.05, (0.0, 0.0), CostmapConfig())
    result = plan_path(costmap, (0.5, 0.5), (7.5, 0.5), PlannerConfig())
    print(f'success={result.success} reason={result.reason!r} length={result.length_m:.2f} m '
          f'plan={result.plan_ms:.1f} ms (first call includes numba compile/cache load)')
    plt.imshow(costmap.to_occupancy(), origin='lower', cmap='Greys',
               extent=(0, 160 * 0.05, 0, 100 * 0.05))
    if result.success:
        plt.plot(result.path[:, 0], result.path[:, 1], 'r.-')
    plt.show()


if __name__ == '__main__':
    main()
