"""
The static map's processing off the control path: a worker thread builds the mask.

A new ``/map`` (a SLAM node may republish a 4000 x 4000 grid every few seconds) needs a
distance transform (:class:`~..perception.static_mask.StaticMapMask`): about a
second for 16 M cells. Run in the map callback under the navigator's lock, it held up
the executor thread (the watchdog, the e-stop, the inputs) and the control thread's next
cycle. :class:`StaticMapWorker` takes the grid at once and builds the mask on its own
thread, with no lock held; the owner's ``install`` callback then swaps the result in
(under the owner's lock: a pointer swap). Only the newest grid matters: one that arrives
while another is being built replaces any grid still waiting, so a fast republisher
never queues work. Plain Python (threading and numpy); a build that raises is reported in
:attr:`StaticMapWorker.status`, never raised.
"""

import math
import threading
from typing import Callable, Optional, Sequence, Tuple

import numpy as np

from ..perception.static_mask import StaticMapMask

# (occupied grid, origin_xy, resolution, margin_m): one request
Request = Tuple[np.ndarray, Tuple[float, float], float, float]


def checked_grid(occupied, origin_xy: Sequence[float], resolution: float) -> np.ndarray:
    """Return ``occupied`` as a bool (H, W) grid, or raise ValueError (cheap, no copy kept)."""
    grid = np.asarray(occupied, dtype=bool)
    if grid.ndim != 2:
        raise ValueError(f'occupied grid must be 2-D (H, W), got shape {grid.shape}')
    if not (math.isfinite(float(resolution)) and float(resolution) > 0.0):
        raise ValueError(f'resolution must be finite and > 0, got {resolution!r}')
    if len(origin_xy) < 2 or not all(math.isfinite(float(v)) for v in origin_xy[:2]):
        raise ValueError(f'origin must be two finite numbers, got {origin_xy!r}')
    return grid


class StaticMapWorker:
    """
    Build static-map masks on one daemon thread; hand each to ``install(mask, request)``.

    ``install`` returns the margin the mask must have now: when it is not the request's
    (the margin changed meanwhile), the grid is built again with it.

    :meth:`submit` never blocks on a build; :meth:`wait` (tests, benchmarks, start-up)
    blocks until no request is pending or being built.
    """

    def __init__(self, install: Callable[[StaticMapMask, Request], float]):
        self._install = install
        self._cond = threading.Condition()
        self._pending: Optional[Request] = None
        self._busy = False
        self._thread: Optional[threading.Thread] = None
        self.status = 'none'                 # none, building, ready HxW, failed: ...
        self.builds = 0

    def submit(self, occupied, origin_xy: Sequence[float], resolution: float,
               margin_m: float) -> None:
        """Queue a grid (replacing one still waiting); raise ValueError on a malformed one."""
        grid = checked_grid(occupied, origin_xy, resolution)
        request = (grid, (float(origin_xy[0]), float(origin_xy[1])), float(resolution),
                   float(margin_m))
        with self._cond:
            self._pending = request
            self.status = 'building'
            if self._thread is None:
                self._thread = threading.Thread(target=self._run, name='static_map',
                                                daemon=True)
                self._thread.start()
            self._cond.notify_all()

    def wait(self, timeout_s: Optional[float] = None) -> bool:
        """Block until every submitted grid is built and installed; return whether it was."""
        with self._cond:
            return self._cond.wait_for(lambda: self._pending is None and not self._busy,
                                       timeout_s)

    def _run(self) -> None:
        while True:
            with self._cond:
                self._cond.wait_for(lambda: self._pending is not None)
                request, self._pending, self._busy = self._pending, None, True
            status = self._build(request)
            with self._cond:
                self._busy = False
                if self._pending is None:
                    self.status = status
                self._cond.notify_all()

    def _build(self, request: Request) -> str:
        grid, origin_xy, resolution, margin_m = request
        try:
            mask = StaticMapMask(grid, origin_xy, resolution, margin_m)
            wanted = self._install(mask, request)
        except Exception as exc:            # never let the thread die; say why
            return f'failed: {type(exc).__name__}: {exc}'
        if wanted != margin_m:
            with self._cond:                # a newer grid waiting wins over this one
                if self._pending is None:
                    self._pending = (grid, origin_xy, resolution, float(wanted))
            return 'building'
        self.builds += 1
        return f'ready {grid.shape[1]}x{grid.shape[0]}'
