"""Replanner: a_star_node's policy (when to replan, which obstacles to keep), without ROS."""

import subprocess
import sys

from a_star_mpc_planner.planning.a_star import path_is_collision_free
from a_star_mpc_planner.planning.a_star_node_config import AStarNodeConfig
from a_star_mpc_planner.planning.costmap import Costmap
from a_star_mpc_planner.planning.replanner import Replanner
import numpy as np
import pytest

RES = 0.05
START = (1.0, 2.5)
GOAL = (9.0, 2.5)
NEAR_WALL_GOAL = (5.0, 4.775)        # 0.2 m from the top wall's cell centres (y 4.975)
# A 0.3 m cluster on the straight path START -> GOAL.
CLUSTER = np.array([[5.0 + dx, 2.5 + dy] for dx in (-0.15, 0.0, 0.15)
                    for dy in (-0.15, 0.0, 0.15)])


def _costmap():
    """10 m x 5 m, walled, otherwise free."""
    data = np.zeros((100, 200), dtype=np.int8)
    data[[0, -1], :] = 100
    data[:, [0, -1]] = 100
    return Costmap.from_occupancy(data, RES, (0.0, 0.0))


def _ready(goal=GOAL, **config):
    """Return a replanner with map, pose and goal, and its first (new-goal) outcome."""
    replanner = Replanner(AStarNodeConfig(**config))
    replanner.on_map(_costmap())
    replanner.on_pose(START)
    replanner.on_goal(goal)
    return replanner, replanner.update(0.0)


def test_reports_what_is_missing_before_it_can_plan():
    replanner = Replanner()
    outcome = replanner.update(0.0)
    assert (outcome.state, outcome.reason, outcome.trigger) == ('IDLE', 'no goal yet',
                                                                'periodic')
    replanner.on_goal(GOAL)
    outcome = replanner.update(0.0)
    assert (outcome.state, outcome.trigger) == ('WAITING', 'new goal')
    assert outcome.reason == 'waiting for map and odometry'
    assert not outcome.planned and replanner.status['plans'] == 0
    replanner.on_map(_costmap())
    assert replanner.update(0.0).reason == 'waiting for odometry'
    replanner.on_pose(START)                 # the first pose, with a goal: replans at once
    outcome = replanner.update(0.0)
    assert (outcome.state, outcome.trigger) == ('PLANNED', 'first odometry')
    np.testing.assert_allclose(outcome.path[[0, -1]], [START, GOAL], atol=1e-9)


def test_replans_at_once_on_a_new_goal_or_map_and_periodically_otherwise():
    replanner, outcome = _ready(replan_rate_hz=2.0, skip_valid_replans=False)
    assert (outcome.state, outcome.trigger) == ('PLANNED', 'new map')    # the first event
    assert replanner.update(0.1) is None
    assert not replanner.on_goal(GOAL)                   # the same goal again: no replan
    assert replanner.update(0.2) is None
    assert replanner.update(0.5).trigger == 'periodic'   # 1 / replan_rate_hz after the last
    assert replanner.update(0.9) is None
    assert replanner.on_goal((8.0, 2.0))
    assert replanner.update(0.9).trigger == 'new goal'
    replanner.on_map(_costmap())
    assert replanner.update(1.0).trigger == 'new map'
    assert replanner.update(1.4) is None and replanner.update(1.5).trigger == 'periodic'
    assert replanner.status['plans'] == 5 and replanner.status['failures'] == 0


def test_the_periodic_rate_follows_a_config_change_and_the_poll_keeps_up():
    replanner, _ = _ready(replan_rate_hz=1.0, skip_valid_replans=False)
    replanner.config = AStarNodeConfig(replan_rate_hz=10.0, skip_valid_replans=False)
    assert replanner.update(0.1).trigger == 'periodic'
    assert replanner.poll_period_s <= 0.5 / 10.0
    assert Replanner(AStarNodeConfig(replan_rate_hz=0.05)).poll_period_s == pytest.approx(0.1)


def test_a_blocking_obstacle_replans_at_once_around_it():
    replanner, first = _ready()
    assert np.abs(first.path[:, 1] - 2.5).max() < 1e-6       # straight before
    assert replanner.on_obstacles(0.1, CLUSTER)
    outcome = replanner.update(0.1)
    assert outcome.trigger == 'obstacle on the path'
    blocked = _costmap().with_points(CLUSTER)
    assert path_is_collision_free(blocked, outcome.path)
    assert np.abs(outcome.path[:, 1] - 2.5).max() > 0.3
    assert outcome.costmap_changed and outcome.costmap.lethal.sum() == blocked.lethal.sum()
    # The same points again no longer block the new path: no further replan.
    assert not replanner.on_obstacles(0.2, CLUSTER)
    assert replanner.update(0.2) is None


def test_points_near_the_path_that_leave_it_free_do_not_replan():
    replanner, first = _ready()
    beside = np.array([[5.0, 2.5 + 0.3]])    # within points_near_path's reach, path still free
    assert not path_is_collision_free(_costmap().with_points(beside + [0.0, -0.1]), first.path)
    assert path_is_collision_free(_costmap().with_points(beside), first.path)
    assert not replanner.on_obstacles(0.1, beside)
    assert replanner.update(0.1) is None


def test_obstacle_points_older_than_the_timeout_are_forgotten():
    replanner, _ = _ready(obstacle_timeout=1.0)
    replanner.on_obstacles(0.0, CLUSTER)
    assert replanner.update(0.0).trigger == 'obstacle on the path'
    base = _costmap().lethal.sum()
    assert replanner.live_costmap(1.0).lethal.sum() > base
    assert replanner.live_costmap(1.01).lethal.sum() == base
    outcome = replanner.update(1.5)                          # periodic, points too old
    assert outcome.trigger == 'periodic'
    assert np.abs(outcome.path[:, 1] - 2.5).max() < 1e-6    # straight again
    assert outcome.costmap_changed                           # back to the map's costmap
    assert replanner.update(2.5) is None                     # path valid, nothing freed


def test_a_goal_near_a_wall_is_moved_and_reported_once_per_goal():
    replanner, outcome = _ready(goal=NEAR_WALL_GOAL, skip_valid_replans=False)
    assert outcome.state == 'PLANNED'
    move = outcome.goal_move
    np.testing.assert_array_equal(move.requested, NEAR_WALL_GOAL)
    np.testing.assert_array_equal(move.used, outcome.path[-1])
    assert move.used[1] < NEAR_WALL_GOAL[1]                  # away from the wall
    assert move.shift_m == pytest.approx(np.hypot(*(move.used - NEAR_WALL_GOAL)))
    assert 0.0 < move.shift_m <= 0.3                         # within goal_tolerance
    assert outcome.goal_move_is_new
    status = replanner.status
    assert status['goal_requested'] == '5.000, 4.775'
    assert status['goal_used'] == f'{move.used[0]:.3f}, {move.used[1]:.3f}'
    assert status['goal_moved_m'] == round(move.shift_m, 3)
    again = replanner.update(1.0)                            # periodic: still moved, not new
    assert again.goal_move is not None and not again.goal_move_is_new
    replanner.on_goal(GOAL)
    free = replanner.update(1.0)
    assert free.goal_move is None and not free.goal_move_is_new
    assert replanner.status['goal_used'] == '9.000, 2.500'
    assert replanner.status['goal_moved_m'] == 0.0
    replanner.on_goal(NEAR_WALL_GOAL)                        # sent again after another goal
    assert replanner.update(1.0).goal_move_is_new


def test_a_periodic_replan_is_skipped_only_while_the_path_stays_good():
    replanner, first = _ready(replan_rate_hz=1.0, obstacle_timeout=10.0)
    beside = np.array([[5.0, 3.3], [5.0, 3.35]])           # near the path, leaves it free
    assert not replanner.on_obstacles(0.5, beside)
    assert replanner.update(1.0) is None                    # valid, only costlier nearby
    assert replanner.status['skipped_replans'] == 1
    replanner.on_pose((3.0, 2.5 + 0.4))                     # 0.4 m off: still close enough
    assert replanner.update(2.0) is None
    replanner.on_obstacles(2.5, beside[:1])                 # a cell freed: may be cheaper now
    assert replanner.update(3.0).trigger == 'periodic'
    assert replanner.update(4.0) is None
    replanner.on_pose((3.0, 2.9 + 0.6))                     # beyond max_path_deviation
    assert replanner.update(5.0).trigger == 'periodic'
    assert replanner.on_goal((8.0, 2.0)) and replanner.update(5.1).trigger == 'new goal'
    assert replanner.status['skipped_replans'] == 3


def test_moving_tracks_are_left_out_of_the_live_costmap():
    replanner, first = _ready()
    person = CLUSTER - [2.0, 0.0]
    for k in range(8):                                      # walks across the path at 1 m/s
        stamp = 0.1 * k
        walked = person + [0.0, -1.5 + 1.0 * stamp]
        replanner.on_obstacles(stamp, walked)
    assert replanner.moving_tracks == 1
    assert replanner.live_costmap(0.7).live_cells == 0      # the person is not a wall
    still = Replanner(AStarNodeConfig(ignore_moving_obstacles=False))
    still.on_map(_costmap())
    still.on_obstacles(0.7, walked)
    assert still.moving_tracks == 0 and still.live_costmap(0.7).live_cells == len(walked)


def test_failures_empty_the_path_and_give_the_reason():
    replanner, _ = _ready()
    replanner.on_goal((50.0, 2.5))
    outcome = replanner.update(0.0)
    assert outcome.state == 'FAILED' and 'off the map' in outcome.reason
    assert replanner.path.shape == (0, 2) and outcome.goal_move is None
    assert replanner.status['failures'] == 1
    assert replanner.status['goal_used'] == 'none (no plan)'
    assert not replanner.on_obstacles(0.1, CLUSTER)          # nothing to block


def test_a_planner_error_is_a_failure_not_an_exception():
    replanner, _ = _ready(skip_valid_replans=False)

    class Broken:
        """A planner config whose fields raise, as a planner bug would."""

        def __getattr__(self, name):
            raise RuntimeError('boom')

    replanner.planner_config = Broken()
    outcome = replanner.update(10.0)
    assert outcome.state == 'FAILED'
    assert outcome.reason == 'planner error: RuntimeError: boom'
    assert replanner.path.shape == (0, 2)


def test_the_replanner_and_the_node_configs_import_without_ros():
    code = ('import sys, a_star_mpc_planner.planning.replanner, '
            'a_star_mpc_planner.simulation.sim_node_config; '
            'sys.exit(any(m.split(".")[0] == "rclpy" for m in sys.modules))')
    assert subprocess.run([sys.executable, '-c', code]).returncode == 0
