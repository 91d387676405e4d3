"""Moving-obstacle tracks: crossing people, walls and boxes, prediction, bad input."""

import math

from a_star_mpc_planner.simulation.worlds import ObstacleSpec, occupancy_from_rectangles, World
from a_star_mpc_planner.control.mpc.obstacles import pack_obstacle_slots, SENTINEL_DISTANCE_M
from a_star_mpc_planner.perception.clustering import cluster_points
from a_star_mpc_planner.perception.moving_obstacles import (
    MovingObstacleConfig, MovingObstacleTracks)
from a_star_mpc_planner.perception.static_mask import StaticMapMask
from a_star_mpc_planner.simulation.simulator import SimConfig, Simulator
from hypothesis import given, settings, strategies as st
import numpy as np
import pytest

SCAN_DT = 0.1


def simulated_world(obstacles, rectangles=(), size=(10.0, 8.0), start=(2.0, 4.0, 0.0),
                    lidar_noise=0.0):
    """Build a simulator with a 360-beam lidar in a walled room with disc obstacles."""
    occupancy = occupancy_from_rectangles(size, 0.05, rectangles)
    world = World('test', occupancy, start, start, obstacles=list(obstacles))
    return Simulator(SimConfig(physics_dt=0.01, lidar_noise=lidar_noise), world=world)


def mask_of(sim):
    return StaticMapMask(sim.map.occupied_mask(), sim.map.origin_xy, sim.map.resolution,
                         MovingObstacleConfig().static_margin_m)


def run_scans(sim, obstacle_tracks, duration_s, command=(0.0, 0.0, 0.0), every_scan=None):
    """Scan at 10 Hz from t = 0 to ``duration_s`` inclusive, updating the tracks."""
    sim.set_command(*command)
    for k in range(int(round(duration_s / SCAN_DT)) + 1):
        if k:
            sim.step(SCAN_DT)
        static_points = obstacle_tracks.update(
            sim.scan().hits_xy, sim.time_s, sensor_xy=sim.state[:2])
        if every_scan is not None:
            every_scan(static_points)


def nearest_track(obstacle_tracks, xy):
    return min(obstacle_tracks.tracks, key=lambda t: math.hypot(*(t.position - np.asarray(xy))))


@pytest.mark.parametrize('lidar_noise', [0.0, 0.01])
def test_crossing_people_velocities_and_ids(lidar_noise):
    # A moves +y at x = 4.0, B moves -y at x = 4.7; both cross the robot's line y = 4 at
    # t = 0.5 s, where A hides B from the robot at (2, 4).
    speed = 0.8
    a = ObstacleSpec(0.25, np.array([[4.0, 3.6], [4.0, 7.0]]), speed=speed)
    b = ObstacleSpec(0.25, np.array([[4.7, 4.4], [4.7, 1.0]]), speed=speed)
    sim = simulated_world([a, b], lidar_noise=lidar_noise)
    obstacle_tracks = MovingObstacleTracks(static_mask=mask_of(sim))
    ids_seen = []

    def record_ids(_):
        if sim.time_s > 0.35:      # confirmed by then
            ids_seen.append((nearest_track(obstacle_tracks, sim.obstacles[0].xy).id,
                             nearest_track(obstacle_tracks, sim.obstacles[1].xy).id))

    run_scans(sim, obstacle_tracks, 1.0, every_scan=record_ids)
    track_a = nearest_track(obstacle_tracks, sim.obstacles[0].xy)
    track_b = nearest_track(obstacle_tracks, sim.obstacles[1].xy)
    np.testing.assert_allclose(track_a.velocity, [0.0, speed], atol=0.1)
    np.testing.assert_allclose(track_b.velocity, [0.0, -speed], atol=0.1)
    assert track_a.moving and track_b.moving
    assert {t.id for t in obstacle_tracks.moving_tracks()} == {track_a.id, track_b.id}
    assert track_a.id != track_b.id
    assert set(ids_seen) == {(track_a.id, track_b.id)}   # same ids before and after crossing
    # Walls are on the mask: the only tracks are the two people.
    assert len(obstacle_tracks.tracks) == 2


def test_moving_track_points_leave_the_barrier_points():
    person = ObstacleSpec(0.25, np.array([[4.0, 2.5], [4.0, 7.0]]), speed=0.8)
    sim = simulated_world([person])
    obstacle_tracks = MovingObstacleTracks(static_mask=mask_of(sim))
    kept = []
    run_scans(sim, obstacle_tracks, 1.0, every_scan=kept.append)
    hits = sim.scan().hits_xy
    on_person = np.hypot(*(hits - sim.obstacles[0].xy).T) < 0.3
    assert on_person.sum() >= 3
    # After the last scan: walls kept, the person's points removed.
    assert not np.any(np.hypot(*(kept[-1] - sim.obstacles[0].xy).T) < 0.3)
    assert len(kept[-1]) == (~on_person).sum()


def test_wall_on_static_mask_gives_no_track_while_driving_past():
    # A short wall (pillar) on the map; the robot drives past it, so its visible side
    # changes; with the mask no track is ever made.
    sim = simulated_world([], rectangles=[(4.0, 5.0, 4.6, 5.2)], start=(2.0, 4.0, 0.0))
    obstacle_tracks = MovingObstacleTracks(static_mask=mask_of(sim))
    run_scans(sim, obstacle_tracks, 3.0, command=(0.5, 0.0, 0.0),
              every_scan=lambda _: obstacle_tracks.tracks and pytest.fail('a wall was tracked'))
    assert obstacle_tracks.moving_tracks() == []


def test_unmapped_static_box_is_tracked_but_not_moving():
    # The box is in the scans but not on the map given to the mask.
    sim = simulated_world([], rectangles=[(4.0, 5.0, 4.4, 5.4)])
    empty_room = occupancy_from_rectangles((10.0, 8.0), 0.05, [])
    mask = StaticMapMask(empty_room.occupied_mask(), (0.0, 0.0), 0.05)
    obstacle_tracks = MovingObstacleTracks(static_mask=mask)
    moving_seen = []
    run_scans(sim, obstacle_tracks, 3.0, command=(0.2, 0.0, 0.0),
              every_scan=lambda _: moving_seen.extend(obstacle_tracks.moving_tracks()))
    assert moving_seen == []
    box = nearest_track(obstacle_tracks, (4.2, 5.2))
    assert box.confirmed and not box.moving and box.speed < 0.1


def test_static_map_mask_margin_and_off_map_points():
    occupied = np.zeros((20, 20), dtype=bool)
    occupied[10, :] = True                                 # wall at y in [1.0, 1.1)
    mask = StaticMapMask(occupied, (0.0, 0.0), 0.1, margin_m=0.15)
    points = [[0.5, 1.05], [0.5, 1.15], [0.5, 1.3], [5.0, 1.05], [np.nan, 1.05]]
    assert mask(points).tolist() == [True, True, False, False, False]


def test_clusters_split_by_gap_and_drop_small_ones():
    line = np.column_stack([np.arange(0.0, 0.5, 0.05), np.zeros(10)])
    points = np.vstack([line, line + [2.0, 0.0], [[5.0, 5.0]]])
    clusters = cluster_points(points, distance_m=0.2, min_points=3)
    assert sorted(len(c.indices) for c in clusters) == [10, 10]
    np.testing.assert_allclose(sorted(c.centre[0] for c in clusters), [0.225, 2.225])


def test_near_side_points_give_the_disc_centre():
    # Points a lidar at the origin sees on a disc of radius 0.3 at (3, 0).
    centre, radius = np.array([3.0, 0.0]), 0.3
    sim_rays = np.linspace(-0.2, 0.2, 401)
    directions = np.column_stack([np.cos(sim_rays), np.sin(sim_rays)])
    b = directions @ -centre
    disc = b * b - (centre @ centre - radius ** 2)
    ok = disc >= 0
    points = directions[ok] * (-b[ok] - np.sqrt(disc[ok]))[:, None]
    (cluster,) = cluster_points(points, 0.2, 3, sensor_xy=(0.0, 0.0),
                                near_side_offset=math.pi / 4)
    np.testing.assert_allclose(cluster.centre, centre, atol=0.02)
    assert cluster.radius == pytest.approx(radius, abs=0.03)


def disc_scan(centre, radius=0.25, sensor=(0.0, 0.0), rays=720):
    """Near-side points of a disc seen from ``sensor``."""
    angles = np.linspace(-math.pi, math.pi, rays, endpoint=False)
    directions = np.column_stack([np.cos(angles), np.sin(angles)])
    oc = np.asarray(sensor) - np.asarray(centre)
    b = directions @ oc
    disc = b * b - (oc @ oc - radius ** 2)
    ok = disc >= 0
    return np.asarray(sensor) + directions[ok] * (-b[ok] - np.sqrt(disc[ok]))[:, None]


def constant_velocity_tracks(velocity=(0.5, -0.3), scans=15):
    obstacle_tracks = MovingObstacleTracks()
    for k in range(scans):
        centre = np.array([3.0, 1.0]) + np.asarray(velocity) * SCAN_DT * k
        obstacle_tracks.update(disc_scan(centre), SCAN_DT * k, sensor_xy=(0.0, 0.0))
    return obstacle_tracks


def test_prediction_follows_constant_velocity_with_growing_radius():
    obstacle_tracks = constant_velocity_tracks()
    (track,) = obstacle_tracks.moving_tracks()
    n, dt = 20, 0.1
    predicted = obstacle_tracks.predict(n, dt)
    assert predicted.shape == (1, n + 1, 3)
    k = np.arange(n + 1)[:, None]
    np.testing.assert_allclose(predicted[0, :, :2], track.position + track.velocity * k * dt)
    np.testing.assert_allclose(track.velocity, [0.5, -0.3], atol=0.05)
    radii = predicted[0, :, 2]
    assert np.all(np.diff(radii) >= 0.0) and radii[-1] > radii[0]
    assert radii[0] >= track.radius
    cfg = obstacle_tracks.config
    assert radii.max() <= track.radius + cfg.max_inflation_m + 1e-12


def test_prediction_from_a_later_stamp_starts_ahead():
    obstacle_tracks = constant_velocity_tracks()
    (track,) = obstacle_tracks.moving_tracks()
    later = obstacle_tracks.predict(5, 0.1, stamp_s=obstacle_tracks.stamp_s + 0.25)
    np.testing.assert_allclose(later[0, 0, :2], track.position + 0.25 * track.velocity)


def test_pack_slots_keeps_nearest_and_fills_far_sentinels():
    obstacle_tracks = constant_velocity_tracks()
    predicted = obstacle_tracks.predict(10, 0.1)
    packed, used = pack_obstacle_slots(predicted, slots=3, robot_xy=(1.0, 2.0))
    assert packed.shape == (3, 11, 3) and used == 1
    np.testing.assert_array_equal(packed[0], predicted[0])
    np.testing.assert_array_equal(packed[1:, :, 0], 1.0 + SENTINEL_DISTANCE_M)
    np.testing.assert_array_equal(packed[1:, :, 1], 2.0 + SENTINEL_DISTANCE_M)
    assert np.all(packed[1:, :, 2] == 0.0)
    far = predicted + [10.0, 0.0, 0.0]
    packed, used = pack_obstacle_slots(np.concatenate([far, predicted]), 1)
    assert used == 1
    np.testing.assert_array_equal(packed[0], predicted[0])
    empty, used = pack_obstacle_slots(obstacle_tracks.predict(0, 0.1)[:0], 2)
    assert empty.shape == (2, 1, 3) and used == 0


def test_unseen_track_times_out_and_ids_are_not_reused():
    obstacle_tracks = constant_velocity_tracks()
    old_id = obstacle_tracks.tracks[0].id
    obstacle_tracks.update(np.zeros((0, 2)), obstacle_tracks.stamp_s + 1.0)
    assert obstacle_tracks.tracks == []
    obstacle_tracks.update(disc_scan((3.0, 1.0)), obstacle_tracks.stamp_s + 0.1)
    assert [t.id for t in obstacle_tracks.tracks] == [old_id + 1]


def test_nan_empty_and_malformed_scans_do_not_raise():
    obstacle_tracks = constant_velocity_tracks()
    stamp = obstacle_tracks.stamp_s
    points = disc_scan((3.0 + 0.5 * SCAN_DT * 15, 1.0 - 0.3 * SCAN_DT * 15))
    with_nans = np.vstack([points, [[np.nan, 1.0], [np.inf, -np.inf]]])
    kept = obstacle_tracks.update(with_nans, stamp + 0.1, sensor_xy=(0.0, 0.0))
    assert np.all(np.isfinite(kept))
    assert len(obstacle_tracks.moving_tracks()) == 1
    for bad in (np.zeros((0, 2)), [], None, np.full((5, 2), np.nan), 'scan', [[1.0]],
                np.zeros((4, 3))):
        out = obstacle_tracks.update(bad, stamp + 0.2)
        assert out.ndim == 2 and out.shape[1] == 2
    obstacle_tracks.update(points, math.nan)
    obstacle_tracks.update(points, None)
    assert len(obstacle_tracks.tracks) == 1


def test_repeated_stamp_is_ignored_and_backwards_time_resets():
    obstacle_tracks = constant_velocity_tracks()
    before = [(t.id, t.state.copy()) for t in obstacle_tracks.tracks]
    # same stamp: ignored
    obstacle_tracks.update(disc_scan((5.0, 5.0)), obstacle_tracks.stamp_s)
    assert [(t.id, t.state.tolist()) for t in obstacle_tracks.tracks] == \
        [(i, s.tolist()) for i, s in before]
    obstacle_tracks.update(disc_scan((3.0, 1.0)), 0.05)                      # backwards: reset
    assert obstacle_tracks.stamp_s == 0.05
    assert len(obstacle_tracks.tracks) == 1 and obstacle_tracks.tracks[0].id > before[0][0]
    assert obstacle_tracks.moving_tracks() == []


def test_huge_time_gap_deletes_tracks_instead_of_extrapolating():
    obstacle_tracks = constant_velocity_tracks()
    obstacle_tracks.update(disc_scan((3.0, 1.0)), obstacle_tracks.stamp_s + 1e9)
    assert len(obstacle_tracks.tracks) == 1 and obstacle_tracks.tracks[0].hits == 1
    assert np.all(np.isfinite(obstacle_tracks.tracks[0].state))


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.floats(allow_nan=True, allow_infinity=True, width=32),
                          st.lists(st.one_of(st.floats(-20, 20, width=32), st.just(math.nan)),
                                   min_size=0, max_size=60)),
                min_size=1, max_size=8))
def test_arbitrary_scans_never_raise_and_predict_finite(scans):
    obstacle_tracks = MovingObstacleTracks()
    for stamp, coords in scans:
        points = np.array(coords[:len(coords) // 2 * 2], dtype=float).reshape(-1, 2)
        kept = obstacle_tracks.update(points, stamp)
        assert kept.ndim == 2 and kept.shape[1] == 2 and np.all(np.isfinite(kept))
    predicted = obstacle_tracks.predict(10, 0.1)
    assert predicted.shape[1:] == (11, 3) and np.all(np.isfinite(predicted))


def test_moving_track_points_are_kept_apart_with_the_track_velocity():
    person = ObstacleSpec(0.25, np.array([[4.0, 2.5], [4.0, 7.0]]), speed=0.8)
    sim = simulated_world([person])
    obstacle_tracks = MovingObstacleTracks(static_mask=mask_of(sim))
    run_scans(sim, obstacle_tracks, 1.0)
    people = obstacle_tracks.moving_points
    assert len(people) >= 3
    assert np.all(np.hypot(*(people[:, :2] - sim.obstacles[0].xy).T) < 0.3)
    np.testing.assert_allclose(people[:, 2:] - obstacle_tracks.moving_tracks()[0].velocity, 0.0)
    assert abs(people[0, 3] - 0.8) < 0.2 and abs(people[0, 2]) < 0.2


def test_a_new_track_and_one_unsure_of_its_speed_are_among_the_maybe_moving_points():
    # a person walking out of the robot's disc starts a new track: while it is unconfirmed,
    # or its speed is over the threshold but not yet sure, its points are for the hard
    # checks too (and still static points); a standing one's leave them once confirmed
    walker = ObstacleSpec(0.25, np.array([[4.0, 2.5], [4.0, 7.0]]), speed=0.8)
    stander = ObstacleSpec(0.25, np.array([[6.0, 5.5], [6.0, 5.5]]), speed=0.0)
    sim = simulated_world([walker, stander])
    obstacle_tracks = MovingObstacleTracks(static_mask=mask_of(sim))

    def near(points, k):
        return int((np.hypot(*(points[:, :2] - sim.obstacles[k].xy).T) < 0.3).sum())
    states = []

    def record(static):
        maybe = obstacle_tracks.maybe_moving_points
        assert all(np.isclose(static, p).all(axis=1).any() for p in maybe[:, :2])
        states.append((near(maybe, 0), near(obstacle_tracks.moving_points, 0), near(maybe, 1)))
    run_scans(sim, obstacle_tracks, 2.0, every_scan=record)
    walker_maybe, walker_moving, stander_maybe = zip(*states)
    assert walker_maybe[0] >= 3 and stander_maybe[0] >= 3         # both new: either may move
    first_moving = next(k for k, n in enumerate(walker_moving) if n)
    assert all(walker_maybe[k] >= 3 for k in range(first_moving)), states    # no gap between
    assert all(n == 0 for n in stander_maybe[5:]), states          # confirmed, standing


def test_a_walker_passing_an_unmapped_object_never_hides_it():
    # An unmapped box 0.25 m beside the walker's line: each scan near it merges the walker
    # and the box into one cluster (gap < cluster_distance_m); the box must stay a point.
    sensor = np.array([2.0, 4.0])
    box = np.column_stack([np.full(4, 3.5), np.linspace(4.6, 4.75, 4)])
    arc = np.radians(np.linspace(120.0, 240.0, 7))            # the walker's near side
    obstacle_tracks = MovingObstacleTracks()
    merged = 0
    for k in range(45):
        walker = np.array([4.0, 2.5 + 0.08 * k])             # +y at 0.8 m/s
        person = walker + 0.25 * np.column_stack([np.cos(arc), np.sin(arc)])
        static = obstacle_tracks.update(np.vstack([person, box]), 0.1 * k, sensor_xy=sensor)
        near = np.min(np.hypot(*(person[:, None] - box[None]).T)) < 0.3
        if near and obstacle_tracks.moving_tracks():
            merged += 1
            assert all(np.min(np.hypot(*(static - b).T)) < 1e-9 for b in box), k
            assert not any(np.min(np.hypot(*(static - p).T)) < 1e-9 for p in person), k
    assert merged >= 3
    walker_track = nearest_track(obstacle_tracks, walker)
    assert walker_track.moving and abs(walker_track.velocity[1] - 0.8) < 0.15


def test_a_slower_person_a_walker_overtakes_stays_in_the_hard_checks_on_one_track():
    # B walks at 0.3 m/s (a track that may be moving), A overtakes it at 0.8 m/s close
    # enough that their points make one cluster, which A's track takes: the rest of it is
    # B's, and must keep B's track and stay among the points the hard checks see.
    sensor = np.array([6.0, 4.0])

    def near_side(centre):
        ahead = math.atan2(*(sensor - centre)[::-1]) + np.radians(np.linspace(-60, 60, 7))
        return centre + 0.25 * np.column_stack([np.cos(ahead), np.sin(ahead)])
    obstacle_tracks = MovingObstacleTracks()
    b_tracks, overtaken = set(), 0
    for k in range(50):
        a, b = np.array([4.0, 1.0 + 0.08 * k]), np.array([4.45, 2.5 + 0.03 * k])
        points_a, points_b = near_side(a), near_side(b)
        obstacle_tracks.update(np.vstack([points_a, points_b]), 0.1 * k, sensor_xy=sensor)
        checked = np.vstack([obstacle_tracks.moving_points, obstacle_tracks.maybe_moving_points])
        assert all(np.min(np.hypot(*(checked[:, :2] - p).T)) < 1e-9 for p in points_b), k
        b_tracks.add(nearest_track(obstacle_tracks, b).id)
        walker = nearest_track(obstacle_tracks, a)
        overtaken += bool(walker.moving and len(cluster_points(
            np.vstack([points_a, points_b]), MovingObstacleConfig().cluster_distance_m)) == 1)
    assert overtaken >= 3 and len(b_tracks) == 1


def on(points, among):
    """Tell whether each of ``points`` (K, 2) is one of ``among`` (M, >=2)."""
    if len(among) == 0:
        return np.zeros(len(points), dtype=bool)
    return np.hypot(*(points[:, None, :] - among[None, :, :2]).transpose(2, 0, 1)).min(
        axis=1) < 1e-9


def test_an_unmapped_box_a_walker_passes_keeps_its_static_track_and_points():
    # A walker at 1 m/s passes 0.10 m from an unmapped 0.3 m box 2 m ahead of the lidar
    # (8 to 9 points). Near x = 4 their points make one cluster, which the box's own static
    # track wins at first: its part stays the box's, the rest the walker's.
    x0, y0, x1, y1 = 3.85, 3.85, 4.15, 4.15
    walker = ObstacleSpec(0.25, np.array([[2.6, 4.5], [8.0, 4.5]]), speed=1.0)
    sim = simulated_world([walker], rectangles=[(x0, y0, x1, y1)])
    empty_room = occupancy_from_rectangles((10.0, 8.0), 0.05, [])
    obstacle_tracks = MovingObstacleTracks(
        static_mask=StaticMapMask(empty_room.occupied_mask(), (0.0, 0.0), 0.05))
    box_speeds, walker_ids, merged = [], set(), 0

    def check(static):
        nonlocal merged
        hits, k = sim.scan().hits_xy, round(sim.time_s / SCAN_DT)
        on_box = ((hits[:, 0] > x0 - 0.01) & (hits[:, 0] < x1 + 0.01)
                  & (hits[:, 1] > y0 - 0.01) & (hits[:, 1] < y1 + 0.01))
        assert on_box.sum() >= 8
        assert on(hits[on_box], static).all(), k
        assert not on(hits[on_box], obstacle_tracks.moving_points).any(), k
        box_speeds.append(nearest_track(obstacle_tracks, (4.0, 4.0)).speed)
        walker_track = nearest_track(obstacle_tracks, sim.obstacles[0].xy)
        if walker_track.moving:
            walker_ids.add(walker_track.id)
        on_walker = np.hypot(*(hits - sim.obstacles[0].xy).T) < 0.3
        merged += len(cluster_points(hits[on_box | on_walker],
                                     MovingObstacleConfig().cluster_distance_m)) == 1
    run_scans(sim, obstacle_tracks, 2.2, every_scan=check)
    assert merged >= 5, merged
    assert max(box_speeds) < obstacle_tracks.config.speed_threshold_mps, box_speeds
    assert len(walker_ids) == 1, walker_ids


def test_pack_slots_per_stage_keeps_the_person_the_robot_reaches_first():
    stages = 21
    t = 0.1 * np.arange(stages)[:, None]
    robot = np.column_stack([0.4 * t[:, 0], np.zeros(stages)])      # guessed: +x, 0.4 m/s

    def walker(start, velocity):
        return np.column_stack([np.asarray(start) + t * velocity, np.full(stages, 0.25)])
    beside = [walker([0.0, y], [0.0, 0.0]) for y in (0.9, -0.9, 1.2)]   # near now, aside
    coming = walker([2.6, 0.0], [-0.6, 0.0])                 # meets the robot at t ~ 2 s
    discs = np.array(beside + [coming])
    packed, used = pack_obstacle_slots(discs, 3, robot)
    assert used == 3
    np.testing.assert_array_equal(packed[:, 0], discs[:3, 0])            # now: the three aside
    assert any(np.array_equal(packed[i, -1], coming[-1]) for i in range(3))   # then: it
    # ranked by distance from where the robot is now, it never gets a slot
    by_now, _ = pack_obstacle_slots(discs, 3, robot[0])
    assert not any(np.array_equal(by_now[i], coming) for i in range(3))
