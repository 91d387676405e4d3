#!/usr/bin/env python3
"""
Control-cycle latency while a large ``/map`` arrives (issue 20, item 5).

mpc_node's two threads, in process: a control thread runs :meth:`Navigator.cycle` at
``--rate`` Hz with the default contouring controller on a straight path, and an "executor"
thread feeds odometry at 50 Hz and, every ``--map-every`` seconds, a ``--size`` x
``--size`` occupancy grid. Three runs, each ``--seconds`` long:

- ``no map``: the baseline;
- ``worker``: ``Navigator.on_static_map`` (the mask is built on its worker thread);
- ``locked``: the old way, the mask built in the callback under the navigator's lock.

Printed per run: the cycle period's p50 / p95 / max (the time from one cycle's start to
the next), the share of cycles later than 1.5 periods, the odometry callback's max
latency (it waits for the lock) and the map callback's time, with ratios to the
baseline of the same run.

    python benchmarks/map_latency.py [--size 4000] [--seconds 8] [--rate 10]
"""

import argparse
import os
import sys
import threading
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from a_star_mpc_planner.control.mpc import registry  # noqa: E402
from a_star_mpc_planner.control.mpc_node_config import MPCNodeConfig  # noqa: E402
from a_star_mpc_planner.control.navigator import Navigator  # noqa: E402


def grid(size):
    """Return a size x size grid of 0.05 m cells with a wall every ~5 m both ways."""
    occupied = np.zeros((size, size), dtype=bool)
    occupied[::97, :] = True
    occupied[:, ::113] = True
    return occupied


def run(how, size, seconds, rate, map_every):
    """Return (cycle periods [s], odom callback times [s], map callback times [s])."""
    controllers = {mode: config for mode, (config, _) in registry.parameter_groups().items()}
    nav = Navigator(MPCNodeConfig(), controllers)
    nav.controller()                                   # built before, as at start-up
    path = np.column_stack([np.linspace(0.0, 50.0, 501), np.zeros(501)])
    t0 = time.monotonic()
    nav.on_odom(0.0, np.zeros(6), 'map', 'base_link')
    nav.on_path(0.0, path, 'map')
    nav.on_goal(0.0, 50.0, 0.0, 0.0, 'map')
    nav.on_obstacles(0.0, np.array([[3.0, 3.0]]), 'map')
    occupied = grid(size)
    done = threading.Event()
    odom_s, map_s, starts = [], [], []

    def executor():
        next_map = t0 + 0.5
        x = 0.0
        while not done.is_set():
            now = time.monotonic()
            if how != 'no map' and now >= next_map:
                started = time.perf_counter()
                if how == 'worker':
                    nav.on_static_map(occupied, (-100.0, -100.0), 0.05)
                else:                                # the old callback: under the lock
                    with nav._lock:
                        nav._people.set_static_map(occupied, (-100.0, -100.0), 0.05)
                map_s.append(time.perf_counter() - started)
                next_map += map_every
            started = time.perf_counter()
            x += 0.004
            nav.on_odom(now - t0, [x, 0.0, 0.0, 0.2, 0.0, 0.0], 'map', 'base_link')
            nav.on_path(now - t0, path, 'map')
            nav.on_obstacles(now - t0, np.array([[x + 3.0, 3.0]]), 'map')
            odom_s.append(time.perf_counter() - started)
            time.sleep(0.02)

    thread = threading.Thread(target=executor, daemon=True)
    thread.start()
    period = 1.0 / rate
    tick = time.monotonic()
    while time.monotonic() - t0 < seconds:
        starts.append(time.monotonic())
        nav.cycle(time.monotonic() - t0, period)
        tick += period
        time.sleep(max(0.0, tick - time.monotonic()))
    done.set()
    thread.join()
    nav.wait_static_map(60.0)
    return np.diff(starts), np.array(odom_s), np.array(map_s)


def main(argv=None):
    """Print the latency table."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--size', type=int, default=4000)
    parser.add_argument('--seconds', type=float, default=8.0)
    parser.add_argument('--rate', type=float, default=10.0)
    parser.add_argument('--map-every', type=float, default=3.0)
    args = parser.parse_args(argv)
    period = 1.0 / args.rate
    print(f'{args.size} x {args.size} map every {args.map_every} s, cycle at {args.rate} Hz '
          f'({period * 1e3:.0f} ms), {args.seconds} s per run')
    print('| run | cycle period p50 / p95 / max [ms] | max / baseline max | cycles > 1.5 '
          'periods | odom callback max [ms] | map callback mean [ms] |')
    print('|---|---|---|---|---|---|')
    base = None
    for how in ('no map', 'worker', 'locked'):
        periods, odom, maps = run(how, args.size, args.seconds, args.rate, args.map_every)
        p50, p95, worst = np.percentile(periods, [50, 95, 100]) * 1e3
        base = worst if base is None else base
        late = float(np.mean(periods > 1.5 * period))
        map_ms = f'{maps.mean() * 1e3:.1f}' if len(maps) else '-'
        print(f'| {how} | {p50:.0f} / {p95:.0f} / {worst:.0f} | {worst / base:.2f} | '
              f'{late:.0%} | {odom.max() * 1e3:.0f} | {map_ms} |', flush=True)


if __name__ == '__main__':
    main()
