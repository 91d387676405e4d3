"""
The perception thread: each obstacle source's newest scan taken in off the caller's thread.

A subscription callback hands its scan over (:meth:`PerceptionWorker.submit`) and
returns at once; the thread takes the scans in (placing, tracking, storing) one after
the other. A scan that waits while a newer one of its source arrives is replaced (the
newest is all the control cycle wants), and counted. So a dense cloud costs the
perception thread, never the subscriptions, the e-stop, the watchdog or the cycle.
"""

from collections import deque
import threading
import time
from typing import Callable, Dict, Optional

import numpy as np

TIMES_KEPT = 100              # scans whose processing time the diagnostics summarise


class PerceptionWorker:
    """
    One thread that runs ``take_in(*job)`` for the newest job of each source, in turn.

    ``take_in`` returns a warning text or None; a warning goes to ``on_warning(source,
    text)`` (on the perception thread).
    """

    def __init__(self, take_in: Callable[..., Optional[str]],
                 on_warning: Optional[Callable[[str, str], None]] = None):
        self._take_in, self._on_warning = take_in, on_warning
        self._cond = threading.Condition()      # guards the jobs and the counters below
        self._jobs: Dict[str, tuple] = {}       # source -> its newest job, oldest first
        self._busy = False
        self._stopped = False
        self.replaced = 0                       # jobs a newer one of their source replaced
        self.failed = 0                         # jobs whose take_in raised
        self._times_ms = deque(maxlen=TIMES_KEPT)
        self._thread = threading.Thread(target=self._run, daemon=True, name='perception')
        self._thread.start()

    def submit(self, source: str, job: tuple) -> None:
        """Queue ``job`` as ``source``'s newest (a waiting older one is dropped)."""
        with self._cond:
            if self._jobs.pop(source, None) is not None:
                self.replaced += 1
            self._jobs[source] = job
            self._cond.notify_all()

    def wait_idle(self, timeout_s: Optional[float] = None) -> bool:
        """Block until every job given so far is taken in; return whether it was."""
        with self._cond:
            return self._cond.wait_for(lambda: not self._jobs and not self._busy, timeout_s)

    def stop(self, timeout_s: float = 1.0) -> None:
        """Stop the thread after the job it is on (waiting jobs are dropped)."""
        with self._cond:
            self._stopped = True
            self._jobs.clear()
            self._cond.notify_all()
        self._thread.join(timeout_s)

    def diagnostics(self) -> Dict[str, str]:
        """Return the processing time per scan (median, largest of the last ones) and counts."""
        with self._cond:
            times = list(self._times_ms)
            replaced, failed, waiting = self.replaced, self.failed, len(self._jobs)
        p50, top = (np.percentile(times, 50), max(times)) if times else (np.nan, np.nan)
        return {'perception_ms_p50': f'{p50:.1f}', 'perception_ms_max': f'{top:.1f}',
                'perception_replaced': str(replaced), 'perception_failed': str(failed),
                'perception_waiting': str(waiting)}

    def _run(self) -> None:
        while True:
            with self._cond:
                self._cond.wait_for(lambda: self._jobs or self._stopped)
                if self._stopped:
                    return
                source = next(iter(self._jobs))
                job = self._jobs.pop(source)
                self._busy = True
            started = time.perf_counter()
            try:
                warning = self._take_in(*job)
            except Exception as exc:          # bad input must never end the thread
                warning = f'{source}: scan dropped: {type(exc).__name__}: {exc}'
                with self._cond:
                    self.failed += 1
            took_ms = 1e3 * (time.perf_counter() - started)
            if warning and self._on_warning is not None:
                self._on_warning(source, warning)
            with self._cond:
                self._times_ms.append(took_ms)
                self._busy = False
                self._cond.notify_all()
