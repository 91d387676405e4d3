"""The crowd metrics: collisions by fault, distances, personal-space time, irregularity, T/T0."""

import math

from a_star_mpc_planner.simulation.crowd_metrics import (contacts, crowd_metrics,
                                                         CrowdRecording, turning,
                                                         world_velocity)
import numpy as np
import pytest

DT = 0.1
R_ROBOT, R_PERSON = 0.2, 0.25


def straight(n, speed, x0=0.0):
    """Robot samples along +x at ``speed``: times, positions, world velocities."""
    t = DT * np.arange(n)
    xy = np.column_stack([x0 + speed * t, np.zeros(n)])
    return t, xy, np.tile([speed, 0.0], (n, 1))


def test_a_contact_is_robot_at_fault_only_when_the_robot_moves_towards_the_person():
    t, xy, v = straight(30, 0.4)
    ahead = np.column_stack([np.full(30, 1.5), np.zeros(30)])[:, None]     # standing ahead
    found = contacts(xy, v, ahead, [R_PERSON], R_ROBOT, t)
    assert [(c.person, c.robot_at_fault) for c in found] == [(0, True)]
    assert found[0].time_s == pytest.approx(2.7)      # 1.5 - 0.45 = 1.05 m: 0.4 m/s x 2.7 s
    # a still robot, a person walking into it: the person's fault
    still = np.zeros((30, 2))
    walker = np.column_stack([2.0 - 0.8 * t, np.zeros(30)])[:, None]
    found = contacts(np.zeros((30, 2)), still, walker, [R_PERSON], R_ROBOT, t)
    assert [c.robot_at_fault for c in found] == [False]
    # the robot walking away, a faster person catching up from behind: the person's fault
    behind = np.column_stack([-1.0 + 1.2 * t, np.zeros(30)])[:, None]
    found = contacts(xy, v, behind, [R_PERSON], R_ROBOT, t)
    assert [c.robot_at_fault for c in found] == [False]
    # a contact that lasts counts once; an absent person (NaN) never touches
    gone = walker.copy()
    gone[:, 0] = np.nan
    assert contacts(np.zeros((30, 2)), still, np.concatenate([walker, gone], axis=1),
                    [R_PERSON, R_PERSON], R_ROBOT, t)[0].person == 0
    assert len(contacts(np.zeros((30, 2)), still, walker, [R_PERSON], R_ROBOT, t)) == 1


def test_contact_detail_says_how_long_the_person_was_there_how_far_they_came_and_who_closed_in():
    t, xy, v = straight(30, 0.4)
    still = np.zeros((30, 2))
    walker = np.column_stack([2.0 - 0.8 * t, np.zeros(30)])[:, None]
    walker[:5] = np.nan                                   # there from 0.5 s on
    found = contacts(still, still, walker, [R_PERSON], R_ROBOT, t)
    assert len(found) == 1 and found[0].mover == 'person'
    assert found[0].seen_s == pytest.approx(found[0].time_s - 0.5)
    came = 2.0 - 0.8 * 0.5 - R_PERSON - R_ROBOT             # where it was at 0.5 s
    assert found[0].came_gap_m == pytest.approx(came)
    assert found[0].person_closing_mps == pytest.approx(0.8)
    assert found[0].robot_speed_mps == 0.0
    ahead = np.column_stack([np.full(30, 1.5), np.zeros(30)])[:, None]
    robot = contacts(xy, v, ahead, [R_PERSON], R_ROBOT, t)[0]
    assert robot.mover == 'robot' and robot.robot_closing_mps == pytest.approx(0.4)
    head_on = contacts(xy, v, np.column_stack([2.0 - 0.8 * t, np.zeros(30)])[:, None],
                       [R_PERSON], R_ROBOT, t)[0]
    assert head_on.mover == 'both' and head_on.robot_at_fault


def test_a_contact_with_a_person_there_less_than_min_seen_is_not_counted():
    n = 30
    t = DT * np.arange(n)
    still = np.zeros((n, 2))
    popping = np.full((n, 1, 2), np.nan)                  # appears on the robot at 1 s
    popping[10:, 0] = [0.3, 0.0]
    walker = np.column_stack([2.0 - 0.8 * t, np.zeros(n)])[:, None]   # there from 0 s
    people = np.concatenate([popping, walker], axis=1)
    radii = [R_PERSON, R_PERSON]
    assert crowd_metrics(t, still, still, people, radii, R_ROBOT, still
                         ).person_at_fault_collisions == 2
    counted = crowd_metrics(t, still, still, people, radii, R_ROBOT, still, min_seen_s=1.0)
    assert counted.person_at_fault_collisions == 1        # the walker, there for 1.7 s


def test_distances_and_personal_space_time():
    n = 50
    t = DT * np.arange(n)
    robot = np.zeros((n, 2))
    velocity = np.zeros((n, 2))
    velocity[:20] = [0.3, 0.0]                        # moving for the first 2 s, then still
    person = np.full((n, 1, 2), np.nan)               # absent, then passes at 0.3 m gap
    person[10:40, 0] = [0.0, 0.75]                    # edge gap 0.75 - 0.45 = 0.30 m
    person[30:40, 0] = [0.0, 0.6]                     # later 0.15 m, with the robot still
    m = crowd_metrics(t, robot, velocity, person, [R_PERSON], R_ROBOT, robot,
                      time_to_goal_s=4.0, baseline_time_s=2.5)
    assert m.least_person_distance_m == pytest.approx(0.15)
    assert m.least_person_distance_moving_m == pytest.approx(0.30)
    assert m.personal_space_s == pytest.approx(3.0)   # samples 10..39, 0.1 s each
    assert m.time_ratio == pytest.approx(1.6)
    assert m.robot_at_fault_collisions == m.person_at_fault_collisions == 0
    nobody = crowd_metrics(t, robot, velocity, np.zeros((n, 0, 2)), [], R_ROBOT, robot)
    assert nobody.least_person_distance_m == math.inf and not nobody.goal_reached
    assert nobody.as_dict()['least_person_distance_m'] is None
    assert math.isnan(nobody.time_ratio) and nobody.as_dict()['time_ratio'] is None


def test_path_irregularity_is_the_heading_change_beyond_the_paths_own():
    x = np.linspace(0.0, 4.0, 401)
    path = np.column_stack([x, np.zeros_like(x)])
    assert turning(path) == pytest.approx((0.0, 4.0))
    corner = np.vstack([path, np.column_stack([np.full(100, 4.0), np.linspace(0.01, 1.0, 100)])])
    turn, length = turning(corner)
    assert turn == pytest.approx(math.pi / 2, abs=1e-6) and length == pytest.approx(5.0)
    # a robot weaving +-0.1 m about a straight path: four direction changes a metre
    weave = np.column_stack([x, 0.1 * np.sign(np.sin(np.pi * x)) * np.minimum(
        1.0, np.abs(np.sin(np.pi * x)) * 20)])
    t = DT * np.arange(len(x))
    people = np.zeros((len(x), 0, 2))
    irregular = crowd_metrics(t, weave, np.zeros_like(weave), people, [], R_ROBOT, path)
    smooth = crowd_metrics(t, path, np.zeros_like(path), people, [], R_ROBOT, path)
    assert smooth.path_irregularity_rad_per_m == pytest.approx(0.0, abs=1e-9)
    assert irregular.path_irregularity_rad_per_m > 1.0
    # following the corner path exactly is no irregularity, only the path's own turning
    t = DT * np.arange(len(corner))
    along = crowd_metrics(t, corner, np.zeros_like(corner), np.zeros((len(corner), 0, 2)), [],
                          R_ROBOT, corner)
    assert along.path_irregularity_rad_per_m == pytest.approx(0.0, abs=1e-9)


def test_recording_collects_samples_and_world_velocity():
    recording = CrowdRecording([R_PERSON], R_ROBOT)
    for k in range(20):
        state = [0.05 * k, 0.0, math.pi / 2, 0.5, 0.0, 0.0]       # facing +y, moving +y
        np.testing.assert_allclose(world_velocity(state), [0.0, 0.5], atol=1e-12)
        recording.add(DT * k, state[:2], world_velocity(state), [[0.05 * k, 0.5]])
    m = recording.metrics(np.zeros((0, 2)), time_to_goal_s=None)
    assert m.least_person_distance_m == pytest.approx(0.05)
    assert m.least_person_distance_moving_m == pytest.approx(0.05)
    assert m.personal_space_s == pytest.approx(1.9) and not m.goal_reached
