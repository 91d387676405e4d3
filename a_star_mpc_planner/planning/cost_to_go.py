"""
A goal's cost-to-go on the map's costmap, reused as the A* heuristic of later replans.

As Nav2's Smac planner caches its obstacle heuristic per goal, :func:`cost_to_go` runs one
backward Dijkstra from the goal cell over the map's costmap, without live points: the
cost of the cheapest 8-connected path from every cell to the goal, with the planner's
moves, corner rule and step costs. Live points only add obstacles, so on the live costmap
every step costs at least as much and every blocked move stays blocked: the table is a
lower bound of the true cost-to-go, and a consistent heuristic (it is an exact distance on
a graph whose edges are no dearer). A* with it returns a path as cheap as with the octile
heuristic, and expands about the cells whose cost-to-go the live points changed.

:class:`CostToGoCache` keeps the table of the current map and goal, and computes a new one
on a background thread (the kernel releases the GIL), so no plan waits for it.
"""

from dataclasses import dataclass
import heapq
import math
import threading
from typing import Optional, Tuple

import numba
import numpy as np

from .a_star import grid_step_allowed, GRID_MOVES
from .costmap import Costmap

SQRT2 = math.sqrt(2.0)


@dataclass(frozen=True)
class CostToGo:
    """The cost-to-go of every cell (flat, row-major; inf: cannot reach) to ``goal_cell``."""

    goal_cell: Tuple[int, int]
    values: np.ndarray


def cost_to_go(costmap: Costmap, goal_cell: Tuple[int, int]) -> CostToGo:
    """Return the cost-to-go of every cell of ``costmap`` to ``goal_cell`` (row, col)."""
    row, col = int(goal_cell[0]), int(goal_cell[1])
    return CostToGo((row, col), _backward_dijkstra(costmap.lethal, costmap.cost, row, col))


@numba.njit(cache=True, nogil=True)
def _backward_dijkstra(lethal, cost, goal_row, goal_col):
    """Cheapest cost from each free cell to the goal: step length * (1 + cost of the entered)."""
    h, w = lethal.shape
    dist = np.full(h * w, np.inf)
    if lethal[goal_row, goal_col]:
        return dist
    goal = goal_row * w + goal_col
    dist[goal] = 0.0
    done = np.zeros(h * w, dtype=np.bool_)
    heap = [(0.0, goal)]
    while len(heap) > 0:
        d, current = heapq.heappop(heap)
        if done[current]:
            continue
        done[current] = True
        row, col = current // w, current % w
        # A step from a neighbour into ``current`` costs step * (1 + cost[current]).
        into = 1.0 + cost[row, col]
        for k in range(8):
            d_row, d_col = GRID_MOVES[k, 0], GRID_MOVES[k, 1]
            if not grid_step_allowed(lethal, row, col, d_row, d_col):
                continue    # the same rule blocks the step either way
            p_row, p_col = row + d_row, col + d_col
            diagonal = d_row != 0 and d_col != 0
            neighbour = p_row * w + p_col
            if done[neighbour]:
                continue
            candidate = d + (SQRT2 if diagonal else 1.0) * into
            if candidate < dist[neighbour]:
                dist[neighbour] = candidate
                heapq.heappush(heap, (candidate, neighbour))
    return dist


class CostToGoCache:
    """
    The cost-to-go of one (map costmap, goal cell), computed once, off the calling thread.

    :meth:`get` returns the table when it is ready for that key, else None; a new key starts
    its computation (on a daemon thread, or at once with ``background=False``).
    """

    def __init__(self, background: bool = True):
        self._background = background
        self._lock = threading.Lock()
        self._key = None
        self._ready: Optional[CostToGo] = None

    def get(self, costmap: Costmap, goal_cell: Tuple[int, int]) -> Optional[CostToGo]:
        """Return the table of ``goal_cell`` on ``costmap`` if computed, else start it."""
        key = (costmap, (int(goal_cell[0]), int(goal_cell[1])))
        with self._lock:
            if self._same(key):
                return self._ready
            self._key, self._ready = key, None
        if self._background:
            threading.Thread(target=self._compute, args=(key, costmap), daemon=True,
                             name='a_star_cost_to_go').start()
            return None
        self._compute(key, costmap)
        return self._ready

    def _compute(self, key, costmap: Costmap) -> None:
        table = cost_to_go(costmap, key[1])
        with self._lock:
            if self._same(key):
                self._ready = table

    def _same(self, key) -> bool:
        """Tell whether ``key`` is the current one: the same costmap object, the same cell."""
        return self._key is not None and self._key[0] is key[0] and self._key[1] == key[1]
