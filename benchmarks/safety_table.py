#!/usr/bin/env python3
"""
Safety table (issue 20): what the collision monitor does, per kind of scene and backend.

Two kinds of scene, each with both backends (acados, fatrop), both modes (contouring,
tracking) and the collision monitor on, then off:

- **random scenes** (:mod:`~a_star_mpc_planner.simulation.random_scenes`, seeded): a 5 m
  local path, 1-3 obstacle points on or beside it, a start speed of 0 to vx_max and 1-8
  people crossing with exact predictions. The controller solves, the node's command rule
  makes the command, :class:`~a_star_mpc_planner.control.collision_monitor.CollisionMonitor`
  checks it against the points and every person's predicted disc, and the lag plant
  moves; up to ``--scene-seconds`` per scene.
- **the built-in people worlds** (``people_crossing``, ``person_head_on``; ``--worlds``
  for others): ``benchmarks/world_runs.py``'s loop (Navigator, Replanner, Simulator).

Per row: accepted penetrations (accepted plans inside ``mpc_obs_r`` − 2 cm of an obstacle
point or a person's disc, beyond what braking would: measured here, independently of the
controllers' own check, within the plan's first 1.5 s and over its whole horizon; in the
worlds against every lidar hit within 6 m, of which the solver gets only the nearest per
sector), monitor interventions (cycles it scaled or stopped the command),
collisions (robot disc touching an obstacle or a person), least clearance (robot disc edge
to the nearest obstacle or person [m]), and the time to goal with the monitor on against
it off. Most random scenes put a point on the path, which the robot stops short of; their
row gives the summed progress along the paths in ``--scene-seconds`` instead, and the
ratio off / on (above 1: the monitor held the robot back).

    python benchmarks/safety_table.py [--scenes 8] [--backends acados fatrop]
                                [--modes contouring tracking] [--worlds ...]
"""

import argparse
import dataclasses
import math
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))
sys.path.insert(0, HERE)

from a_star_mpc_planner.control.collision_monitor import (  # noqa: E402
    CollisionMonitor, CollisionMonitorConfig)
from a_star_mpc_planner.control.mpc import registry  # noqa: E402
from a_star_mpc_planner.control.mpc.lag_model import hold_command_positions  # noqa: E402
from a_star_mpc_planner.control.mpc.obstacles import (  # noqa: E402
    CLEARANCE_TOLERANCE_M, clearance_shortfall)
from a_star_mpc_planner.control.mpc_node_config import MPCNodeConfig  # noqa: E402
from a_star_mpc_planner.planning.costmap import CostmapConfig  # noqa: E402
from a_star_mpc_planner.simulation.closed_loop import node_command, simulate_step  # noqa
from a_star_mpc_planner.simulation.random_scenes import make_scene, predictions  # noqa
from a_star_mpc_planner.simulation.simulator import SimConfig  # noqa: E402
from a_star_mpc_planner.simulation.worlds import load_world, resolve_world  # noqa: E402
import world_runs  # noqa: E402 (benchmarks/world_runs.py)


def scene_run(controller, node_cfg, scene, seconds):
    """One random scene in closed loop; return its figures."""
    cfg = controller.config
    state, path, points, walkers, radii = scene
    monitor = CollisionMonitor(node_cfg.collision_monitor, node_cfg.robot_radius,
                               node_cfg.mpc_rate_hz)
    controller.reset()
    x = state.copy()
    penetrations, interventions = [0, 0], 0
    near = int(round(node_cfg.collision_monitor.time_s / cfg.dt)) + 1
    least = math.inf
    for k in range(int(round(seconds / cfg.dt))):
        discs = predictions(walkers, radii, k * cfg.dt, cfg.N + 1, cfg.dt)
        result = controller.solve(x, path, points, moving_obstacles=discs)
        if result.success:
            brake = hold_command_positions(x, np.zeros((1, 3)), cfg.N, cfg.dt, cfg.tau_v,
                                           cfg.tau_w)[0]
            for i, k in enumerate((near, cfg.N + 1)):
                short, _ = clearance_shortfall(result.x_pred[:k, :2], brake[:k], points,
                                               discs.transpose(1, 0, 2)[:k], cfg.obs_r)
                penetrations[i] += int(short > CLEARANCE_TOLERANCE_M)
        command = node_command(result, node_cfg.command_rule)
        verdict = monitor.check(command, x, points, discs, cfg.dt, 0.0, cfg.tau_v, cfg.tau_w)
        interventions += int(verdict.action not in ('ok', 'off'))
        x = simulate_step(x, verdict.command, cfg)
        now = predictions(walkers, radii, (k + 1) * cfg.dt, 1, cfg.dt)[:, 0]
        gaps = np.concatenate([np.linalg.norm(points - x[:2], axis=1),
                               np.linalg.norm(now[:, :2] - x[:2], axis=1) - now[:, 2]])
        least = min(least, float(gaps.min()) - node_cfg.robot_radius)
    along = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(path, axis=0).T))])
    progress = float(along[np.argmin(np.hypot(*(path - x[:2]).T))])
    return {'penetrations': penetrations, 'interventions': interventions,
            'collisions': int(least < 0.0), 'least': least, 'progress': progress}


def random_rows(backend, mode, scenes, seconds):
    """Both monitor settings over the seeded scenes; return (on, off) summaries."""
    config = dataclasses.replace(registry.parameter_groups()[mode][0], backend=backend)
    controller = registry.make_controller(mode, config)
    out = []
    for monitor in (True, False):
        node_cfg = MPCNodeConfig(collision_monitor=CollisionMonitorConfig(enabled=monitor))
        rng = np.random.default_rng(2026)
        out.append([scene_run(controller, node_cfg, make_scene(rng, config.vx_max), seconds)
                    for _ in range(scenes)])
    return out


def summary(on, off):
    """Sum the scene figures; progress along the paths on against off (points block them)."""
    p_on, p_off = sum(r['progress'] for r in on), sum(r['progress'] for r in off)
    return {'penetrations': '{} / {}'.format(*np.sum([r['penetrations'] for r in on], axis=0)),
            'interventions': sum(r['interventions'] for r in on),
            'collisions': sum(r['collisions'] for r in on),
            'collisions_off': sum(r['collisions'] for r in off),
            'least': min(r['least'] for r in on), 'least_off': min(r['least'] for r in off),
            'time': f'progress {p_on:.1f} / {p_off:.1f} m',
            'ratio': p_off / p_on if p_on > 0 else math.nan}


def world_row(name, backend, mode, timeout):
    """Run the world with the monitor on, then off, in benchmarks/world_runs.py's loop."""
    world = load_world(resolve_world(name))
    controllers = {m: dataclasses.replace(c, backend=backend)
                   for m, (c, _) in registry.parameter_groups().items()}
    runs = [world_runs.run(world, mode, controllers,
                           MPCNodeConfig(collision_monitor=CollisionMonitorConfig(enabled=on)),
                           SimConfig(), CostmapConfig(), timeout) for on in (True, False)]
    on, off = runs

    def least(run):
        return min(run['min_clearance_m'], run['people_clearance_m'])
    return {'penetrations': f"{on['accepted_penetrations_1_5s']} / {on['accepted_penetrations']}",
            'interventions': on['monitor_interventions'],
            'collisions': on['collisions'], 'collisions_off': off['collisions'],
            'least': least(on), 'least_off': least(off),
            'time': f'{on["time_to_goal_s"]:.1f} / {off["time_to_goal_s"]:.1f} s',
            'ratio': on['time_to_goal_s'] / off['time_to_goal_s']}


def main(argv=None):
    """Print the safety table."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--scenes', type=int, default=8)
    parser.add_argument('--scene-seconds', type=float, default=16.0)
    parser.add_argument('--backends', nargs='*', default=['acados', 'fatrop'])
    parser.add_argument('--modes', nargs='*', default=['contouring', 'tracking'])
    parser.add_argument('--worlds', nargs='*', default=['people_crossing', 'person_head_on'])
    parser.add_argument('--timeout', type=float, default=90.0, help='sim seconds per world')
    args = parser.parse_args(argv)
    print(f'command_rule {MPCNodeConfig().command_rule}; {args.scenes} random scenes '
          f'(seed 2026) of up to {args.scene_seconds} s; worlds: {", ".join(args.worlds)}')
    print('| scenes | backend | mode | accepted penetrations (1.5 s / horizon) | '
          'monitor interventions | '
          'collisions (monitor off) | least clearance [m] (off) | time to goal on / off | '
          'on / off |')
    print('|---|---|---|---|---|---|---|---|---|')
    for backend in args.backends:
        for mode in args.modes:
            rows = [(f'random x{args.scenes}',
                     summary(*random_rows(backend, mode, args.scenes, args.scene_seconds)))]
            rows += [(name, world_row(name, backend, mode, args.timeout))
                     for name in args.worlds]
            for scenes, r in rows:
                print(f'| {scenes} | {backend} | {mode} | {r["penetrations"]} | '
                      f'{r["interventions"]} | {r["collisions"]} ({r["collisions_off"]}) | '
                      f'{r["least"]:.3f} ({r["least_off"]:.3f}) | {r["time"]} | '
                      f'{r["ratio"]:.3f} |', flush=True)


if __name__ == '__main__':
    main()
