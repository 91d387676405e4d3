#!/usr/bin/env python3
"""
The collision monitor's per-cycle cost, against a warm MPCC solve measured in the same run.

Scenes: a scan-like ring of points around the robot (360 and 1440 points, most beyond the
monitor's reach, as a lidar gives them), with 0, 3 and 8 people's predicted discs. Each
figure is the median over repeated calls; the baseline is the median warm solve of the
default MPCC (its default backend) on the same points.

    python benchmarks/bench_collision_monitor.py [--repeat 300]
"""

import argparse
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from a_star_mpc_planner.control.collision_monitor import CollisionMonitor  # noqa: E402
from a_star_mpc_planner.control.mpc_node_config import MPCNodeConfig  # noqa: E402
from a_star_mpc_planner.mpcc_tracker import MPCCTracker  # noqa: E402


def ring(n, rng):
    """Return a lidar-like ring: n points 0.6-4 m around the origin."""
    angle = np.linspace(-np.pi, np.pi, n, endpoint=False)
    r = rng.uniform(0.6, 4.0, n)
    return np.column_stack([r * np.cos(angle), r * np.sin(angle)])


def median_s(fn, repeat):
    """Median wall time [s] of ``fn()`` over ``repeat`` calls."""
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return float(np.median(times))


def main(argv=None):
    """Print the monitor's cost per scene as a ratio of the warm solve."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--repeat', type=int, default=300)
    args = parser.parse_args(argv)
    rng = np.random.default_rng(1)
    controller = MPCCTracker()
    path = np.column_stack([np.linspace(0.0, 5.0, 51), np.zeros(51)])
    state = np.array([0.0, 0.0, 0.0, 0.4, 0.0, 0.0])
    points = ring(360, rng)
    controller.solve(state, path, points)

    def warm():
        controller.solve(state, path, points)
    base = median_s(warm, max(30, args.repeat // 10))
    print(f'baseline: warm MPCC solve ({controller.solver_summary}), N={controller.config.N}, '
          f'360 points: {base * 1e3:.2f} ms median')
    node_cfg = MPCNodeConfig()
    monitor = CollisionMonitor(node_cfg.collision_monitor, node_cfg.robot_radius,
                               node_cfg.mpc_rate_hz)
    print(f'{"points":>7} {"people":>7} {"monitor ms":>11} {"/ warm solve":>13}')
    for n_points in (360, 1440):
        pts = ring(n_points, rng)
        for people in (0, 3, 8):
            t = 0.1 * np.arange(51)[:, None]
            discs = np.array([np.column_stack([rng.uniform(0.5, 3.0, 2) + t * rng.uniform(
                -0.5, 0.5, 2), np.full(51, 0.25)]) for _ in range(people)]).reshape(
                people, 51, 3)
            seconds = median_s(lambda: monitor.check([0.4, 0.0, 0.1], state, pts, discs, 0.1,
                                                     0.05), args.repeat)
            print(f'{n_points:>7} {people:>7} {seconds * 1e3:>11.3f} {seconds / base:>13.3f}')


if __name__ == '__main__':
    main()
