"""
mpc_node's timing monitors: the solve-time percentiles and the control-cycle watchdog.

:class:`SolveTimes` keeps the solve times for the diagnostics (and the delay
compensation's solve-time estimate); :class:`CycleWatchdog` says when a cycle has run
too long, so the node publishes zero while it is stalled.
"""

from collections import deque
import math
from typing import List, Optional, Sequence

import numpy as np


class SolveTimes:
    """Sliding window of solve times with percentiles."""

    def __init__(self, window: int):
        self._ms = deque(maxlen=window)

    @property
    def window(self) -> int:
        """Return the number of solves kept."""
        return self._ms.maxlen

    def add(self, ms: float) -> None:
        """Add one solve time [ms]."""
        if math.isfinite(ms):
            self._ms.append(float(ms))

    def percentiles(self, qs: Sequence[float]) -> List[float]:
        """Return the percentiles ``qs`` [ms] (NaN when empty)."""
        if not self._ms:
            return [float('nan')] * len(qs)
        return [float(v) for v in np.percentile(self._ms, qs)]


class CycleWatchdog:
    """
    Tell when the control thread has not finished a cycle for ``periods`` periods.

    The control thread calls :meth:`finished` after each cycle; another thread (the
    executor's timer) calls :meth:`overdue`, which returns the reason while the
    cycle is late and None otherwise.
    """

    def __init__(self, period_s: float, periods: int, now: float):
        self.period_s, self.periods = period_s, periods
        self._finished = now

    def finished(self, now: float) -> None:
        """Record that a cycle finished at ``now``."""
        self._finished = now

    def overdue(self, now: float) -> Optional[str]:
        """Return why the control cycle is late, or None when it is on time."""
        late = now - self._finished
        if late <= self.periods * self.period_s:
            return None
        return (f'watchdog: no control cycle finished for {late:.2f} s '
                f'(> {self.periods} periods of {self.period_s:.3f} s)')
