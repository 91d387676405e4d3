#!/usr/bin/env python3
"""
Check that a change to the controllers' Python leaves their solutions unchanged.

Runs fixed closed loops (both controllers, both backends, the S-curve with obstacles and a
corner path, plus one goal-heading run) and saves every solve's commands, predictions,
cost terms and figures; ``--against`` a saved file prints the largest difference per
field and fails when a command differs by more than ``--tol``.

    python benchmarks/same_solutions.py --save /tmp/before.npz      # on the old code
    python benchmarks/same_solutions.py --against /tmp/before.npz   # on the new code
"""

import argparse
import math
import os
import sys

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path[:0] = [ROOT, os.path.join(ROOT, 'benchmarks')]

from a_star_mpc_planner.mpc_tracker import MPCConfig, MPCTracker  # noqa: E402
from a_star_mpc_planner.mpcc_tracker import MPCCConfig, MPCCTracker  # noqa: E402
from bench_controllers import s_curve  # noqa: E402
from a_star_mpc_planner.simulation.closed_loop import closed_loop  # noqa: E402


def corner_path():
    """Return an L-shaped path: 2.5 m straight, a 90 degree turn, 2.5 m up."""
    return np.vstack([np.column_stack([np.linspace(0, 2.5, 26), np.zeros(26)]),
                      np.column_stack([np.full(25, 2.5), np.linspace(0.1, 2.5, 25)])])


def runs(steps):
    """Yield (name, closed-loop run) for every fixed case."""
    s_path, s_obstacles = s_curve()
    corner = corner_path()
    for backend in ('acados', 'fatrop'):
        for tracker_name, make in (('mpcc', lambda b: MPCCTracker(MPCCConfig(backend=b))),
                                   ('mpc', lambda b: MPCTracker(MPCConfig(backend=b)))):
            controller = make(backend)
            for case, path, obstacles, goal in (('s_curve', s_path, s_obstacles, None),
                                                ('corner', corner, None, math.pi / 2)):
                controller.reset()
                yaw = math.atan2(path[1, 1] - path[0, 1], path[1, 0] - path[0, 0])
                start = [path[0, 0], path[0, 1], yaw, 0.0, 0.0, 0.0]
                run = closed_loop(controller, start, path, obstacles, steps=steps,
                                  goal_yaw=goal, goal_yaw_weight=0.0 if goal is None else 20.0)
                yield f'{backend}_{tracker_name}_{case}', controller.solver_summary, run


def figures(run) -> dict:
    """Return the numbers of every solve of a run, stacked."""
    res = run.results
    terms = sorted(res[0].cost_terms)
    return {
        'u0': np.array([r.u_opt[0] for r in res]),
        'u_opt': np.array([r.u_opt for r in res]),
        'x_pred': np.array([r.x_pred for r in res]),
        'cost': np.array([r.cost for r in res]),
        'errors': np.array([[r.progress_m, r.contour_error_m, r.lag_error_m]
                            for r in res]),
        'ref_point': np.array([r.ref_point for r in res]),
        'cost_terms': np.array([[r.cost_terms.get(t, np.nan) for t in terms] for r in res]),
        'success': np.array([r.success for r in res], dtype=float),
        'n_obstacles': np.array([len(r.obstacles_used) for r in res], dtype=float),
        'states': run.states,
    }


def main():
    """Save or compare the fixed closed loops."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    group = ap.add_mutually_exclusive_group(required=True)
    group.add_argument('--save', help='write the figures to this .npz file')
    group.add_argument('--against', help='compare with the figures in this .npz file')
    ap.add_argument('--steps', type=int, default=200, help='closed-loop step cap')
    ap.add_argument('--tol', type=float, default=1e-9, help='max command difference')
    args = ap.parse_args()
    saved = dict(np.load(args.against)) if args.against else {}
    out, worst = {}, 0.0
    for name, solver, run in runs(args.steps):
        for field, value in figures(run).items():
            out[f'{name}.{field}'] = value
        print(f'{name:24s} {solver:28s} {len(run.results):4d} solves', end='')
        if not saved:
            print()
            continue
        diffs = []
        for field in ('u0', 'u_opt', 'x_pred', 'cost', 'cost_terms', 'errors', 'ref_point',
                      'success', 'n_obstacles', 'states'):
            new, old = out[f'{name}.{field}'], saved[f'{name}.{field}']
            if new.shape != old.shape:
                diffs.append(f'{field} shape {old.shape} -> {new.shape}')
                worst = math.inf
                continue
            diff = float(np.max(np.abs(new - old), initial=0.0)) if new.size else 0.0
            if field == 'u0':
                worst = max(worst, diff)
            diffs.append(f'{field} {diff:.1e}')
        print('  max |new - old|: ' + ', '.join(diffs))
    if args.save:
        np.savez_compressed(args.save, **out)
        print(f'saved {args.save}')
        return 0
    print(f'largest first-command difference {worst:.2e} (tolerance {args.tol:.0e}): '
          + ('SAME' if worst <= args.tol else 'DIFFERENT'))
    return 0 if worst <= args.tol else 1


if __name__ == '__main__':
    sys.exit(main())
