"""
How fast this machine is against the one the tests' time bounds were set on.

CI runs on machines up to four times slower in single-thread speed, and on loaded ones.
``conftest.py`` measures the factor once per session (child processes inherit it through
the environment); :func:`scaled` stretches a time bound by it. A bound only limits how long
a test waits for an event: the test still ends as soon as the event is seen.
"""

import os
import subprocess
import sys

SPEED_FACTOR_ENV = 'A_STAR_MPC_TEST_SPEED_FACTOR'
# The reference: a plain Python loop of 3 million additions, in two processes at once, so
# that a machine with less than two cores' worth of CPU, or one already loaded, shows it.
# It takes about REFERENCE_S on the machines the bounds were set on.
REFERENCE_S = 0.2
_LOOP = ('import time\nt = time.perf_counter()\ns = 0\nfor i in range(3000000):\n    s += i\n'
         'print(time.perf_counter() - t)')


def measure_speed_factor() -> float:
    """Return how many times slower than the reference this machine is now (at least 1)."""
    runs = [subprocess.Popen([sys.executable, '-c', _LOOP], stdout=subprocess.PIPE, text=True)
            for _ in range(2)]
    worst = max(float(run.communicate()[0]) for run in runs)
    return max(1.0, worst / REFERENCE_S)


def speed_factor() -> float:
    """Return the session's factor (1 where none was measured, e.g. outside pytest)."""
    return max(1.0, float(os.environ.get(SPEED_FACTOR_ENV) or 1.0))


def scaled(seconds: float) -> float:
    """Return the time bound ``seconds`` stretched for this machine."""
    return seconds * speed_factor()
