#!/usr/bin/env python3
"""
Braking as planned: where the robot stops, against where its plan said it would.

A robot cruising at 0.45 m/s along a straight path meets an obstacle point that appears
on the path ``--ahead`` metres in front of it: it must stop. Each cycle the controller
solves from the simulator's state, and a command rule turns the plan into the command:

- ``post_lag``: ``x_pred[1, 3:6]``, the predicted velocity after one lag step (the spec's
  rule);
- ``u0``: ``u_opt[0, :3]``, the command the model itself gives the lagged base.

The simulator (:class:`~a_star_mpc_planner.simulation.simulator.Simulator`, its lag
integrated in 10 ms steps) then applies the command for one period. Printed per backend,
mode and rule: the stop the first plan after the obstacle appeared predicts (how far the
robot goes on, its least distance to the point), the real stop, and the overshoot (real
less planned). The plan's own model is the simulator's, so any overshoot is the rule's.

    python benchmarks/braking.py [--backends acados fatrop] [--modes contouring tracking]
"""

import argparse
from dataclasses import replace
import math
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from a_star_mpc_planner.control.mpc import registry  # noqa: E402
from a_star_mpc_planner.control.command_sources import command_of  # noqa: E402
from a_star_mpc_planner.simulation.simulator import SimConfig, Simulator  # noqa: E402

SPEED = 0.45


def brake(mode, backend, rule, ahead_m, seconds=6.0):
    """Run one braking scene; return (planned travel, planned gap, real travel, real gap)."""
    config = replace(registry.parameter_groups()[mode][0], backend=backend)
    controller = registry.make_controller(mode, config)
    path = np.column_stack([np.linspace(0.0, 8.0, 81), np.zeros(81)])
    sim = Simulator(SimConfig(physics_dt=0.01, vx_max=0.6, vy_max=0.6))
    sim.state[3] = SPEED                    # cruising
    point = np.array([[ahead_m, 0.0]])
    planned = None
    least = math.inf
    for _ in range(int(round(seconds / config.dt))):
        state = sim.state.copy()
        result = controller.solve(state, path, point)
        if planned is None and result.success:
            x = np.asarray(result.x_pred)
            planned = (float(x[-1, 0]), float(np.min(np.hypot(*(x[:, :2] - point[0]).T))))
        command = command_of(result, rule) if result.success else np.zeros(3)
        sim.set_command(*command)
        for _ in range(10):                 # the real least gap, every 10 ms
            sim.step(config.dt / 10)
            least = min(least, float(np.hypot(*(sim.state[:2] - point[0]))))
        if abs(sim.state[3]) < 1e-3 and abs(sim.state[4]) < 1e-3:
            break
    return planned[0], planned[1], float(sim.state[0]), least


def main(argv=None):
    """Print the braking table."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--backends', nargs='*', default=['acados', 'fatrop'])
    parser.add_argument('--modes', nargs='*', default=['contouring', 'tracking'])
    parser.add_argument('--rules', nargs='*', default=['post_lag', 'u0'])
    parser.add_argument('--ahead', type=float, default=0.9, help='obstacle distance [m]')
    args = parser.parse_args(argv)
    print(f'stop from {SPEED} m/s, obstacle point {args.ahead} m ahead (mpc_obs_r 0.30 m)')
    print('| backend | mode | rule | planned travel [m] | planned least gap [m] | '
          'real travel [m] | real least gap [m] | overshoot [m] |')
    print('|---|---|---|---|---|---|---|---|')
    for backend in args.backends:
        for mode in args.modes:
            for rule in args.rules:
                p_travel, p_gap, travel, gap = brake(mode, backend, rule, args.ahead)
                print(f'| {backend} | {mode} | {rule} | {p_travel:.3f} | {p_gap:.3f} | '
                      f'{travel:.3f} | {gap:.3f} | {travel - p_travel:+.3f} |', flush=True)


if __name__ == '__main__':
    main()
