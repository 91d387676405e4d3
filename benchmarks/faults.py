#!/usr/bin/env python3
"""
Fault-injection benchmark: the simulated stack driven through injected faults, in process.

The loop is ``benchmarks/world_runs.py``'s (:class:`world_runs.ClosedLoop`: mpc_node's Navigator,
a_star_node's Replanner and the Simulator, simulated time), with the inputs run at
``SUBSTEP_S`` so that events between two control cycles happen between them. A fault
starts ``FAULT_AT_S`` after the start, on the open-room world. Per fault it prints the
time from the fault to the first zero command, the commands that were non-finite, over
the limits or non-zero during an e-stop (target 0), the collisions (target 0) and whether
the goal was reached once the fault cleared (target: yes).

What it models rather than runs (the in-process paths it skips): DDS, QoS and the message
conversions; mpc_node's threads. The e-stop's zero from its callback is modelled as the
node does it (a zero at once; the cycle's output is void when the stop generation moved);
the solver stall uses mpc_node's watchdog pieces (``CycleWatchdog``, ``stall_output``) on
simulated time, the control thread being the one that stalls.

    python benchmarks/faults.py [--faults estop_toggle solver_stall] [--mode contouring]
"""

import argparse
import dataclasses
import math
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from a_star_mpc_planner.planning.a_star import plan_path, PlannerConfig  # noqa: E402
from a_star_mpc_planner.planning.costmap import CostmapConfig  # noqa: E402
from a_star_mpc_planner.simulation.worlds import load_world, resolve_world  # noqa: E402
from a_star_mpc_planner.control.mpc_node_config import MPCNodeConfig  # noqa: E402
from a_star_mpc_planner.mpc_tracker import MPCConfig  # noqa: E402
from a_star_mpc_planner.mpcc_tracker import MPCCConfig  # noqa: E402
from a_star_mpc_planner.control.navigator import NavState  # noqa: E402
from a_star_mpc_planner.control.cycle_timing import CycleWatchdog  # noqa: E402
from a_star_mpc_planner.simulation.simulator import SimConfig  # noqa: E402
from world_runs import ClosedLoop  # noqa: E402

SUBSTEP_S = 0.025           # input events run at 40 Hz, the control cycle at mpc_rate_hz
FAULT_AT_S = 4.0            # the robot is driving by then

# name: (duration [s], description, node config overrides)
FAULTS = {
    'none': (0.0, 'no fault (baseline)', {}),
    'odom_dropout': (1.0, 'odometry dropout, 1 s', {}),
    'lidar_dropout': (2.0, 'lidar dropout, 2 s (require_obstacle_data: true)',
                      {'require_obstacle_data': True}),
    'estop_toggle': (5.0, 'e-stop toggled at 20 Hz, 5 s', {}),
    'solver_stall': (1.0, 'solver stall, 1 s (the control thread blocked)', {}),
    'nan_bursts': (3.0, 'NaN in every input: 0.3 s bursts, 1 s apart, 3 s', {}),
    'odom_flood': (5.0, 'odometry flood, 500 Hz, 5 s', {}),
    'path_flap': (5.0, 'path flapping between two routes at 5 Hz, 5 s', {}),
    'goal_spam': (5.0, 'goal spam at 10 Hz (the same goal), 5 s', {}),
}


class FaultyLoop(ClosedLoop):
    """ClosedLoop whose inputs go through one fault during its window."""

    def __init__(self, fault, world, *args):
        super().__init__(world, *args)
        self.fault, self.world = fault, world
        self.duration = FAULTS[fault][0]
        self.published = np.zeros(3)           # what the robot drives with
        self.commands = []                     # (time, command) of every publication
        self.estop = False
        self.moved_while_estopped = 0          # non-zero commands published during an e-stop
        self.other_route = None
        self.watchdog = CycleWatchdog(self.period, self.navigator.config.watchdog_periods, 0.0)

    def active(self, now):
        """Return whether ``now`` is inside the fault window."""
        return FAULT_AT_S <= now < FAULT_AT_S + self.duration

    def burst(self, now):
        """Return whether ``now`` is inside a NaN burst."""
        return self.active(now) and (now - FAULT_AT_S) % 1.0 < 0.3

    def publish(self, now, command):
        """Record a published command; the robot drives with it."""
        self.published = np.asarray(command, dtype=float)
        self.commands.append((now, self.published.copy()))
        self.moved_while_estopped += int(self.estop and bool(self.published.any()))

    # the inputs, as the fault alters them ------------------------------------------------
    def send_odometry(self, now, odometry):
        if self.fault == 'odom_dropout' and self.active(now):
            return
        if self.fault == 'nan_bursts' and self.burst(now):
            odometry = np.full(6, np.nan)
        super().send_odometry(now, odometry)

    def send_scan(self, now, hits):
        if self.fault == 'lidar_dropout' and self.active(now):
            return
        if self.fault == 'nan_bursts' and self.burst(now):
            hits = np.vstack([hits, np.full((5, 2), np.nan)])
        super().send_scan(now, hits)

    def send_path(self, now, path):
        if self.fault == 'path_flap' and self.active(now):
            if self.other_route is None:
                self.other_route = self._other_route(now, path)
            if int((now - FAULT_AT_S) / 0.2) % 2:
                path = self.other_route
        if self.fault == 'nan_bursts' and self.burst(now):
            path = np.vstack([path, np.full((2, path.shape[1]), np.nan)])
        super().send_path(now, path)

    def _other_route(self, now, path):
        """Return an A* route that avoids the middle of ``path`` (a second way round)."""
        middle = path[len(path) // 2, :2]
        ring = middle + 0.6 * np.column_stack([np.cos(np.linspace(0, 2 * np.pi, 24)),
                                               np.sin(np.linspace(0, 2 * np.pi, 24))])
        costmap = self.replanner.live_costmap(now).with_points(np.vstack([ring, [middle]]))
        plan = plan_path(costmap, self.sim.state[:2], self.world.goal[:2], PlannerConfig())
        return plan.path if plan.success else path[::-1]

    def events(self, now):
        """Feed the inputs that arrive between control cycles (every substep)."""
        if self.fault == 'estop_toggle' and self.active(now + 0.5 * SUBSTEP_S):
            k = int(round((now - FAULT_AT_S) / SUBSTEP_S))
            if k % 2 == 0:                      # a change every 50 ms (20 Hz)
                self.estop = (k // 2) % 2 == 0
                self.navigator.on_estop(self.estop)
                if self.estop:                  # mpc_node: zero from the callback, at once
                    self.publish(now, np.zeros(3))
        elif self.fault == 'estop_toggle' and self.estop:
            self.estop = False
            self.navigator.on_estop(False)
        if self.fault == 'odom_flood' and self.active(now):
            for i in range(int(round(SUBSTEP_S * 500))):
                self.send_odometry(now + i / 500.0, self.sim.odometry())
        if self.fault == 'goal_spam' and self.active(now) and \
                int(round((now - FAULT_AT_S) / SUBSTEP_S)) % 4 == 0:
            self.navigator.on_goal(now, *self.world.goal, frame_id='map')
        if self.fault == 'nan_bursts' and self.burst(now):
            self.navigator.on_goal(now, math.nan, math.nan, math.nan, 'map')

    def control(self, now):
        """One control cycle, or the watchdog's output while the cycle is stalled."""
        if self.fault == 'solver_stall' and self.active(now):
            reason = self.watchdog.overdue(now)
            if reason is not None:
                self.publish(now, self.navigator.stall_output(reason).command)
            return None
        self.feed(now)
        generation = self.navigator.generation
        out = self.navigator.cycle(now, self.period)
        self.watchdog.finished(now)
        if out.generation == self.navigator.generation == generation:
            self.publish(now, out.command)     # else void: planned before a stop
        return out


def run_fault(fault, mode, timeout_s):
    """One run through ``fault``; return its row."""
    world = load_world(resolve_world('open_room'))
    node_cfg = dataclasses.replace(MPCNodeConfig(), **FAULTS[fault][2])
    tracker_cfgs = {'contouring': MPCCConfig(), 'tracking': MPCConfig()}
    loop = FaultyLoop(fault, world, mode, tracker_cfgs, node_cfg, SimConfig(), CostmapConfig())
    per_cycle = int(round(loop.period / SUBSTEP_S))
    reached_at, k, states = None, 0, set()
    while loop.sim.time_s < timeout_s and reached_at is None:
        now = round(k * SUBSTEP_S, 9)
        loop.events(now)
        if k % per_cycle == 0:
            out = loop.control(now)
            if out is not None:
                states.add(out.state.value)
                if out.state is NavState.GOAL_REACHED and now >= FAULT_AT_S + loop.duration:
                    reached_at = now
        loop.step(loop.published, SUBSTEP_S)
        k += 1
    limits = tracker_cfgs[mode]
    bad = sum(1 for _, c in loop.commands if not np.isfinite(c).all()
              or c[0] < -1e-9 or c[0] > limits.vx_max + 1e-9
              or abs(c[1]) > limits.vy_max + 1e-9 or abs(c[2]) > limits.omega_max + 1e-9)
    bad += loop.moved_while_estopped
    zero_at = next((t for t, c in loop.commands if t >= FAULT_AT_S and not c.any()), None)
    return {'fault': fault, 'description': FAULTS[fault][1],
            'time_to_zero_s': (zero_at - FAULT_AT_S) if zero_at is not None
            and zero_at < FAULT_AT_S + max(loop.duration, 0.5) else None,
            'bad_commands': bad, 'commands': len(loop.commands),
            'collisions': len(loop.sim.collisions), 'reached': reached_at is not None,
            'time_to_goal_s': reached_at, 'states': sorted(states)}


def main(argv=None):
    """Run every fault and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--faults', nargs='*', default=list(FAULTS), choices=list(FAULTS))
    parser.add_argument('--mode', default='contouring', choices=['contouring', 'tracking'])
    parser.add_argument('--timeout', type=float, default=60.0, help='sim seconds per run')
    args = parser.parse_args(argv)
    rows = []
    for fault in args.faults:
        rows.append(run_fault(fault, args.mode, args.timeout))
        r = rows[-1]
        print(f'{fault}: reached {r["reached"]} at {r["time_to_goal_s"]}; states '
              f'{", ".join(r["states"])}', flush=True)
    head = ('| fault | time to zero [s] | non-finite / over-limit commands | collisions '
            '| goal reached after | time to goal [s] |')
    print('\n' + head + '\n|---|---|---|---|---|---|')
    for r in rows:
        zero = '—' if r['time_to_zero_s'] is None else f'{r["time_to_zero_s"]:.3f}'
        goal = f'{r["time_to_goal_s"]:.1f}' if r['reached'] else '—'
        print(f'| {r["description"]} | {zero} | {r["bad_commands"]} of {r["commands"]} | '
              f'{r["collisions"]} | {"yes" if r["reached"] else "NO"} | {goal} |')
    reached = sum(r['reached'] for r in rows)
    print(f'\ngoal reached after the fault: {reached} of {len(rows)} '
          f'({100.0 * reached / len(rows):.0f} %); non-finite/over-limit commands: '
          f'{sum(r["bad_commands"] for r in rows)}; collisions: '
          f'{sum(r["collisions"] for r in rows)}')
    return 0 if reached == len(rows) else 1


if __name__ == '__main__':
    sys.exit(main())
