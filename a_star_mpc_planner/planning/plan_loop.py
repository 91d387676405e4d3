"""
The planning thread of a_star_node (plain Python, no rclpy).

A :class:`PlanLoop` runs a :class:`~.replanner.Replanner` on a worker thread of its own, so
the executor that delivers scans, odometry and goals never waits for a plan or a costmap
update. Callbacks only :meth:`post` their input: the newest value of each kind replaces an
older one not yet taken, so the worker always uses the newest scan and pose. The worker
wakes on each input, or every :attr:`Replanner.poll_period_s` for the periodic replan,
applies the inputs, lets the replanner decide, and hands each outcome to ``on_outcome``
(the node publishes the path first, then the costmap), and a periodic replan skipped
because the path is still valid to ``on_path_kept`` (the node republishes that path, so
mpc_node's ``path_timeout`` holds on a quiet map too). :class:`CostmapSendGate` says
when a costmap is worth sending: only when its cells changed, and live updates at most
every ``min_period_s``.

Call :meth:`step` instead of :meth:`start` to run the same loop synchronously (tests).
"""

import math
import threading
import time
from typing import Callable, Optional

import numpy as np

from .costmap import Costmap
from .replanner import PlanOutcome, Replanner

# The order in which one step applies what was posted: the map first (it resets the rest).
_KINDS = ('configs', 'map', 'pose', 'goal', 'obstacles')


class PlanLoop:
    """A Replanner on its own thread, fed the newest inputs, reporting outcomes."""

    def __init__(self, replanner: Replanner, on_outcome: Callable[[PlanOutcome], None],
                 on_costmap: Callable[[Costmap], None] = lambda costmap: None,
                 clock: Callable[[], float] = time.monotonic,
                 on_error: Callable[[Exception], None] = lambda exc: None,
                 on_path_kept: Callable[[], None] = lambda: None):
        self.replanner = replanner
        self._on_outcome, self._on_costmap, self._clock = on_outcome, on_costmap, clock
        self._on_error, self._on_path_kept = on_error, on_path_kept
        self._lock = threading.Lock()
        self._wake = threading.Event()
        self._inbox = {}
        self._requests = []
        self._stop = False
        self._thread: Optional[threading.Thread] = None
        self.status = dict(replanner.status)     # a snapshot, safe to read from any thread
        self.errors = 0

    # ------------------------------------------------------------------ any thread
    def post(self, kind: str, value) -> None:
        """
        Hand over an input; it replaces one of the same kind not yet taken.

        Kinds: ``map`` (a callable returning the map's Costmap, built on the worker),
        ``pose`` (x, y), ``goal`` (x, y; None: cancelled), ``obstacles`` (receipt time,
        points (M, 2)) and ``configs`` (node config, planner config).
        """
        if kind not in _KINDS:
            raise ValueError(f'unknown input kind {kind!r}')
        with self._lock:
            self._inbox[kind] = value
        self._wake.set()

    def request(self, trigger: str) -> None:
        """Ask for a replan at the next step."""
        with self._lock:
            self._requests.append(trigger)
        self._wake.set()

    def start(self) -> None:
        """Run the loop on a daemon thread (again after :meth:`stop`)."""
        if self._thread is not None and self._thread.is_alive():
            self._thread.join()         # a stopped loop still finishing its step
        self._stop = False
        self._thread = threading.Thread(target=self._run, name='a_star_planning', daemon=True)
        self._thread.start()

    def stop(self, timeout_s: float = 5.0) -> None:
        """Stop the thread after its current step."""
        self._stop = True
        self._wake.set()
        if self._thread is not None:
            self._thread.join(timeout_s)

    # ------------------------------------------------------------------ the worker
    def step(self) -> Optional[PlanOutcome]:
        """Apply the posted inputs, replan if due, report; return the outcome (or None)."""
        with self._lock:
            inbox, self._inbox = self._inbox, {}
            requests, self._requests = self._requests, []
        replanner = self.replanner
        if 'configs' in inbox:
            replanner.config, replanner.planner_config = inbox['configs']
        if 'map' in inbox:
            costmap = inbox['map']()
            if costmap is not None:
                self._on_costmap(costmap)
                replanner.on_map(costmap)
        if 'pose' in inbox:
            replanner.on_pose(inbox['pose'])
        if 'goal' in inbox:
            if inbox['goal'] is None:
                replanner.clear_goal()
            else:
                replanner.on_goal(inbox['goal'])
        if 'obstacles' in inbox:
            replanner.on_obstacles(*inbox['obstacles'])
        for trigger in requests:
            replanner.request(trigger)
        skipped = replanner.status['skipped_replans']
        outcome = replanner.update(self._clock())
        self.status = dict(replanner.status)
        if outcome is not None:
            self._on_outcome(outcome)
        elif replanner.status['skipped_replans'] > skipped:
            self._on_path_kept()            # checked just now: still valid
        return outcome

    def _run(self) -> None:
        while not self._stop:
            self._wake.wait(self.replanner.poll_period_s)
            self._wake.clear()
            if self._stop:
                break
            try:
                self.step()
            except Exception as exc:    # the loop must outlive a bad input: report it
                self.errors += 1
                self._on_error(exc)


class CostmapSendGate:
    """
    Say when a costmap is worth sending (a latched 38 kB message, on a link maybe lossy).

    :meth:`offer` takes the cells about to be sent: never the same cells again; a new map
    at once; a live update (obstacle points) at most every ``min_period_s``, else it is
    left pending and :meth:`pending_due` says when to send the newest one.
    """

    def __init__(self, min_period_s: float):
        self.min_period_s = min_period_s
        self._sent: Optional[np.ndarray] = None
        self._sent_at = -math.inf
        self._pending = False

    def offer(self, cells: np.ndarray, now: float, new_map: bool) -> bool:
        """Return whether to send ``cells`` now (then they count as sent)."""
        if self._sent is not None and np.array_equal(cells, self._sent):
            self._pending = False
            return False
        if not new_map and now - self._sent_at < self.min_period_s:
            self._pending = True
            return False
        self._sent, self._sent_at, self._pending = cells.copy(), now, False
        return True

    def pending_due(self, now: float) -> bool:
        """Tell whether a live update was held back and may be sent now."""
        return self._pending and now - self._sent_at >= self.min_period_s
