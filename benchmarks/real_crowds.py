#!/usr/bin/env python3
"""
Real-pedestrian benchmark: recorded crowds replayed, the robot crossing each, both modes.

The scenes are the recorded windows of ``benchmarks/real_crowds`` (README.md there:
sources, licence, conversion), built into worlds by :mod:`simulation.recorded_crowds`:
the robot crosses each along the people's main walking direction, 2 m inside the area
they use; the people are replayed and do not react. The loop is ``benchmarks/crowds.py``'s
(``world_runs.py``'s closed loop, simulated time): each scene is driven without its people
for T0, then among them for up to 3 x T0.

Per run: the goal within 3 x T0, contacts robot-at-fault and person-at-fault (a contact
counts only with a person there for ``--min-seen`` s, 1 s by default), whether the run
had no contact at all, the least distance to a person while the robot moves, T/T0; then
each contact: who (the person's index in the world), when, how long the person had been
there and how far off they came (edge to edge), the robot's speed and who closed in on
whom (``crowd_metrics.Contact``). The totals end with the quartiles of how far off the
counted contacts' people came.

    python benchmarks/real_crowds.py [--scenes juelich_uni_corr] [--modes tracking]
                                     [--scenes-dir DIR] [--set node.yield_clearance_m=0.15]
                                     [--json out.json]
"""

import argparse
import json
import math
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from crowds import (add_override_argument, baseline, crowd_run, format_row, HEAD,  # noqa: E402
                    overridden_configs)
from a_star_mpc_planner.simulation.recorded_crowds import (  # noqa: E402
    read_scenes, recorded_world, scenes_dir)

MIN_SEEN_S = 1.0


def contact_lines(row):
    """Return one line per contact of a run."""
    return [f'    contact: person {c["person"]:>3d} at {c["time_s"]:6.1f} s, there '
            f'{c["seen_s"]:5.1f} s (came {c["came_gap_m"]:.2f} m off), robot '
            f'{c["robot_speed_mps"]:.2f} m/s '
            f'(closing {c["robot_closing_mps"]:+.2f}), person closing '
            f'{c["person_closing_mps"]:+.2f} m/s: '
            f'{"robot-at-fault" if c["robot_at_fault"] else "person-at-fault"}, '
            f'{c["mover"]} moved in{"" if c["counted"] else " (not counted: there < min seen)"}'
            for c in row['contacts']]


def summary(rows):
    """Return the totals of ``rows`` as lines against the targets."""
    if not rows:
        return []
    reached = sum(1 for r in rows if r['goal_reached'])
    robot = sum(r['robot_at_fault_collisions'] for r in rows)
    person = sum(r['person_at_fault_collisions'] for r in rows)
    with_person = sum(1 for r in rows if r['person_at_fault_collisions'])
    clean = sum(1 for r in rows if r['robot_at_fault_collisions']
                + r['person_at_fault_collisions'] == 0)
    moving = [r['least_person_distance_moving_m'] for r in rows
              if r['least_person_distance_moving_m'] is not None]
    ratios = [r['time_ratio'] for r in rows if r['time_ratio'] is not None]
    came = [c['came_gap_m'] for r in rows for c in r['contacts'] if c['counted']]
    return [f'  goal within 3 x T0            {reached} / {len(rows)}',
            f'  robot-at-fault contacts       {robot}',
            f'  person-at-fault contacts      {person}, in {with_person} runs',
            f'  runs with no contact at all   {clean} / {len(rows)}',
            f'  least distance while moving   {min(moving, default=math.inf):.3f} m',
            f'  worst T/T0                    {max(ratios, default=math.nan):.2f}',
            f'  counted contacts\' person came  {quartiles(came)} m off (quartiles)']


def quartiles(values) -> str:
    """Return the quartiles of ``values`` as 'q1 / median / q3' ('-' when empty)."""
    if not values:
        return '-'
    return ' / '.join(f'{q:.2f}' for q in np.percentile(values, [25, 50, 75]))


def main(argv=None):
    """Run the benchmark and print the runs, their contacts and the totals."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--scenes-dir', default=scenes_dir(),
                        help='a folder with scenes.yaml and its rows files')
    parser.add_argument('--scenes', nargs='*', default=None, help='default: every scene')
    parser.add_argument('--modes', nargs='*', default=['contouring', 'tracking'])
    parser.add_argument('--min-seen', type=float, default=MIN_SEEN_S,
                        help='a contact counts only with a person there this long [s]')
    parser.add_argument('--baseline-timeout', type=float, default=120.0,
                        help='sim seconds for a run without people')
    parser.add_argument('--json', default='', help='also write the rows to this file')
    add_override_argument(parser)
    args = parser.parse_args(argv)
    configs = overridden_configs(args.set, parser)
    rows = []
    for name in args.scenes or sorted(read_scenes(args.scenes_dir)):
        world = recorded_world(name, args.scenes_dir)
        print(f'{name}: {world.description}; {len(world.obstacles)} tracks, start '
              f'({world.start[0]:.2f}, {world.start[1]:.2f}), goal ({world.goal[0]:.2f}, '
              f'{world.goal[1]:.2f})', flush=True)
        for mode in args.modes:
            started = time.perf_counter()
            t0 = baseline(world, mode, configs, args.baseline_timeout)
            row = crowd_run(world, mode, configs, t0, args.min_seen)
            row.update(seed=0, t0_s=t0, wall_s=time.perf_counter() - started)
            rows.append(row)
            print(format_row(row), flush=True)
            print('\n'.join(contact_lines(row)), flush=True)
    print(f'\n(a contact counts with a person there >= {args.min_seen:g} s; coll R / P: '
          'robot-at-fault / person-at-fault; min d: least robot-to-person gap, edge to '
          'edge [m], "mv" while the robot moves; T0: the scene without its people)')
    print(HEAD + '\n' + '-' * len(HEAD))
    for r in rows:
        print(format_row(r))
    for mode in sorted({r['mode'] for r in rows}):
        print(f'{mode}:')
        print('\n'.join(summary([r for r in rows if r['mode'] == mode])))
    print('all runs:')
    print('\n'.join(summary(rows)))
    if args.json:
        with open(args.json, 'w') as f:
            json.dump(rows, f, indent=2)
    return 0


if __name__ == '__main__':
    sys.exit(main())
