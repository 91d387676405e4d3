"""
The stop state that the e-stop and the watchdog change: the e-stop and the stop generation.

It has its own lock, held only for a few assignments, so that an e-stop, a cancel and
the watchdog's stop never wait on the navigator's input lock (which perception holds
while it takes a scan in) nor on a solve or a controller rebuild.
"""

import threading


class StopLatch:
    """
    The e-stop flag, the stop generation and whether a controller rebuild is under way.

    The generation goes up with every stop (an e-stop, a cancel, a watchdog stop): a
    cycle planned in an older generation is void, so nothing planned before a stop is
    published after it.
    """

    def __init__(self):
        self._lock = threading.Lock()
        self._estop = False
        self._generation = 0
        self._rebuilding = False

    @property
    def estop(self) -> bool:
        """Return whether the e-stop is active."""
        with self._lock:
            return self._estop

    @property
    def generation(self) -> int:
        """Return the stop generation."""
        with self._lock:
            return self._generation

    @property
    def rebuilding(self) -> bool:
        """Return whether the cycle thread is rebuilding a controller now."""
        with self._lock:
            return self._rebuilding

    def set_estop(self, active: bool) -> bool:
        """Set the e-stop (True also starts a new generation); return whether it changed."""
        with self._lock:
            changed, self._estop = self._estop != bool(active), bool(active)
            if self._estop:
                self._generation += 1
            return changed

    def new_generation(self) -> int:
        """Start a new stop generation (a cancel, the watchdog); return it."""
        with self._lock:
            self._generation += 1
            return self._generation

    def set_rebuilding(self, rebuilding: bool) -> None:
        """Say that a controller rebuild starts (True) or ended (False)."""
        with self._lock:
            self._rebuilding = rebuilding
