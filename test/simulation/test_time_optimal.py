"""T* certificate solver: closed form on a straight path, corridor, limits, bad input."""

import math

from a_star_mpc_planner.simulation.time_optimal import (solve_time_optimal, straight_line_time,
                                                        TimeOptimalConfig)
import numpy as np
import pytest


def straight(length, n=51):
    """Build a straight path along +x from the origin."""
    return np.column_stack([np.linspace(0.0, length, n), np.zeros(n)])


def test_straight_path_matches_closed_form():
    cfg = TimeOptimalConfig(vx_max=0.45, vy_max=0.0, tau_v=0.15)
    result = solve_time_optimal(straight(3.0), config=cfg)
    closed = straight_line_time(3.0, 0.45, 0.15)
    assert closed == pytest.approx(3.0 / 0.45 + 0.15, abs=1e-6)   # distance / vmax + lag
    assert result.success, result.status
    # The discrete model integrates the post-lag velocity: O(step) below the continuous T.
    assert result.t_star == pytest.approx(closed, rel=0.01)
    assert result.controls[:, 0].max() <= 0.45 + 1e-6
    assert np.abs(result.states[-1, :2] - (3.0, 0.0)).max() < 2e-3
    assert result.max_deviation_m < 1e-3


def test_straight_path_with_crab_uses_the_widest_body_velocity():
    cfg = TimeOptimalConfig(vx_max=0.45, vy_max=0.20, tau_v=0.15)
    result = solve_time_optimal(straight(3.0), config=cfg)
    assert result.success, result.status
    assert result.t_star == pytest.approx(straight_line_time(3.0, math.hypot(0.45, 0.20), 0.15),
                                          rel=0.015)
    assert np.abs(result.controls[:, 1]).max() == pytest.approx(0.20, abs=1e-4)


def test_corner_stays_in_the_corridor_and_within_limits():
    leg = np.linspace(0.0, 1.5, 16)
    path = np.vstack([np.column_stack([leg, np.zeros_like(leg)]),
                      np.column_stack([np.full(15, 1.5), leg[1:]])])
    cfg = TimeOptimalConfig(corridor_m=0.05)
    result = solve_time_optimal(path, config=cfg)
    assert result.success, result.status
    assert result.max_deviation_m <= 0.05 + 0.005        # spline vs polyline at the corner
    u = result.controls
    assert u[:, 0].min() >= -1e-6 and u[:, 0].max() <= cfg.vx_max + 1e-6
    assert np.abs(u[:, 1]).max() <= cfg.vy_max + 1e-6
    assert np.abs(u[:, 2]).max() <= cfg.omega_max + 1e-6
    speed_cap = math.hypot(cfg.vx_max, cfg.vy_max)
    corner_cut = 2.0 * 0.05 * math.sqrt(2.0)
    assert result.t_star > (3.0 - corner_cut) / speed_cap
    facing = solve_time_optimal(path, config=TimeOptimalConfig(corridor_m=0.05, vy_max=0.0))
    assert facing.success and facing.t_star > result.t_star


@pytest.mark.parametrize('path, start', [
    ([[1.0, 1.0]], None),
    ([[0.0, 0.0], [float('nan'), 1.0]], None),
    ([[0.0, 0.0], [0.0, 0.0]], None),
    ([[0.0, 0.0], [1.0, 0.0]], [0.0, 0.0, 0.0]),
])
def test_bad_input_gives_a_clear_failure(path, start):
    result = solve_time_optimal(path, start_state=start)
    assert not result.success and math.isnan(result.t_star) and result.status
