"""YIELD: the behaviour alone, and in closed loop (Navigator + Simulator in process, no DDS)."""

import numpy as np
import pytest

from a_star_mpc_planner.simulation.worlds import ObstacleSpec, occupancy_from_rectangles, World
from a_star_mpc_planner.control.mpc_node_config import MPCNodeConfig
from a_star_mpc_planner.control.navigator import Navigator, NavState
from a_star_mpc_planner.control.yielding import path_ahead, YieldBehaviour, YieldConfig
from a_star_mpc_planner.simulation.simulator import SimConfig, Simulator
from a_star_mpc_planner.control.mpc.registry import parameter_groups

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


def test_yield_checks_every_crossing_track_not_only_the_nearest():
    from types import SimpleNamespace
    behaviour = YieldBehaviour(YieldConfig())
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
    step = behaviour.check(0.0, state, path, plan, discs, ['scan/0', 'scan/1'], 0.2,
                           (0.45, 0.45, dt), None)
    assert step is not None and 'scan/1' in step.reason, 'the crossing walker was missed'
    assert 'overlaps' in step.reason
    alone = YieldBehaviour(YieldConfig()).check(0.0, state, path, plan, discs[:1],
                                                ['scan/0'], 0.2, (0.45, 0.45, dt), None)
    assert alone is None                        # the plan passes the standing one safely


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
    behaviour = YieldBehaviour(YieldConfig())
    path = np.column_stack([np.linspace(0.0, 5.0, 51), np.zeros(51)])
    discs = lanes_scene()
    limits = (0.45, 0.2, 0.1, 1.0)
    step = behaviour.check(0.0, np.zeros(6), path, None, discs,
                           ['scan/0', 'scan/1', 'scan/2'], 0.2, limits, None)
    assert step is not None and 'solve failed' in step.reason
    target = behaviour._target
    assert target is not None and target[1] > 1.0, f'stayed within one step: {target}'
    score = behaviour._spot_scores(np.zeros(6), target[None], discs, 0.2, limits)
    assert score[0] >= YieldConfig().clearance_m     # clear all the way there
    assert step.command[1] > 0.0 and step.command[2] > 0.0   # goes left, turning to it


def test_a_far_spot_behind_a_wall_is_not_a_place_to_wait():
    from a_star_mpc_planner.control.wait_spots import spot_scores, transit
    state = np.zeros(6)
    spots = np.array([[0.0, 0.0], [0.0, 1.5], [0.0, -1.5]])
    wall = np.column_stack([np.linspace(-1.0, 1.0, 41), np.full(41, 0.7)])  # between
    path = transit(state, spots, 51, 0.1, (0.45, 0.2, 0.1, 1.0), 1.5, 0.15, 0.375)
    assert np.allclose(path[:, 0], 0.0)                      # every transit starts here
    assert np.allclose(path[1, -1], spots[1], atol=0.05)     # there within the horizon
    score = spot_scores(path, np.zeros((0, 51, 3)), wall, 0.2, 0.1)
    assert score[1] == -np.inf and np.isfinite(score[2])
