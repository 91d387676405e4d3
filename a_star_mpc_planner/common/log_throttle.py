"""
Keyed throttled logging for the nodes.

rclpy's ``throttle_duration_sec`` throttles per call site, so one call site that
logs varying problems (a guarded callback, the cycle's reason) would hide a new
problem behind an old one. :class:`KeyedThrottle` throttles per kind of problem.
"""

import math
import time


class KeyedThrottle:
    """Log a text at most once per ``period_s`` for each key (a kind of problem)."""

    def __init__(self, logger, period_s: float):
        self._logger, self._period_s = logger, period_s
        self._last = {}

    def __call__(self, key, text: str, info: bool = False) -> None:
        """Log ``text`` (a warning unless ``info``) unless ``key`` was logged recently."""
        if not text:
            return
        now = time.monotonic()
        if now - self._last.get(key, -math.inf) < self._period_s:
            return
        self._last[key] = now
        if info:        # rclpy ties one severity to each logging call site
            self._logger.info(text)
        else:
            self._logger.warning(text)
