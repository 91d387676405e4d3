"""Keyed throttled logging: one text per kind of problem and period."""

from a_star_mpc_planner.common import log_throttle
from a_star_mpc_planner.common.log_throttle import KeyedThrottle


class Logger:
    def __init__(self):
        self.lines = []

    def info(self, text):
        self.lines.append(('info', text))

    def warning(self, text):
        self.lines.append(('warning', text))


def test_each_key_is_throttled_on_its_own(monkeypatch):
    now = [100.0]
    monkeypatch.setattr(log_throttle.time, 'monotonic', lambda: now[0])
    logger = Logger()
    warn = KeyedThrottle(logger, 5.0)
    warn('odom', 'odometry stale')
    warn('odom', 'odometry stale again')           # same key within 5 s: dropped
    warn('path', 'path stale')                     # another key: logged
    warn('goal', '')                               # nothing to say: nothing logged
    warn('goal', None)
    now[0] = 105.0
    warn('odom', 'odometry still stale', info=True)
    assert logger.lines == [('warning', 'odometry stale'), ('warning', 'path stale'),
                            ('info', 'odometry still stale')]
