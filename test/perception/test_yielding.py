"""Motion among people: YIELD in closed loop (Navigator + Simulator in process, no DDS)."""

import sys
import threading

import numpy as np
import pytest

from a_star_mpc_planner.simulation.worlds import ObstacleSpec, occupancy_from_rectangles, World
from a_star_mpc_planner.perception.moving_obstacles import MovingObstacleConfig
from a_star_mpc_planner.control.mpc_node_config import MPCNodeConfig
from a_star_mpc_planner.control.navigator import Navigator, NavState
from a_star_mpc_planner.perception.yielding import path_ahead, PeopleMonitor
from a_star_mpc_planner.simulation.simulator import SimConfig, Simulator
from a_star_mpc_planner.control.mpc.registry import parameter_groups
from machine_speed import scaled

PERSON_RADIUS = 0.25


def crossing_world(person_speed=0.8, person_x=2.6):
    """Build a 7 m x 5 m room where a person walks across the robot's line at ``person_x``."""
    grid = occupancy_from_rectangles((7.0, 5.0), 0.05, [])
    person = ObstacleSpec(PERSON_RADIUS, np.array([[person_x, 0.4], [person_x, 4.6]]),
                          person_speed)
    return World('crossing', grid, (0.8, 2.5, 0.0), (6.0, 2.5, 0.0), [person])


def drive(world, node_config, seconds):
    """Run the navigator on the simulator along a straight path; return what happened."""
    controllers = {mode: config for mode, (config, _) in parameter_groups().items()}
    navigator = Navigator(node_config, controllers)
    navigator.controller()             # built before the loop, as mpc_node does at start-up
    navigator.on_static_map(world.map.occupied_mask(), world.map.origin_xy,
                            world.map.resolution)
    assert navigator.wait_static_map(60.0)      # built on its worker thread
    sim = Simulator(SimConfig(), world=world)
    path = np.column_stack([np.linspace(world.start[0], world.goal[0], 60),
                            np.full(60, world.start[1])])
    navigator.on_goal(0.0, *world.goal, frame_id='map')
    states, reasons, person_gap = [], [], np.inf
    while sim.time_s < seconds:
        now = sim.time_s
        navigator.on_odom(now, sim.odometry(), 'map', 'base_link')
        navigator.on_obstacles(now, sim.scan().hits_xy, 'map')
        navigator.on_path(now, path, 'map')
        out = navigator.cycle(now)
        states.append(out.state)
        if out.state is NavState.YIELDING:
            reasons.append(out.diagnostics['yield_reason'])
            assert out.diagnostics['yielding'] == 'true' and out.diagnostics['yield_track']
        if out.state is NavState.GOAL_REACHED:
            break
        sim.set_command(*out.command)
        sim.step(0.1)
        person_gap = min([person_gap] + [g for g, what in sim.clearances()
                                         if what == 'obstacle 0'])
    return states, reasons, sim, person_gap


def test_robot_yields_to_a_crossing_person_and_reaches_the_goal():
    # at 0.5 m/s, 1.2 m ahead of the start: the plan cannot keep clear of it, so it yields
    # (at 0.8 m/s 1.8 m ahead the plan passes behind the person without yielding)
    states, reasons, sim, gap = drive(crossing_world(0.5, 2.0), MPCNodeConfig(), 30.0)
    assert NavState.YIELDING in states, 'never yielded'
    assert states[-1] is NavState.GOAL_REACHED
    assert not sim.collisions and gap >= 0.05
    assert 'moving obstacle' in reasons[0]


@pytest.mark.parametrize('mode', ['contouring', 'tracking'])
@pytest.mark.parametrize('speed', [1.0, 1.5])
def test_robot_steps_out_of_the_way_of_a_person_walking_at_it_in_time(mode, speed):
    # a person walks down the robot's line towards it and does not yield (a replay): the
    # robot must be out of their way before they arrive, a sidestep at 0.2 m/s is slow
    grid = occupancy_from_rectangles((8.0, 5.0), 0.05, [])
    track = np.array([[0.0, 6.0, 2.5], [5.7 / speed, 0.3, 2.5]])
    person = ObstacleSpec(PERSON_RADIUS, track[:, 1:].copy(), track=track)
    world = World('head_on', grid, (0.8, 2.5, 0.0), (7.0, 2.5, 0.0), [person])
    states, _, sim, gap = drive(world, MPCNodeConfig(mpc_mode=mode), 30.0)
    assert not sim.collisions, sim.collisions
    assert gap >= 0.10, f'passed {gap:.3f} m from the person'
    assert states[-1] is NavState.GOAL_REACHED


def test_path_ahead_starts_at_the_nearest_point():
    path = np.column_stack([np.linspace(0.0, 10.0, 11), np.zeros(11)])
    ahead = path_ahead(path, (3.2, 0.5), 2.0)
    assert np.allclose(ahead[0], [3.0, 0.0]) and np.allclose(ahead[-1], [5.0, 0.0])
    assert len(path_ahead(np.zeros((0, 2)), (0.0, 0.0), 1.0)) == 0


def test_monitor_off_passes_every_point_through():
    monitor = PeopleMonitor(MPCNodeConfig(predict_moving_obstacles=False))
    points = np.array([[1.0, 1.0], [1.1, 1.0], [1.2, 1.0]])
    for k in range(10):
        static, people = monitor.on_points('scan', 0.1 * k, points + [0.08 * k, 0.0],
                                           (0.0, 0.0))
        assert static.shape == (3, 2) and people.shape == (0, 4)
    ids, discs = monitor.predictions(1.0, 5, 0.1)
    assert ids == [] and discs.shape == (0, 6, 3)


def walk_a_disc(monitor, t0=0.0, scans=10):
    """Feed ``monitor`` scans of a 3-point cluster walking +x at 0.8 m/s from time ``t0``."""
    points = np.array([[1.0, 1.0], [1.1, 1.0], [1.2, 1.0]])
    for t in t0 + 0.1 * np.arange(scans):
        monitor.on_points('scan', t, points + [0.8 * t, 0.0], (0.0, 0.0))


def test_live_track_config_reaches_the_existing_tracks():
    controllers = {mode: config for mode, (config, _) in parameter_groups().items()}
    navigator = Navigator(MPCNodeConfig(), controllers)
    monitor = navigator._people
    walk_a_disc(monitor)
    assert len(monitor.predictions(1.0, 5, 0.1)[0]) == 1
    # a higher speed threshold: from the next scan on, the same track is no longer moving
    navigator.set_moving_obstacle_config(MovingObstacleConfig(speed_threshold_mps=2.0))
    walk_a_disc(monitor, t0=1.0, scans=1)
    assert len(monitor.predictions(1.1, 5, 0.1)[0]) == 0
    # a static margin change rebuilds the map mask with it
    grid = np.zeros((40, 40), dtype=bool)
    grid[20, :] = True                                         # a wall at y = 1.0 (0.05 m)
    monitor.set_static_map(grid, (0.0, 0.0), 0.05)
    monitor.set_track_config(MovingObstacleConfig(static_margin_m=0.0))
    assert monitor.on_points('scan', 5.0, np.array([[1.0, 1.04]]), (0.0, 0.0))[0].shape == (1, 2)
    assert not monitor._mask(np.array([[1.0, 1.1]]))[0]
    monitor.set_track_config(MovingObstacleConfig(static_margin_m=0.3))
    assert monitor._mask(np.array([[1.0, 1.2]]))[0]


def test_yield_checks_every_crossing_track_not_only_the_nearest():
    from types import SimpleNamespace
    monitor = PeopleMonitor(MPCNodeConfig())
    stages, dt = 41, 0.1
    t = dt * np.arange(stages)[:, None]
    path = np.column_stack([np.linspace(0.0, 5.0, 51), np.zeros(51)])
    standing = np.column_stack([np.tile([1.5, 0.0], (stages, 1)), np.full(stages, 0.3)])
    crossing = np.column_stack([[0.6, -0.75] + t * [0.0, 0.5], np.full(stages, 0.2)])
    discs = np.array([standing, crossing])      # the standing one is the nearest the path
    x_pred = np.zeros((stages, 6))
    x_pred[:, 0] = np.minimum(0.4 * t[:, 0], 0.8)               # stops 0.7 m before it
    plan = SimpleNamespace(success=True, x_pred=x_pred, progress_m=0.8)
    state = np.zeros(6)
    step = monitor.check(0.0, state, path, plan, discs, ['scan/0', 'scan/1'], 0.2,
                         (0.45, 0.45, dt), None)
    assert step is not None and 'scan/1' in step.reason, 'the crossing walker was missed'
    assert 'overlaps' in step.reason
    alone = PeopleMonitor(MPCNodeConfig()).check(0.0, state, path, plan, discs[:1], ['scan/0'],
                                                 0.2, (0.45, 0.45, dt), None)
    assert alone is None                        # the plan passes the standing one safely


def when_returning(function_name, action):
    """
    Call ``action()`` when ``function_name`` first returns on this thread (a trace hook).

    It puts another thread's work exactly between two steps of the code under test, where
    the executor thread could run it in a node. Returns the list ``action``'s results go to.
    """
    results = []

    def local(frame, event, arg):
        if event == 'return' and not results:
            results.append(action())
        return local

    def tracer(frame, event, arg):
        return local if frame.f_code.co_name == function_name and not results else None
    sys.settrace(tracer)
    return results


def deleting_scan(feed):
    """
    Return an action that runs ``feed`` (a scan that deletes the tracks) on a thread.

    The action returns ``(worker, finished)``: whether the scan was through within 0.3 s
    (scaled to the machine), or still waiting (for a lock the code under test holds).
    """
    def action():
        worker = threading.Thread(target=feed)
        worker.start()
        worker.join(scaled(0.3))
        return worker, not worker.is_alive()
    return action


def test_one_snapshot_of_the_tracks_per_prediction():
    monitor = PeopleMonitor(MPCNodeConfig())
    walk_a_disc(monitor)
    # a scan 2 s later with nothing in it deletes the track, between the read of the
    # moving tracks and their prediction
    done = when_returning('moving_tracks', deleting_scan(
        lambda: monitor.on_points('scan', 3.0, np.zeros((0, 2)), (0.0, 0.0))))
    try:
        ids, discs = monitor.predictions(1.0, 5, 0.1)
    finally:
        sys.settrace(None)
    assert done and done[0][1]                      # the scan came in between
    assert len(ids) == len(discs) == 1              # ids and discs of the same tracks


def test_the_cycle_reads_the_tracks_under_the_navigator_lock():
    controllers = {mode: config for mode, (config, _) in parameter_groups().items()}
    navigator = Navigator(MPCNodeConfig(), controllers)
    path = np.column_stack([np.linspace(0.0, 5.0, 30), np.full(30, -2.0)])
    points = np.array([[1.0, 1.0], [1.1, 1.0], [1.2, 1.0]])
    navigator.on_goal(0.0, 5.0, -2.0, 0.0, frame_id='map')
    for t in 0.1 * np.arange(10):
        navigator.on_odom(t, [0.0, -2.0, 0.0, 0.0, 0.0, 0.0], 'map', 'base_link')
        navigator.on_path(t, path, 'map')
        navigator.on_obstacles(t, points + [0.8 * t, 0.0], 'map')
    done = when_returning('moving_tracks', deleting_scan(
        lambda: navigator.on_obstacles(3.0, np.zeros((0, 2)), 'map')))
    try:
        out = navigator.cycle(0.95)
    finally:
        sys.settrace(None)
    assert done, 'the cycle did not read the tracks'
    assert not done[0][1], 'a scan changed the tracks while the cycle was reading them'
    done[0][0].join()
    assert out.diagnostics['moving_obstacles'] == '1' and len(out.moving_predictions) == 1


def test_tracks_expire_once_their_data_is_older_than_the_obstacle_timeout():
    monitor = PeopleMonitor(MPCNodeConfig())
    walk_a_disc(monitor)                            # scans until t = 0.9 s
    ids, discs = monitor.predictions(1.5, 5, 0.1, max_age_s=1.0)
    assert len(ids) == len(discs) == 1
    ids, discs = monitor.predictions(2.0, 5, 0.1, max_age_s=1.0)   # the sensor stopped
    assert ids == [] and discs.shape == (0, 6, 3)
    # the tracks are gone, not only hidden: a scan now starts afresh, nothing moving yet
    monitor.on_points('scan', 2.1, np.array([[3.0, 1.0], [3.1, 1.0], [3.2, 1.0]]), (0, 0))
    assert monitor.predictions(2.1, 5, 0.1, max_age_s=1.0)[0] == []


def test_navigator_stops_predicting_people_when_the_sensor_stops():
    controllers = {mode: config for mode, (config, _) in parameter_groups().items()}
    navigator = Navigator(MPCNodeConfig(), controllers)      # obstacle_timeout 1.0 s
    path = np.column_stack([np.linspace(0.0, 5.0, 30), np.full(30, -2.0)])
    points = np.array([[1.0, 1.0], [1.1, 1.0], [1.2, 1.0]])
    navigator.on_goal(0.0, 5.0, -2.0, 0.0, frame_id='map')
    for t in 0.1 * np.arange(10):
        navigator.on_odom(t, [0.0, -2.0, 0.0, 0.0, 0.0, 0.0], 'map', 'base_link')
        navigator.on_obstacles(t, points + [0.8 * t, 0.0], 'map')
    counts = []
    for t in (1.0, 1.5, 2.0, 3.0):                   # odometry and path go on, scans do not
        navigator.on_odom(t, [0.0, -2.0, 0.0, 0.0, 0.0, 0.0], 'map', 'base_link')
        navigator.on_path(t, path, 'map')
        out = navigator.cycle(t)
        counts.append((out.diagnostics['moving_obstacles'], len(out.moving_predictions)))
    assert counts == [('1', 1), ('1', 1), ('0', 0), ('0', 0)]


def lanes_scene(stages=51, dt=0.1):
    """
    People walking at the robot (at the origin, facing +x) in lanes 0.75 m apart.

    The lane on the robot's line arrives in 3 s, the lane 0.75 m to its left in 5 s and
    the one to its right in 2.5 s: every spot within one sidestep is in someone's way
    within the horizon, a spot two steps to the left is not, and the robot gets there
    across the left lane before that lane's walker comes.
    """
    t = dt * np.arange(stages)[:, None]

    def walker(x0, y):
        return np.column_stack([[x0, y] + t * [-1.0, 0.0], np.full(stages, PERSON_RADIUS)])
    return np.array([walker(3.0, 0.0), walker(5.0, 0.75), walker(2.5, -0.75)])


def test_yield_waits_beyond_one_step_when_it_gets_there_between_the_people():
    monitor = PeopleMonitor(MPCNodeConfig())
    path = np.column_stack([np.linspace(0.0, 5.0, 51), np.zeros(51)])
    discs = lanes_scene()
    limits = (0.45, 0.2, 0.1, 1.0)
    step = monitor.check(0.0, np.zeros(6), path, None, discs, ['scan/0', 'scan/1', 'scan/2'],
                         0.2, limits, None)
    assert step is not None and 'solve failed' in step.reason
    target = monitor._target
    assert target is not None and target[1] > 1.0, f'stayed within one step: {target}'
    score = monitor._spot_scores(np.zeros(6), target[None], discs, 0.2, limits)
    assert score[0] >= MPCNodeConfig().yield_clearance_m     # clear all the way there
    assert step.command[1] > 0.0 and step.command[2] > 0.0   # goes left, turning to it


def test_a_far_spot_behind_a_wall_is_not_a_place_to_wait():
    from a_star_mpc_planner.perception.wait_spots import spot_scores, transit
    state = np.zeros(6)
    spots = np.array([[0.0, 0.0], [0.0, 1.5], [0.0, -1.5]])
    wall = np.column_stack([np.linspace(-1.0, 1.0, 41), np.full(41, 0.7)])  # between
    path = transit(state, spots, 51, 0.1, (0.45, 0.2, 0.1, 1.0), 1.5, 0.15, 0.375)
    assert np.allclose(path[:, 0], 0.0)                      # every transit starts here
    assert np.allclose(path[1, -1], spots[1], atol=0.05)     # there within the horizon
    score = spot_scores(path, np.zeros((0, 51, 3)), wall, 0.2, 0.1)
    assert score[1] == -np.inf and np.isfinite(score[2])
