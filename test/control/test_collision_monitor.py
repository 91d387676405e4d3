"""
The collision monitor (collision_monitor.py): every command checked, whatever the solver says.

A controller that claims success for a plan straight through an obstacle is stopped before
the base; a person stepping into the way, a silent sensor and more people than the
solver's slots are each caught; the zones and the diagnostics say what happened.
"""

from dataclasses import replace
import math
from types import SimpleNamespace

import numpy as np
import pytest

from a_star_mpc_planner.control.command_sources import straightened
from a_star_mpc_planner.control.yielding import YieldStep
from a_star_mpc_planner.control.collision_monitor import (
    CollisionMonitor, monitor_values, people_discs)
from a_star_mpc_planner.control.mpc_node_config import MPCNodeConfig
from a_star_mpc_planner.control.cycle_output import NavState
from a_star_mpc_planner.control.navigator import Navigator
from a_star_mpc_planner.control.mpc.lag_model import hold_command_positions
from a_star_mpc_planner.perception.people import PeopleTracks
from a_star_mpc_planner.simulation.closed_loop import simulate_step
from a_star_mpc_planner.simulation.simulator import SimConfig, Simulator
from a_star_mpc_planner.simulation.worlds import ObstacleSpec, occupancy_from_rectangles, World
from limits_doubles import LimitsConfig

CFG = MPCNodeConfig()
BAR = CFG.robot_radius + CFG.collision_monitor.margin_m
PATH = np.column_stack([np.linspace(0.0, 4.0, 41), np.zeros(41), np.zeros(41)])
CRUISE = np.array([0.0, 0.0, 0.0, 0.45, 0.0, 0.0])        # at x = 0, at speed, along +x


def with_monitor(cfg=CFG, **changes):
    """Return the node config ``cfg`` with its collision monitor's fields ``changes``."""
    return replace(cfg, collision_monitor=replace(cfg.collision_monitor, **changes))


def monitor_of(cfg=CFG):
    """Return the collision monitor of the node config ``cfg``, as the navigator builds it."""
    return CollisionMonitor(cfg.collision_monitor, cfg.robot_radius, cfg.mpc_rate_hz)


def person(start, velocity, radius=0.25, stages=41, dt=0.1):
    """Return a walker's predicted discs (stages, 3) at constant velocity."""
    t = dt * np.arange(stages)[:, None]
    return np.column_stack([np.asarray(start) + t * np.asarray(velocity),
                            np.full(stages, radius)])


def least_gap(state, command, centres_at, seconds=CFG.collision_monitor.time_s):
    """Least disc-edge gap along the lag rollout of ``command`` ([(t, xy, r)] obstacles)."""
    n = int(round(seconds / 0.01))
    xy = hold_command_positions(state, [command], n, 0.01, 0.15, 0.10)[0]
    return min(float(np.linalg.norm(xy[k] - c) - r) for k in range(n + 1)
               for c, r in centres_at(0.01 * k))


@pytest.fixture
def monitor():
    return monitor_of(CFG)


def test_a_clear_way_passes_the_command_unchanged(monitor):
    verdict = monitor.check([0.45, 0.0, 0.2], CRUISE, np.array([[1.0, 1.0], [3.0, -1.0]]))
    assert verdict.action == 'ok' and verdict.scale == 1.0
    np.testing.assert_array_equal(verdict.command, [0.45, 0.0, 0.2])
    assert verdict.time_to_collision_s == math.inf and verdict.closest_m > 0.5


def test_a_point_ahead_scales_the_command_down_so_the_disc_keeps_the_margin(monitor):
    point = np.array([[0.8, 0.0]])
    verdict = monitor.check([0.45, 0.0, 0.0], CRUISE, point)
    assert verdict.action == 'approach' and 0.0 <= verdict.scale < 1.0
    assert verdict.time_to_collision_s < CFG.collision_monitor.time_s
    kept = least_gap(CRUISE, verdict.command, lambda t: [(point[0], 0.0)])
    unchecked = least_gap(CRUISE, [0.45, 0.0, 0.0], lambda t: [(point[0], 0.0)])
    assert unchecked < BAR - 0.05 and kept >= BAR - 0.01, (unchecked, kept)


def test_a_person_stepping_into_the_way_stops_the_robot(monitor):
    walker = person([1.0, -0.8], [0.0, 0.6])            # crosses x = 1 in ~1.3 s
    free = monitor.check([0.45, 0.0, 0.0], CRUISE, None, walker[None], 0.1)
    assert free.action == 'approach' and free.scale < 1.0
    kept = least_gap(CRUISE, free.command, lambda t: [(walker[min(40, round(t / 0.1)), :2],
                                                       0.25)])
    assert kept >= BAR - 0.01, kept
    # the same person already in front of the robot: a stop zone, translation zero
    close = person([0.45, 0.0], [0.0, 0.0])
    stopped = monitor.check([0.45, 0.0, 0.3], CRUISE, None, close[None], 0.1)
    assert stopped.action == 'stop' and stopped.scale == 0.0
    np.testing.assert_array_equal(stopped.command, [0.0, 0.0, 0.3])   # a turn is kept


def test_more_people_than_slots_are_all_checked(monitor):
    far_first = [person([x, 2.5], [0.0, 0.0]) for x in (0.2, 0.5, 0.8, 1.1)]
    crossing = person([0.6, -2.8], [0.0, 2.3])            # the farthest now, then in the way
    discs = np.array(far_first + [crossing])
    assert np.argmax(np.linalg.norm(discs[:, 0, :2], axis=1)) == 4
    verdict = monitor.check([0.45, 0.0, 0.0], CRUISE, None, discs, 0.1)
    assert verdict.action == 'approach' and verdict.scale < 1.0
    only_slots = monitor.check([0.45, 0.0, 0.0], CRUISE, None, discs[:4], 0.1)
    assert only_slots.action == 'ok'                       # without it nothing is in the way


def test_a_silent_sensor_stops_a_moving_command_and_says_so(monitor):
    verdict = monitor.check([0.3, 0.0, 0.0], CRUISE, None, None, data_age_s=1.4)
    assert verdict.action == 'stale' and not verdict.command.any()
    assert '1.40 s old' in verdict.reason
    turning = monitor.check([0.0, 0.0, 0.5], CRUISE, None, None, data_age_s=1.4)
    assert turning.action == 'ok'                          # not moving: nothing to stop
    assert monitor.check([0.3, 0.0, 0.0], CRUISE, None, None, data_age_s=0.2).action == 'ok'


def test_the_slowdown_zone_limits_the_translation_towards_an_obstacle():
    wide = monitor_of(with_monitor(slowdown_m=0.3, slowdown_ratio=0.4))
    ahead_aside = np.array([[0.3, 0.35]])      # 0.46 m away, passed 0.35 m aside
    verdict = wide.check([0.4, 0.0, 0.0], CRUISE, ahead_aside)
    assert verdict.action == 'slowdown' and verdict.scale == pytest.approx(0.4)
    np.testing.assert_allclose(verdict.command, [0.16, 0.0, 0.0])
    behind_aside = np.array([[-0.3, 0.35]])    # the same distance, being left
    assert wide.check([0.4, 0.0, 0.0], CRUISE, behind_aside).action == 'ok'


def test_an_obstacle_inside_the_bar_may_only_be_left(monitor):
    at_rest = np.zeros(6)
    behind = np.array([[-0.23, 0.0]])                      # inside the bar, behind the robot
    away = monitor.check([0.3, 0.0, 0.0], at_rest, behind)
    assert away.scale == 1.0 and away.action == 'ok'
    towards = monitor.check([-0.2, 0.0, 0.0], at_rest, behind)
    assert towards.scale == 0.0


def test_diagnostics_values_name_the_action():
    verdict = monitor_of(CFG).check([0.45, 0.0, 0.0], CRUISE, np.array([[0.8, 0.0]]))
    values = monitor_values(verdict)
    assert values['monitor_action'] == 'approach'
    assert float(values['monitor_scale']) < 1.0
    assert float(values['monitor_time_to_collision_s']) < 1.5
    assert float(values['monitor_closest_m']) == pytest.approx(0.8 - CFG.robot_radius, abs=1e-3)


# The navigator's limits in these scenes (the solver's own are not used: the fakes plan).
LIMITS = LimitsConfig(vx_max=0.45, N=20)


class ThroughEverything:
    """A controller that reports success for full speed straight ahead, obstacles or not."""

    STRUCTURAL_FIELDS = ('N',)

    def __init__(self, config):
        self.config = config

    def solve(self, state, path, obstacle_points_2d=None, goal_yaw=None, goal_yaw_weight=0.0,
              moving_obstacles=None, budget_s=None):
        x = np.zeros((self.config.N + 1, 6))
        x[:, 0] = state[0] + 0.45 * self.config.dt * np.arange(self.config.N + 1)
        x[1:, 3] = 0.45
        u = np.tile([0.45, 0.0, 0.0], (self.config.N, 1))
        return SimpleNamespace(success=True, x_pred=x, u_opt=u, solve_time_ms=1.0, iterations=1,
                               cost=-1e9, status='claimed optimal', progress_m=1.0,
                               contour_error_m=0.0, lag_error_m=0.0)

    def update_velocity_limits(self, vx_max=None, vy_max=None, omega_max=None):
        pass

    def reset(self):
        pass

    def update_config(self, config):
        self.config = config
        return False


def drive(config, steps=60, points=((1.5, 0.0),), watched=None, on_step=None):
    """
    Run the navigator with :class:`ThroughEverything` on the lag plant; return the runs.

    ``points``: the obstacle points, or a function of time giving them; ``on_step(now, x,
    out)`` sees each cycle's output and the plant's state after it. Returns the cycles'
    outputs and the least distance of the robot centre to the ``watched`` points (all).
    """
    nav = Navigator(config, {'contouring': LIMITS, 'tracking': LIMITS},
                    {'contouring': ThroughEverything, 'tracking': ThroughEverything})
    points_at = points if callable(points) else (lambda t: np.array(points, dtype=float))
    x, least, outs = np.zeros(6), math.inf, []
    for k in range(steps):
        now = 0.1 * k
        nav.on_odom(now, x, 'map', 'base_link')
        nav.on_path(now, PATH, 'map')
        if k == 0:
            nav.on_goal(now, 4.0, 0.0, 0.0, 'map')
        nav.on_obstacles(now, points_at(now), 'map')
        out = nav.cycle(now)
        outs.append(out)
        x = simulate_step(x, out.command, LIMITS)
        if on_step is not None:
            on_step(now, x, out)
        seen = points_at(now + 0.1)
        seen = seen if watched is None else seen[watched]
        least = min(least, float(np.min(np.linalg.norm(seen - x[:2], axis=1))))
    return outs, least


def test_a_controller_claiming_success_through_an_obstacle_is_stopped_before_it():
    outs, least = drive(CFG)
    assert least >= BAR - 0.01, least                    # the disc kept the margin
    assert all(o.state is NavState.NAVIGATING for o in outs[:5])
    assert any(o.diagnostics['monitor_action'] in ('approach', 'stop') for o in outs)
    assert int(outs[-1].diagnostics['monitor_interventions']) > 0
    assert 'collision monitor' in outs[-1].reason
    _, unmonitored = drive(with_monitor(enabled=False))
    assert unmonitored < CFG.robot_radius                # without it: a collision


class Recording(ThroughEverything):
    """:class:`ThroughEverything` that keeps the obstacle points each solve was given."""

    given = []

    def solve(self, state, path, obstacle_points_2d=None, **kwargs):
        Recording.given.append(None if obstacle_points_2d is None
                               else np.array(obstacle_points_2d))
        return super().solve(state, path, obstacle_points_2d, **kwargs)


def test_a_walkers_points_stay_in_the_proximity_stop_and_the_monitor():
    Recording.given = []
    nav = Navigator(CFG, {'contouring': LIMITS, 'tracking': LIMITS},
                    {'contouring': Recording, 'tracking': Recording})
    cluster = np.array([[0.0, 0.0], [0.05, 0.03], [0.1, 0.0]])
    outs = []
    for k in range(22):                         # walks +y at 0.8 m/s across x = 0.05
        now = 0.1 * k
        nav.on_odom(now, np.zeros(6), 'map', 'base_link')
        nav.on_path(now, PATH, 'map')
        if k == 0:
            nav.on_goal(now, 4.0, 0.0, 0.0, 'map')
        nav.on_obstacles(now, cluster + [0.0, -1.6 + 0.08 * k], 'map')
        outs.append(nav.cycle(now))
    moving = [k for k, o in enumerate(outs) if o.diagnostics.get('moving_obstacles') == '1']
    assert moving and moving[0] < 12, 'the walker was never a moving track'
    # the solver sees it as a disc only: its points are not among the solve's points
    assert all(p is None or np.min(np.abs(p[:, 1] - (-1.6 + 0.08 * k))) > 0.05
               for k, p in zip(range(moving[0] + 1, 22), Recording.given[moving[0] + 1:]))
    # ... but the proximity stop sees its points when it walks into the robot's disc
    stopped = [o for o in outs if o.state is NavState.STOPPED]
    assert stopped and 'inside robot_radius' in stopped[0].reason, [o.reason for o in outs]


def test_people_points_reach_the_monitor_when_their_prediction_misses(monitor):
    points = np.array([[1.2, 0.0, -0.5, 0.0], [1.25, 0.05, -0.5, 0.0]])   # coming at it
    wrong = person([1.2, 3.0], [0.0, 0.0])[None]            # a prediction elsewhere
    discs = people_discs(points, wrong, 40, 0.1)
    assert discs.shape == (3, 41, 3) and np.all(discs[1:, :, 2] == 0.0)
    np.testing.assert_allclose(discs[1, 10, :2], [0.7, 0.0])
    assert monitor.check([0.45, 0.0, 0.0], CRUISE, None, wrong, 0.1).action == 'ok'
    verdict = monitor.check([0.45, 0.0, 0.0], CRUISE, None, discs, 0.1)
    assert verdict.action in ('approach', 'stop') and verdict.scale < 1.0


def test_a_step_out_of_the_way_of_a_person_walking_at_the_robot_is_kept(monitor):
    # braking cannot keep the bar (the person walks into the robot), so a command may do
    # no worse than braking over the rollout: a step aside is kept, a step towards not
    at_rest = np.zeros(6)
    walker = person([0.9, 0.0], [-0.5, 0.0])[None]           # head-on, 0.45 m off in 0.9 s
    aside = monitor.check([0.0, 0.3, 0.0], at_rest, None, walker, 0.1)
    assert aside.scale == 1.0 and aside.action == 'ok', aside
    ahead_aside = monitor.check([0.1, 0.3, 0.0], at_rest, None, walker, 0.1)
    assert ahead_aside.scale > 0.0 and ahead_aside.action != 'stop', ahead_aside
    towards = monitor.check([0.3, 0.0, 0.0], at_rest, None, walker, 0.1)
    assert towards.scale == 0.0, towards


BLOB = np.array([[0.0, 0.0], [0.06, 0.04], [0.12, 0.0]])    # a person's lidar points


def twenty_people_at(t):
    """19 people walking beside and behind the robot at its pace, and one crossing its way."""
    angle = np.radians(100.0 + np.arange(19) * 160.0 / 18.0)
    radius = 1.6 + 0.5 * (np.arange(19) % 3)
    escort = np.column_stack([radius * np.cos(angle) + 0.45 * t, radius * np.sin(angle)])
    return np.vstack([escort, [1.3, -3.6 + 1.2 * t]])


def twenty_people_points(t):
    """Return the lidar points of :func:`twenty_people_at` at ``t`` (3 per person)."""
    return (twenty_people_at(t)[:, None, :] + BLOB[None]).reshape(-1, 2)


def drive_among_twenty(config):
    """Drive among the twenty; return the outputs and the crosser's least gap to the robot."""
    crosser = slice(3 * 19, 3 * 20)
    outs, least = drive(config, points=twenty_people_points, watched=crosser)
    return outs, least - CFG.robot_radius


def test_twenty_people_none_hidden_by_the_solvers_slots():
    # 19 people walk beside and behind the robot (the nearest), one crosses its way from
    # afar: a controller has a few slots (this one claims success straight ahead), the
    # monitor checks all
    from a_star_mpc_planner.mpcc_tracker import MPCCConfig
    slots = MPCCConfig().max_moving_obstacles                # the real controller's slots
    nearest = np.argsort(np.linalg.norm(twenty_people_at(0.0), axis=1))
    assert 19 not in nearest[:slots] and slots < 20
    alone = replace(CFG, yielding=replace(CFG.yielding, enabled=False))   # the monitor alone
    outs, crosser_gap = drive_among_twenty(alone)
    assert max(int(o.diagnostics.get('moving_obstacles', 0)) for o in outs) == 20
    assert any(o.diagnostics['monitor_action'] in ('approach', 'stop') for o in outs)
    assert crosser_gap > 0.0, f'the crossing person was hit ({crosser_gap:.3f} m)'
    _, unmonitored = drive_among_twenty(with_monitor(alone, enabled=False))
    assert unmonitored < 0.0                    # without the monitor: driven into them


def test_a_command_towards_a_person_walking_at_the_robot_is_refused_point_by_point(monitor):
    # crowd_groups seed 3: a fast walker's disc overlaps the robot whatever it does, and a
    # command forward-left into their way reaches their near points before braking would;
    # it is refused (taking the person as one disc, "no worse than braking", let it pass)
    state = np.array([0.0, 0.0, 0.91, 0.0, 0.0, 0.0])
    velocity = np.array([-1.64, -0.70])
    walker = person([0.71, 0.31], velocity, radius=0.35)
    edge = np.array([[0.71 + 0.25 * np.cos(a), 0.31 + 0.25 * np.sin(a), *velocity]
                     for a in np.radians(np.arange(-150.0, 151.0, 20.0))])
    discs = np.concatenate([walker[None], np.stack(
        [person(p[:2], velocity, radius=0.0) for p in edge])])
    approach_only = monitor_of(with_monitor(person_gap_m=0.0))
    disc_only = approach_only.check([0.45, 0.0, 0.0], state, None, walker[None], 0.1)
    assert disc_only.scale == 1.0, disc_only    # the disc alone: no worse than braking
    verdict = monitor.check([0.45, 0.0, 0.0], state, None, discs, 0.1)
    assert verdict.scale < 1.0, verdict


def walker_seen(start, velocity, radius=0.25):
    """Return a walker's predicted disc and lidar points (near half) as the navigator's."""
    start, velocity = np.asarray(start, dtype=float), np.asarray(velocity, dtype=float)
    angle = np.radians(np.arange(90.0, 271.0, 30.0))      # the side facing -x
    points = start + radius * np.column_stack([np.cos(angle), np.sin(angle)])
    return people_discs(np.column_stack([points, np.tile(velocity, (len(points), 1))]),
                        person(start, velocity, radius)[None], 40, 0.1)


def test_a_step_aside_too_slow_for_a_person_walking_at_the_robot_is_braked_to_rest(monitor):
    # passive safety: a walker 0.5 m off at 1.2 m/s, 0.2 m beside the robot's line, passes
    # within 0.15 m of it while a 0.2 m/s step aside is under way, and would even if it
    # braked after this cycle: it brakes now, to be at rest when they pass. The step is
    # away from them, so "no worse than braking" alone lets it through
    stepping = np.array([0.0, 0.0, 0.0, 0.0, 0.2, 0.0])
    walker = walker_seen([CFG.robot_radius + 0.25 + 0.5, -0.2], [-1.2, 0.0])
    verdict = monitor.check([0.0, 0.2, 0.0], stepping, None, walker, 0.1)
    assert verdict.action == 'brake' and verdict.scale == 0.0, verdict
    np.testing.assert_array_equal(verdict.command, [0.0, 0.0, 0.0])
    assert 'before it could stop' in verdict.reason
    off = monitor_of(with_monitor(person_gap_m=0.0))
    assert off.check([0.0, 0.2, 0.0], stepping, None, walker, 0.1).action == 'ok'
    # 0.7 m off, the robot can step one more cycle and still be at rest when they pass
    later = walker_seen([CFG.robot_radius + 0.25 + 0.7, -0.2], [-1.2, 0.0])
    assert monitor.check([0.0, 0.2, 0.0], stepping, None, later, 0.1).action == 'ok'
    # a person walking away is no reason to brake
    away = walker_seen([CFG.robot_radius + 0.25 + 0.12, -0.2], [1.2, 0.0])
    assert monitor.check([0.0, 0.2, 0.0], stepping, None, away, 0.1).action == 'ok'


def walker_points(centre, radius=0.25):
    """Return 12 lidar points on a walker's circle around ``centre``."""
    angle = np.radians(np.arange(0.0, 360.0, 30.0))
    return np.asarray(centre) + radius * np.column_stack([np.cos(angle), np.sin(angle)])


def meet_walker(config, start_x, lane_y, speed=1.5, steps=50):
    """
    Run the navigator (YIELD on) against a walker head-on from ``start_x`` in lane ``lane_y``.

    Returns the least edge gap, the cycles (t, gap, speed) the robot moved within 0.10 m of
    the walker, and the monitor's actions.
    """
    near_moving, nearest, actions = [], [math.inf], set()

    def centre(t):
        return np.array([start_x - speed * t, lane_y])

    def on_step(now, x, out):
        actions.add(out.diagnostics.get('monitor_action'))
        gap = float(np.linalg.norm(x[:2] - centre(now + 0.1))) - 0.25 - CFG.robot_radius
        nearest[0] = min(nearest[0], gap)
        if gap < 0.10 and math.hypot(x[3], x[4]) > 0.05:
            near_moving.append((round(now, 1), round(gap, 3), round(math.hypot(x[3], x[4]), 3)))
    drive(config, steps, points=lambda t: walker_points(centre(t)), on_step=on_step)
    return nearest[0], near_moving, actions


def test_a_walker_too_fast_to_step_away_from_meets_the_robot_at_rest():
    # seen 2.2 m off at 1.5 m/s, 0.1 m beside the robot's line: YIELD's step aside cannot
    # clear them in time. Without passive safety the robot is still stepping when they pass
    # within 0.10 m; with it, it has braked to rest first (they may walk into it)
    nearest, near_moving, actions = meet_walker(CFG, 2.5, 0.1)
    assert nearest < 0.10, 'the walker never came near: the scene tests nothing'
    assert 'brake' in actions, actions
    assert not near_moving, f'moving within 0.10 m of the walker (t, gap, speed): {near_moving}'
    _, near_moving, _ = meet_walker(with_monitor(person_gap_m=0.0), 2.5, 0.1)
    assert near_moving                          # the rule off: moving when they come near


def test_an_unmapped_box_a_walker_passes_slows_the_robot_down_as_the_box_alone(monitor):
    # the tracker's scans of test_moving_obstacles' walker passing 0.10 m from an unmapped
    # box (1 m/s, 2 m off the lidar), through the tracks as the navigator has them; the
    # robot 0.39 m from the box drives at it at 0.45 m/s. Had the box's points the walker's
    # velocity, the monitor would pass the command; static, they scale it as the box alone
    box = (3.85, 3.85, 4.15, 4.15)
    walker = ObstacleSpec(0.25, np.array([[2.6, 4.5], [8.0, 4.5]]), speed=1.0)
    world = World('box', occupancy_from_rectangles((10.0, 8.0), 0.05, [box]),
                  (2.0, 4.0, 0.0), (2.0, 4.0, 0.0), obstacles=[walker])
    sim = Simulator(SimConfig(physics_dt=0.01, lidar_noise=0.0), world=world)
    people = PeopleTracks()
    people.set_static_map(occupancy_from_rectangles((10.0, 8.0), 0.05, []).occupied_mask(),
                          (0.0, 0.0), 0.05)
    state = np.array([4.0, 3.3, math.pi / 2, 0.45, 0.0, 0.0])     # heading +y, at speed
    for k in range(23):                                          # the walker at x 2.6 to 4.8
        if k:
            sim.step(0.1)
        hits = sim.scan().hits_xy
        static, points = people.on_points('scan', sim.time_s, hits, sim.state[:2])
        _, discs = people.predictions(sim.time_s, 40, 0.1)
        verdict = monitor.check([0.45, 0.0, 0.0], state, static,
                                people_discs(points, discs, 40, 0.1), 0.1)
        on_box = np.all((hits > np.subtract(box[:2], 0.01)) & (hits < np.add(box[2:], 0.01)),
                        axis=1)
        box_alone = monitor.check([0.45, 0.0, 0.0], state, hits[on_box])
        assert verdict.scale <= box_alone.scale < 1.0, (k, verdict, box_alone)


def test_a_yield_step_the_monitor_cuts_for_its_turn_goes_straight(monitor):
    # crowd_overtaking seed 1 at 3.8 s: a walker 1.9 m behind at 1.28 m/s on the robot's
    # line. YIELD steps right and turns to face its spot; held in the monitor's rollout, the
    # turn curves the step back into the walker's way, and the monitor cut it to nothing for
    # 0.6 s while the walker came on. The same step without the turn leads out of their way
    state = np.array([0.0, 0.0, 0.0, 0.23, 0.0, 0.0])
    walker = walker_seen([-(CFG.robot_radius + 0.25 + 1.91), 0.0], [1.28, 0.0])

    def vet(command):
        return monitor.check(command, state, None, walker, 0.1)
    turning = YieldStep(np.array([0.08, -0.2, -1.0]), 'yielding', 0)
    assert vet(turning.command).scale == 0.0            # the turning step: cut to nothing
    step = straightened(turning, vet)
    np.testing.assert_array_equal(step.command, [0.08, -0.2, 0.0])
    assert vet(step.command).action == 'ok'
    # a step the monitor passes keeps its turn; without a monitor, every step does
    far = walker_seen([-6.0, 3.0], [1.28, 0.0])
    assert straightened(turning, lambda c: monitor.check(c, state, None, far, 0.1)) is turning
    assert straightened(turning, None) is turning
