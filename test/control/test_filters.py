"""Plain unit tests of mpc_node's command safety filters (no ROS)."""

import math

from a_star_mpc_planner.control.cycle_timing import CycleWatchdog, SolveTimes
from a_star_mpc_planner.control.filters import AdaptiveVxLimit, clamp_command, SoftHold
import numpy as np
import pytest


def test_soft_hold_decays_the_last_good_command_then_zero():
    hold = SoftHold(0.6, 3)
    assert not hold.failed().any()
    hold.good(np.array([0.5, 0.1, -0.2]))
    for k in (1, 2, 3):
        np.testing.assert_allclose(hold.failed(), np.array([0.5, 0.1, -0.2]) * 0.6 ** k)
    assert not hold.failed().any() and not hold.failed().any()


def test_adaptive_limit_shrinks_on_failures_and_recovers():
    limit = AdaptiveVxLimit(0.5, window=20, high=0.3, low=0.05, shrink=0.9, grow=1.05,
                            floor_ratio=0.3)
    for _ in range(13):
        assert not limit.record(True)
    for _ in range(6):
        assert not limit.record(False)
    assert limit.record(False)                  # 20 solves, 35 % failed
    assert limit.value == pytest.approx(0.45)
    for _ in range(40):
        limit.record(False)
    assert limit.value == pytest.approx(0.15)   # floor = 0.3 * 0.5
    for _ in range(20):
        limit.record(True)
    assert limit.value == pytest.approx(0.15 * 1.05)
    for _ in range(100):
        limit.record(True)
    assert limit.value == 0.5


def test_clamp_bounds_and_zeroes_non_finite_commands():
    safe, clamped = clamp_command([0.9, -0.5, 3.0], 0.5, 0.2, 1.0)
    np.testing.assert_allclose(safe, [0.5, -0.2, 1.0])
    assert clamped
    safe, clamped = clamp_command([np.nan, 0.0, 0.0], 0.5, 0.2, 1.0)
    assert clamped and not safe.any()
    assert clamp_command([0.3, 0.1, 0.0], 0.5, 0.2, 1.0)[1] is False


def test_solve_time_percentiles_over_a_sliding_window():
    times = SolveTimes(window=100)
    assert all(math.isnan(v) for v in times.percentiles((50, 95)))
    for ms in range(1, 201):                     # only 101..200 stay in the window
        times.add(float(ms))
    times.add(float('nan'))
    assert times.percentiles((50, 95)) == pytest.approx([150.5, 195.05])


def test_watchdog_fires_after_k_periods_without_a_finished_cycle():
    dog = CycleWatchdog(period_s=0.1, periods=3, now=0.0)
    assert dog.overdue(0.29) is None
    assert '3 periods' in dog.overdue(0.31)
    dog.finished(0.31)
    assert dog.overdue(0.5) is None and dog.overdue(0.62) is not None
