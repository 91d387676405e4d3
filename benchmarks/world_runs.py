#!/usr/bin/env python3
"""
Scenario benchmark: every built-in world, both modes, in process, with a T* certificate.

The loop is mpc_node's own logic (:class:`navigator.Navigator`: state machine, goal
tolerance, soft-hold, clamp) driving the simulator, with a_star_node's own policy
(:class:`replanner.Replanner`: every ``replan_rate_hz`` and at once when lidar points block
the path). No DDS, no wall clock: time is the simulator's, so runs are deterministic.

Per run it prints the time to goal T, T* (the minimum time along the run's first A* path
under the same model and limits, :mod:`time_optimal`), T / T*, the contour error
(ground truth: the robot's distance to the current A* path) RMS and max, the minimum
clearance (robot disc to the nearest obstacle), collisions, solve ms p50/p95 and failures.
Solve times are wall-clock, quoted with the tracking MPC's p50 as the in-run baseline.

Worlds with moving discs (people) also report the least clearance to a person, the run
of the same world without its people (``T/T0``: time against that run) and how long the
robot was YIELDING. ``--prediction off`` turns the moving-obstacle tracking (and so the
YIELD behaviour) off: every lidar point is a static barrier point.

    python benchmarks/world_runs.py [--worlds office u_turn] [--modes contouring]
                                     [--backend acados] [--prediction on off]
"""

import argparse
import copy
import dataclasses
import json
import math
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from a_star_mpc_planner.planning.a_star import plan_path, PlannerConfig  # noqa: E402
from a_star_mpc_planner.planning.costmap import Costmap, CostmapConfig  # noqa: E402
from a_star_mpc_planner.common.geometry import distance_to_polyline  # noqa: E402
from a_star_mpc_planner.common.param_fields import (  # noqa: E402
    field_value, param_specs, replace_fields)
from a_star_mpc_planner.simulation.worlds import builtin_world_names, load_world, resolve_world  # noqa
from a_star_mpc_planner.mpc_tracker import MPCConfig  # noqa: E402
from a_star_mpc_planner.mpcc_tracker import MPCCConfig  # noqa: E402
from a_star_mpc_planner.control.mpc_node_config import MPCNodeConfig  # noqa: E402
from a_star_mpc_planner.control.navigator import Navigator, NavState  # noqa: E402
from a_star_mpc_planner.planning.replanner import Replanner  # noqa: E402
from a_star_mpc_planner.simulation.simulator import SimConfig, Simulator  # noqa: E402
from a_star_mpc_planner.simulation.time_optimal import solve_time_optimal, TimeOptimalConfig  # noqa
from a_star_mpc_planner.control.mpc.backends.interface import SOLVER_BACKENDS  # noqa: E402
from a_star_mpc_planner.control.mpc.lag_model import hold_command_positions  # noqa: E402
from a_star_mpc_planner.control.mpc.obstacles import (  # noqa: E402
    CLEARANCE_TOLERANCE_M, clearance_shortfall)


def static_obstacle_points(world, resolution):
    """Rasterised boundary points of the world's non-moving discs (appearing ones too)."""
    points = []
    for spec in world.obstacles:
        if spec.is_person:
            continue
        n = max(8, int(2.0 * math.pi * spec.radius / (0.5 * resolution)))
        ang = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
        for r in np.arange(spec.radius, 0.0, -0.5 * resolution):
            points.append(spec.waypoints[0] + r * np.column_stack([np.cos(ang), np.sin(ang)]))
    return np.vstack(points) if points else np.zeros((0, 2))


def certificate(world, costmap_cfg, goal_tolerance, controller_cfg):
    """
    T* along the A* path planned knowing every non-moving obstacle from the start.

    Returns (T*_box, T*_face, the plan): T*_box under the body-frame limits as they are,
    T*_face with the speed norm capped at vx_max, so that crabbing buys no time (the
    certificate of a robot that walks facing where it goes).
    """
    base = Costmap.from_occupancy(world.map.data, world.map.resolution, world.map.origin_xy,
                                  costmap_cfg)
    known = base.with_points(static_obstacle_points(world, world.map.resolution))
    plan = plan_path(known, world.start[:2], world.goal[:2], PlannerConfig())
    if not plan.success:
        return None, None, plan
    cfg = TimeOptimalConfig.from_controller(controller_cfg, goal_tolerance_m=goal_tolerance)
    start = [world.start[0], world.start[1], world.start[2], 0.0, 0.0, 0.0]
    facing = TimeOptimalConfig.from_controller(controller_cfg, goal_tolerance_m=goal_tolerance,
                                               max_speed=controller_cfg.vx_max)
    return (solve_time_optimal(plan.path, start_state=start, config=cfg),
            solve_time_optimal(plan.path, start_state=start, config=facing), plan)


def is_person(spec) -> bool:
    """Tell whether a world obstacle is a person (a walking disc or a timed track)."""
    return spec.is_person


def without_people(world):
    """Return the world with its moving discs removed (the T0 baseline of a people world)."""
    return dataclasses.replace(world, obstacles=[o for o in world.obstacles
                                                 if not is_person(o)])


class ClosedLoop:
    """
    mpc_node's Navigator, a_star_node's Replanner and the Simulator, fed as the nodes are.

    :meth:`feed` gives one control period's inputs (odometry, lidar at 10 Hz, the replan,
    the path) through the ``send_*`` methods, which a fault injector overrides;
    :meth:`step` applies a command for ``dt`` of simulated time.
    """

    LIDAR_PERIOD_S = 0.1

    def __init__(self, world, mode, tracker_cfgs, node_cfg, sim_cfg, costmap_cfg):
        # the simulator waits for each solve: the delay to compensate is the odometry's age
        self.navigator = Navigator(replace_fields(
            node_cfg, {'mpc_mode': mode, 'delay.delay_includes_solve_time': False}),
            tracker_cfgs)
        self.navigator.controller()    # built before the loop, as mpc_node does at start-up
        self.navigator.on_static_map(world.map.occupied_mask(), world.map.origin_xy,
                                     world.map.resolution)
        self.navigator.wait_static_map(60.0)     # as a map latched before the start
        self.sim = Simulator(sim_cfg, world=world)
        self.odom_latency_s = sim_cfg.odom_latency_s
        self.replanner = Replanner()
        self.replanner.on_map(Costmap.from_occupancy(world.map.data, world.map.resolution,
                                                     world.map.origin_xy, costmap_cfg))
        self.replanner.on_goal(world.goal[:2])
        self.period = 1.0 / node_cfg.mpc_rate_hz
        self.navigator.on_goal(0.0, *world.goal, frame_id='map')
        self.last_scan = -math.inf
        self.last_hits = np.zeros((0, 2))
        self.last_hits_on_walkers = np.zeros(0, dtype=bool)   # by the simulator's truth
        self.replans = self.blocked_replans = 0

    def send_odometry(self, now, odometry):
        """Give the odometry to both nodes."""
        self.navigator.on_odom(now, odometry, 'map', 'base_link',   # stamped when measured
                               measured_at=now - self.odom_latency_s)
        self.replanner.on_pose(odometry[:2])

    def send_scan(self, now, hits):
        """Give the lidar hits to both nodes."""
        self.last_hits = np.asarray(hits, dtype=float).reshape(-1, 2)
        self.navigator.on_obstacles(now, hits, 'map')
        self.replanner.on_obstacles(now, hits)

    def send_path(self, now, path):
        """Give the planner's path to the navigator."""
        self.navigator.on_path(now, path, 'map')

    def feed(self, now):
        """Feed one control period's inputs; return the planner's path."""
        self.send_odometry(now, self.sim.odometry())
        if now - self.last_scan >= self.LIDAR_PERIOD_S - 1e-9:
            self.last_scan = now
            self.send_scan(now, self.sim.scan().hits_xy)
            self.last_hits_on_walkers = on_walkers(self.sim, self.last_hits)
        outcome = self.replanner.update(now)
        if outcome is not None and outcome.planned:
            self.replans += 1
            self.blocked_replans += int(outcome.trigger == 'obstacle on the path')
        path = self.replanner.path
        self.send_path(now, path)
        return path

    def step(self, command, dt=None):
        """Drive the simulator with ``command`` for ``dt`` (default: one period)."""
        self.sim.set_command(*command)
        self.sim.step(self.period if dt is None else dt)


def run(world, mode, tracker_cfgs, node_cfg, sim_cfg, costmap_cfg, timeout_s,
        observe=None):
    """
    One closed-loop run; returns its figures and trajectory.

    ``observe(sim, path)``, when given, is called after every control period's step.
    """
    loop = ClosedLoop(world, mode, tracker_cfgs, node_cfg, sim_cfg, costmap_cfg)
    sim, navigator = loop.sim, loop.navigator
    people = {f'obstacle {i}' for i, spec in enumerate(world.obstacles) if is_person(spec)}
    people_clearance, yielding_s, penetrations = math.inf, 0.0, np.zeros(2, dtype=int)
    errors, clearances, solve_ms, states, speeds, crab = [], [], [], [], [], []
    reached_at = None
    while sim.time_s < timeout_s:
        now = sim.time_s
        path = loop.feed(now)
        out = navigator.cycle(now)
        if out.result is not None:
            solve_ms.append(out.result.solve_time_ms)
        if out.prediction is not None:      # an accepted plan: through what the lidar saw?
            penetrations += np.array(accepted_penetration(
                out, sim.state, loop.last_hits[~loop.last_hits_on_walkers],
                navigator.controller().config))
        if out.state == NavState.GOAL_REACHED:
            reached_at = now
            break
        if len(path):
            errors.append(distance_to_polyline(sim.state[:2], path))
        yielding_s += loop.period if out.state == NavState.YIELDING else 0.0
        loop.step(out.command)
        if observe is not None:
            observe(sim, path)
        clearances.append(sim.clearance())
        people_clearance = min([people_clearance] + [g for g, what in sim.clearances()
                                                     if what in people])
        states.append(sim.state.copy())
        speeds.append(float(np.hypot(*sim.state[3:5])))
        if speeds[-1] > 0.1:   # crab angle: body-frame velocity direction vs the heading
            crab.append(abs(math.degrees(math.atan2(sim.state[4], sim.state[3]))))
    errors = np.array(errors) if errors else np.array([np.nan])
    return {
        'world': world.name, 'mode': mode,
        'reached': reached_at is not None,
        'time_to_goal_s': reached_at if reached_at is not None else float('nan'),
        'contour_rms_m': float(np.sqrt(np.nanmean(errors ** 2))),
        'contour_max_m': float(np.nanmax(errors)),
        'min_clearance_m': float(min(clearances)) if clearances else float('nan'),
        'collisions': len(sim.collisions),
        'solve_ms_p50': float(np.percentile(solve_ms, 50)) if solve_ms else float('nan'),
        'solve_ms_p95': float(np.percentile(solve_ms, 95)) if solve_ms else float('nan'),
        'solve_failures': navigator.counters['solve_failures'],
        'solves': navigator.counters['solves'],
        'replans': loop.replans,
        'blocked_replans': loop.blocked_replans,
        'obstacles_appeared': sum(1 for o in sim.obstacles if o.visible
                                  and o.spec.appear_within_m + o.spec.appear_time_s > 0.0),
        'max_speed': max(speeds) if speeds else 0.0,
        'crab_mean_deg': float(np.mean(crab)) if crab else 0.0,
        'people': len(people),
        'people_clearance_m': people_clearance,
        'people_collisions': sum(1 for c in sim.collisions if c.what in people),
        'yielding_s': yielding_s,
        'accepted_penetrations_1_5s': int(penetrations[0]),   # plans within 1.5 s, all
        'accepted_penetrations': int(penetrations[1]),
        'monitor_interventions': navigator.counters['monitor_interventions'],
    }


def on_walkers(sim, hits, margin_m=0.05):
    """Tell which lidar hits (M, 2) are on a person walking now, by the simulator's truth."""
    on = np.zeros(len(hits), dtype=bool)
    for person in (o for o in sim.obstacles if o.visible and o.spec.is_person):
        ghost = copy.copy(person)                 # update() rebinds its xy and visible
        ghost.update(sim.time_s + 0.1, sim.state[:2])
        if not ghost.visible or np.hypot(*(ghost.xy - person.xy)) > 0.01:
            on |= np.hypot(*(hits - person.xy).T) <= person.spec.radius + margin_m
    return on


def accepted_penetration(out, state, hits, cfg, near_s=1.5):
    """
    Whether an accepted plan comes inside ``obs_r`` - 2 cm of the lidar's hits or discs.

    Returns (within its first ``near_s`` seconds, anywhere on its horizon), 0 or 1 each.
    Measured here, as :func:`~.obstacles.clearance_shortfall` does (an obstacle already
    inside may only be moved away from), from the true state, against the people's
    predicted discs of the solve and every hit within 6 m but those on a person walking
    (:func:`on_walkers`: they move on, in the discs): the solver itself gets only
    ``mpc_max_obs_constraints`` of the hits (the nearest per sector), so a plan may pass a
    far hit it never had at the end of its horizon.
    """
    stages = len(out.prediction)
    brake = hold_command_positions(state, np.zeros((1, 3)), stages - 1, cfg.dt,
                                   cfg.tau_v, cfg.tau_w)[0]
    discs = out.moving_predictions
    discs = (np.zeros((stages, 0, 3)) if discs is None or not len(discs)
             else np.asarray(discs)[:, :stages].transpose(1, 0, 2))
    hits = hits[np.hypot(*(hits - state[:2]).T) < 6.0] if len(hits) else hits
    near = int(round(near_s / cfg.dt)) + 1
    return tuple(int(clearance_shortfall(out.prediction[:k, :2], brake[:k], hits, discs[:k],
                                         cfg.obs_r)[0] > CLEARANCE_TOLERANCE_M)
                 for k in (near, stages))


def main(argv=None):
    """Run the benchmark and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--worlds', nargs='*', default=None, help='default: every world')
    parser.add_argument('--modes', nargs='*', default=['contouring', 'tracking'])
    parser.add_argument('--timeout', type=float, default=90.0, help='sim seconds per run')
    parser.add_argument('--json', default='', help='also write the rows to this file')
    parser.add_argument('--set', nargs='*', default=[], metavar='GROUP.FIELD=VALUE',
                        help='override a config field, GROUP one of contouring, tracking, '
                             'sim, node; FIELD a field or a parameter name (e.g. '
                             'contouring.Q_yaw_align=0, node.moving_max_inflation_m=0.5)')
    parser.add_argument('--no-certificate', action='store_true', help='skip T*')
    parser.add_argument('--backend', default='', choices=('',) + SOLVER_BACKENDS,
                        help='both controllers\' mpc_backend (default: the dataclass default)')
    parser.add_argument('--prediction', nargs='*', default=['on'], choices=['on', 'off'],
                        help='moving-obstacle prediction (and YIELD) on, off, or both')
    args = parser.parse_args(argv)
    worlds = args.worlds or builtin_world_names()
    configs = {'contouring': MPCCConfig(), 'tracking': MPCConfig(), 'sim': SimConfig(),
               'node': MPCNodeConfig()}
    for item in args.set:
        configs = apply_override(configs, item, parser)
    if args.backend:
        configs.update({mode: dataclasses.replace(configs[mode], backend=args.backend)
                        for mode in ('contouring', 'tracking')})
    tracker_cfgs = {mode: configs[mode] for mode in ('contouring', 'tracking')}
    print(f'mpc_backend: {tracker_cfgs["contouring"].backend}', flush=True)
    node_cfg, sim_cfg, costmap_cfg = configs['node'], configs['sim'], CostmapConfig()
    if (sim_cfg.tau_v, sim_cfg.tau_w) != (tracker_cfgs['contouring'].tau_v,
                                          tracker_cfgs['contouring'].tau_w):
        print('note: simulator lag constants differ from the controllers\' model')
    rows = []
    for name in worlds:
        world = load_world(resolve_world(name))
        t0 = time.perf_counter()
        if args.no_certificate:
            cert, cert_facing, plan = None, None, None
        else:
            cert, cert_facing, plan = certificate(world, costmap_cfg,
                                                  node_cfg.goal_xy_tolerance,
                                                  tracker_cfgs['contouring'])
        t_star = cert.t_star if cert is not None and cert.success else float('nan')
        t_face = (cert_facing.t_star if cert_facing is not None and cert_facing.success
                  else float('nan'))
        if plan is not None:
            print(f'{name}: A* path {plan.length_m:.2f} m, T*_box = {t_star:.2f} s, T*_face '
                  f'{t_face:.2f} s ({time.perf_counter() - t0:.1f} s to solve)',
                  flush=True)
        else:
            print(f'{name}:', flush=True)
        has_people = any(is_person(spec) for spec in world.obstacles)
        for mode, prediction in ((m, p) for m in args.modes for p in args.prediction):
            t0 = time.perf_counter()
            if has_people and prediction == args.prediction[0]:
                alone = run(without_people(world), mode, tracker_cfgs, node_cfg, sim_cfg,
                            costmap_cfg, args.timeout)
            cfg = replace_fields(node_cfg,
                                 {'people.predict_moving_obstacles': prediction == 'on'})
            row = run(world, mode, tracker_cfgs, cfg, sim_cfg, costmap_cfg, args.timeout)
            row['prediction'] = prediction
            row['t_no_people_s'] = alone['time_to_goal_s'] if has_people else float('nan')
            row['t_star_s'] = t_star
            row['t_over_t_star'] = row['time_to_goal_s'] / t_star
            row['t_star_face_s'] = t_face
            row['wall_s'] = time.perf_counter() - t0
            rows.append(row)
            print(f'  {mode:<10} prediction {prediction:<3} T = {row["time_to_goal_s"]:.2f} s  '
                  f'T/T* = '
                  f'{row["t_over_t_star"]:.3f}  replans {row["replans"]} '
                  f'({row["blocked_replans"]} for a blocking obstacle; '
                  f'{row["obstacles_appeared"]} appeared)  ({row["wall_s"]:.1f} s wall)',
                  flush=True)
    print_table(rows)
    if args.json:
        with open(args.json, 'w') as f:
            json.dump(rows, f, indent=2)
    return 0


def apply_override(configs, item, parser):
    """
    Return ``configs`` with one ``GROUP.FIELD=VALUE`` override applied (typed as the field).

    FIELD is a field of the group's config (dotted into a stage's: ``node.yielding.gain``)
    or a parameter's ROS name without the controllers' prefix: ``node.yield_clearance_m``
    sets ``yielding.clearance_m``, ``contouring.Q_yaw_align`` the field of that name.
    """
    try:
        key, text = item.split('=', 1)
        group, name = key.split('.', 1)
        config = configs[group]
        by_name = {spec.name: spec.field_name for spec in param_specs(type(config))}
        path = by_name.get(name, name)
        current = field_value(config, path)
    except (ValueError, KeyError, AttributeError):
        parser.error(f'--set {item!r}: expected GROUP.FIELD=VALUE with a known group and field')
    kind = type(current)
    value = (text.lower() in ('1', 'true', 'yes')) if kind is bool else kind(text)
    return {**configs, group: replace_fields(config, {path: value})}


def print_table(rows):
    """Print the per-run table, the mode comparison and the in-run solve-time baseline."""
    head = (f'{"world":<19}{"mode":<11}{"goal":>5}{"T [s]":>8}{"T* [s]":>8}{"T/T*":>7}'
            f'{"T/T*f":>7}{"e_c rms":>9}{"e_c max":>9}{"min clr":>9}{"coll":>5}{"p50 ms":>8}'
            f'{"p95 ms":>8}{"fail":>6}{"crab°":>7}')
    print('\n' + head + '\n' + '-' * len(head))
    print('(T*: T*_box, the body-frame limits as they are; T/T*f: against T*_face, the speed '
          'norm capped at vx_max; crab°: mean angle between heading and direction of travel '
          'while moving)')
    for r in rows:
        print(f'{r["world"]:<19}{r["mode"]:<11}{"yes" if r["reached"] else "NO":>5}'
              f'{r["time_to_goal_s"]:>8.2f}{r["t_star_s"]:>8.2f}{r["t_over_t_star"]:>7.3f}'
              f'{r["time_to_goal_s"] / r["t_star_face_s"]:>7.3f}'
              f'{r["contour_rms_m"]:>9.3f}{r["contour_max_m"]:>9.3f}'
              f'{r["min_clearance_m"]:>9.3f}{r["collisions"]:>5d}{r["solve_ms_p50"]:>8.1f}'
              f'{r["solve_ms_p95"]:>8.1f}{r["solve_failures"]:>6d}{r["crab_mean_deg"]:>7.1f}')
    print_people_table([r for r in rows if r['people']])
    by = {(r['world'], r['mode']): r for r in rows if r['prediction'] == rows[0]['prediction']}
    pairs = [(w, by[(w, 'contouring')], by[(w, 'tracking')]) for w, m in by
             if m == 'contouring' and (w, 'tracking') in by]
    if pairs:
        print('\ncontouring vs tracking (time to goal; tracking v_ref = '
              f'{MPCConfig().v_ref:.2f}, vx_max = {MPCConfig().vx_max:.2f}):')
        for w, c, t in pairs:
            gain = 1.0 - c['time_to_goal_s'] / t['time_to_goal_s']
            print(f'  {w:<19} {c["time_to_goal_s"]:6.2f} s vs {t["time_to_goal_s"]:6.2f} s: '
                  f'{100 * gain:5.1f} % faster')
        c50 = np.nanmedian([c['solve_ms_p50'] for _, c, _ in pairs])
        t50 = np.nanmedian([t['solve_ms_p50'] for _, _, t in pairs])
        print(f'solve ms p50 (median over worlds): contouring {c50:.1f}, tracking {t50:.1f} '
              f'(baseline) -> ratio {c50 / t50:.2f}')


def print_people_table(rows):
    """Print the runs among people: collisions, clearance to people, time against T0."""
    if not rows:
        return
    head = (f'{"world":<19}{"mode":<11}{"pred":>5}{"goal":>5}{"T [s]":>8}{"T0 [s]":>8}'
            f'{"T/T0":>7}{"ppl clr":>9}{"ppl coll":>9}{"coll":>5}{"yield s":>8}')
    print('\namong people (T0: the same world without its people; ppl clr: least gap '
          'between the robot disc and a person)\n' + head + '\n' + '-' * len(head))
    for r in rows:
        print(f'{r["world"]:<19}{r["mode"]:<11}{r["prediction"]:>5}'
              f'{"yes" if r["reached"] else "NO":>5}{r["time_to_goal_s"]:>8.2f}'
              f'{r["t_no_people_s"]:>8.2f}{r["time_to_goal_s"] / r["t_no_people_s"]:>7.3f}'
              f'{r["people_clearance_m"]:>9.3f}{r["people_collisions"]:>9d}'
              f'{r["collisions"]:>5d}{r["yielding_s"]:>8.1f}')


if __name__ == '__main__':
    sys.exit(main())
