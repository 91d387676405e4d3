"""The people's tracks per source, alone and as the navigator feeds and reads them."""

from dataclasses import replace
import sys
import threading

import numpy as np

from a_star_mpc_planner.perception.moving_obstacles import MovingObstacleConfig
from a_star_mpc_planner.control.mpc_node_config import MPCNodeConfig
from a_star_mpc_planner.control.navigator import Navigator
from a_star_mpc_planner.perception.people import PeopleTracks, PeopleTracksConfig
from a_star_mpc_planner.control.mpc.registry import parameter_groups
from machine_speed import scaled


def test_tracks_off_pass_every_point_through():
    tracks = PeopleTracks(PeopleTracksConfig(predict_moving_obstacles=False))
    points = np.array([[1.0, 1.0], [1.1, 1.0], [1.2, 1.0]])
    for k in range(10):
        static, people = tracks.on_points('scan', 0.1 * k, points + [0.08 * k, 0.0],
                                          (0.0, 0.0))
        assert static.shape == (3, 2) and people.shape == (0, 4)
    ids, discs = tracks.predictions(1.0, 5, 0.1)
    assert ids == [] and discs.shape == (0, 6, 3)


def walk_a_disc(tracks, t0=0.0, scans=10):
    """Feed ``tracks`` scans of a 3-point cluster walking +x at 0.8 m/s from time ``t0``."""
    points = np.array([[1.0, 1.0], [1.1, 1.0], [1.2, 1.0]])
    for t in t0 + 0.1 * np.arange(scans):
        tracks.on_points('scan', t, points + [0.8 * t, 0.0], (0.0, 0.0))


def test_live_track_config_reaches_the_existing_tracks():
    controllers = {mode: config for mode, (config, _) in parameter_groups().items()}
    navigator = Navigator(MPCNodeConfig(), controllers)
    tracks = navigator._people
    walk_a_disc(tracks)
    assert len(tracks.predictions(1.0, 5, 0.1)[0]) == 1
    # a higher speed threshold: from the next scan on, the same track is no longer moving
    navigator.set_node_config(replace(navigator.config,
                                      moving=MovingObstacleConfig(speed_threshold_mps=2.0)))
    walk_a_disc(tracks, t0=1.0, scans=1)
    assert len(tracks.predictions(1.1, 5, 0.1)[0]) == 0
    # a static margin change rebuilds the map mask with it
    grid = np.zeros((40, 40), dtype=bool)
    grid[20, :] = True                                         # a wall at y = 1.0 (0.05 m)
    tracks.set_static_map(grid, (0.0, 0.0), 0.05)
    tracks.set_track_config(MovingObstacleConfig(static_margin_m=0.0))
    assert tracks.on_points('scan', 5.0, np.array([[1.0, 1.04]]), (0.0, 0.0))[0].shape == (1, 2)
    assert not tracks._mask(np.array([[1.0, 1.1]]))[0]
    tracks.set_track_config(MovingObstacleConfig(static_margin_m=0.3))
    assert tracks._mask(np.array([[1.0, 1.2]]))[0]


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
    tracks = PeopleTracks(PeopleTracksConfig())
    walk_a_disc(tracks)
    # a scan 2 s later with nothing in it deletes the track, while the prediction reads
    done = when_returning('predict', deleting_scan(
        lambda: tracks.on_points('scan', 3.0, np.zeros((0, 2)), (0.0, 0.0))))
    try:
        ids, discs = tracks.predictions(1.0, 5, 0.1)
    finally:
        sys.settrace(None)
    assert done and done[0][1]                      # the scan came in meanwhile, unhindered
    assert len(ids) == len(discs) == 1              # ids and discs of the same tracks
    assert tracks.predictions(3.0, 5, 0.1)[0] == []     # the next one sees the scan


def test_the_cycle_never_waits_for_a_scan_and_reads_one_snapshot():
    controllers = {mode: config for mode, (config, _) in parameter_groups().items()}
    navigator = Navigator(MPCNodeConfig(), controllers)
    path = np.column_stack([np.linspace(0.0, 5.0, 30), np.full(30, -2.0)])
    points = np.array([[1.0, 1.0], [1.1, 1.0], [1.2, 1.0]])
    navigator.on_goal(0.0, 5.0, -2.0, 0.0, frame_id='map')
    for t in 0.1 * np.arange(10):
        navigator.on_odom(t, [0.0, -2.0, 0.0, 0.0, 0.0, 0.0], 'map', 'base_link')
        navigator.on_path(t, path, 'map')
        navigator.on_obstacles(t, points + [0.8 * t, 0.0], 'map')
    done = when_returning('predict', deleting_scan(
        lambda: navigator.on_obstacles(3.0, np.zeros((0, 2)), 'map')))
    try:
        out = navigator.cycle(0.95)
    finally:
        sys.settrace(None)
    assert done, 'the cycle did not predict the tracks'
    assert done[0][1], 'a scan waited for the cycle (the cycle held what the scan needs)'
    assert out.diagnostics['moving_obstacles'] == '1' and len(out.moving_predictions) == 1


def test_tracks_expire_once_their_data_is_older_than_the_obstacle_timeout():
    tracks = PeopleTracks(PeopleTracksConfig())
    walk_a_disc(tracks)                            # scans until t = 0.9 s
    ids, discs = tracks.predictions(1.5, 5, 0.1, max_age_s=1.0)
    assert len(ids) == len(discs) == 1
    ids, discs = tracks.predictions(2.0, 5, 0.1, max_age_s=1.0)   # the sensor stopped
    assert ids == [] and discs.shape == (0, 6, 3)
    # the tracks are gone, not only hidden: a scan now starts afresh, nothing moving yet
    tracks.on_points('scan', 2.1, np.array([[3.0, 1.0], [3.1, 1.0], [3.2, 1.0]]), (0, 0))
    assert tracks.predictions(2.1, 5, 0.1, max_age_s=1.0)[0] == []


def test_navigator_stops_predicting_people_when_the_sensor_stops():
    controllers = {mode: config for mode, (config, _) in parameter_groups().items()}
    navigator = Navigator(MPCNodeConfig(require_obstacle_data=False),   # obstacle_timeout 1 s
                          controllers)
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
