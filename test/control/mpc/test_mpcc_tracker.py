"""Behaviour of the MPCC controller (plain Python, no ROS)."""

from dataclasses import replace
import math

import numpy as np
import pytest

from a_star_mpc_planner.common.geometry import distance_to_polyline
from a_star_mpc_planner.mpcc_tracker import MPCCConfig, MPCCResult, MPCCTracker
from a_star_mpc_planner.simulation.closed_loop import closed_loop
from machine_speed import scaled

STRAIGHT = np.column_stack([np.linspace(0.0, 5.0, 51), np.zeros(51)])
AT_ORIGIN = np.zeros(6)


def wall(start, end, step=0.05):
    """Obstacle points every ``step`` metres from ``start`` to ``end``."""
    start, end = np.asarray(start, float), np.asarray(end, float)
    n = int(np.ceil(np.linalg.norm(end - start) / step)) + 1
    return np.linspace(start, end, n)


def config() -> MPCCConfig:
    """Return the defaults, the solve deadline stretched for this machine (answers are tested)."""
    defaults = MPCCConfig()
    return replace(defaults, max_cpu_time=scaled(defaults.max_cpu_time))


@pytest.fixture(scope='module')
def controller():
    return MPCCTracker(config())


@pytest.fixture(autouse=True)
def fresh(controller):
    controller.reset()
    controller.update_config(config())
    controller.update_velocity_limits(vx_max=MPCCConfig().vx_max)


def assert_finite_failure(res, n):
    assert not res.success
    assert res.x_pred.shape == (n + 1, 7) and res.u_opt.shape == (n, 4)
    assert np.all(np.isfinite(res.x_pred)) and np.all(res.u_opt == 0.0)


def test_result_layout(controller):
    n = controller.config.N
    state = np.array([0.1, -0.2, 0.3, 0.2, 0.0, 0.1])
    res = controller.solve(state, STRAIGHT)
    assert isinstance(res, MPCCResult) and res.success, res.status
    assert res.x_pred.shape == (n + 1, 7)
    assert res.u_opt.shape == (n, 4)
    np.testing.assert_allclose(res.x_pred[0, :6], state, atol=1e-6)
    assert res.x_pred[0, 6] == pytest.approx(0.0, abs=1e-6)          # theta_0 = 0
    assert res.progress_m == pytest.approx(res.x_pred[-1, 6] - res.x_pred[0, 6])
    assert res.solve_time_ms > 0.0 and res.iterations > 0 and math.isfinite(res.cost)
    assert res.ref_point.shape == (2,) and res.obstacles_used.shape == (0, 2)
    np.testing.assert_allclose(res.ref_point, [0.1, 0.0], atol=0.02)  # closest point


def test_clear_straight_path_drives_near_vx_max(controller):
    res = controller.solve(AT_ORIGIN, STRAIGHT)
    assert res.success, res.status
    assert res.u_opt[0, 0] > 0.40
    assert np.all(res.u_opt[:, 0] <= controller.config.vx_max + 1e-6)


def test_theta_advances_monotonically(controller):
    res = controller.solve(AT_ORIGIN, STRAIGHT)
    theta = res.x_pred[:, 6]
    assert np.all(np.diff(theta) >= -1e-7)
    assert res.progress_m > 1.0
    assert theta[-1] <= controller.config.vtheta_max * \
        controller.config.N * controller.config.dt + 1e-6


def test_obstacle_on_path_not_run_over(controller):
    """Closed loop towards an obstacle on the path: halts short, never plans through it."""
    obstacle = np.array([[2.0, 0.0]])
    run = closed_loop(controller, AT_ORIGIN, STRAIGHT, obstacle, steps=80)
    keep_out = 0.7 * controller.config.obs_r
    for res in run.results:
        assert res.success, res.status
        assert np.min(np.linalg.norm(res.x_pred[:, :2] - obstacle, axis=1)) > keep_out
    assert not run.reached
    assert 1.0 < run.states[-1, 0] < 2.0 - keep_out                   # went, then halted
    assert abs(run.states[-1, 3]) < 0.05


def test_cold_start_next_to_obstacle_keeps_clear(controller):
    """Starting 1 m from an obstacle at 0.4 m/s: the first (cold) plan must not graze it."""
    obstacle = np.array([[1.0, 0.0]])
    res = controller.solve(np.array([0.0, 0.0, 0.0, 0.4, 0.0, 0.0]), STRAIGHT, obstacle)
    assert res.success, res.status
    assert np.min(np.linalg.norm(res.x_pred[:, :2] - obstacle, axis=1)) > \
        0.7 * controller.config.obs_r
    np.testing.assert_allclose(res.obstacles_used, obstacle)


def test_doorway_and_corridor_passed_at_speed(controller):
    """A 1.0 m doorway (walls 0.5 m from the path) and corridor do not stall the robot."""
    door = np.vstack([wall((2.5, 0.5), (2.5, 2.0)), wall((2.5, -2.0), (2.5, -0.5)),
                      wall((3.0, 0.5), (4.5, 0.5)), wall((3.0, -0.5), (4.5, -0.5))])
    run = closed_loop(controller, AT_ORIGIN, STRAIGHT, door, steps=160)
    assert run.reached and all(r.success for r in run.results)
    crossing = (run.states[:, 0] > 2.2) & (run.states[:, 0] < 4.5)
    assert np.min(run.states[crossing, 3]) > 0.35                      # no stall
    assert run.min_obstacle_distance_m > 0.45
    assert run.time_to_goal_s < 1.1 * 5.0 / controller.config.vx_max + 1.0


def test_velocity_limit_update_caps_command(controller):
    controller.update_velocity_limits(vx_max=0.10)
    res = controller.solve(AT_ORIGIN, STRAIGHT)
    assert res.success, res.status
    assert np.all(res.u_opt[:, 0] <= 0.10 + 1e-6)
    assert np.all(res.x_pred[:, 3] <= 0.10 + 1e-6)
    assert res.u_opt[0, 0] > 0.08                                      # still drives
    controller.update_velocity_limits(vx_max=0.45)
    assert controller.solve(AT_ORIGIN, STRAIGHT).u_opt[0, 0] > 0.40


def test_contour_error_on_curved_path(controller):
    """On an S-curve and on a sharp 90 degree corner the robot stays within 10 cm."""
    s = np.linspace(0.0, 5.0, 80)
    s_curve = np.column_stack([s, 0.6 * np.sin(s * 2.0 * np.pi / 5.0)])
    corner = np.vstack([np.column_stack([np.linspace(0, 2.5, 26), np.zeros(26)]),
                        np.column_stack([np.full(25, 2.5), np.linspace(0.1, 2.5, 25)])])
    for path in (s_curve, corner):
        controller.reset()
        yaw = math.atan2(path[1, 1] - path[0, 1], path[1, 0] - path[0, 0])
        run = closed_loop(controller, [0, 0, yaw, 0, 0, 0], path, steps=160)
        assert run.reached
        assert np.max(distance_to_polyline(run.states[:, :2], path)) < 0.10
        assert max(r.contour_error_m for r in run.results) < 0.10


def test_goal_heading_term_turns_terminal_yaw(controller):
    short = np.column_stack([np.linspace(0.0, 1.0, 11), np.zeros(11)])
    goal_yaw = math.pi / 2
    off = controller.solve(AT_ORIGIN, short, goal_yaw=goal_yaw, goal_yaw_weight=0.0)
    controller.reset()
    on = controller.solve(AT_ORIGIN, short, goal_yaw=goal_yaw,
                          goal_yaw_weight=controller.config.Q_goal_yaw)
    assert off.success and on.success
    assert abs(off.x_pred[-1, 2]) < 0.1
    assert abs(on.x_pred[-1, 2] - goal_yaw) < 0.3


@pytest.mark.parametrize('path, expected', [
    (np.zeros((0, 2)), 'empty_path'),
    (None, 'empty_path'),
    (np.array([[0.0, 0.0], [np.nan, 1.0], [2.0, 0.0]]), 'non_finite_input'),
    (np.array([[0.0, 0.0], [np.inf, 0.0]]), 'non_finite_input'),
    ('not a path', 'bad_path'),
    (np.ones((3, 5)), 'bad_path'),
])
def test_bad_paths_fail_cleanly(controller, path, expected):
    res = controller.solve(AT_ORIGIN, path)
    assert_finite_failure(res, controller.config.N)
    assert res.status.startswith(expected), res.status


@pytest.mark.parametrize('state', [
    [np.nan, 0, 0, 0, 0, 0], [0, 0, np.inf, 0, 0, 0], [0, 0, 0], 'x'])
def test_bad_state_fails_cleanly(controller, state):
    res = controller.solve(state, STRAIGHT)
    assert_finite_failure(res, controller.config.N)
    assert res.status.startswith(('non_finite_input', 'bad_state')), res.status


def test_bad_goal_yaw_fails_cleanly(controller):
    res = controller.solve(AT_ORIGIN, STRAIGHT, goal_yaw=np.nan, goal_yaw_weight=1.0)
    assert_finite_failure(res, controller.config.N)
    assert res.status.startswith('non_finite_input')
    res = controller.solve(AT_ORIGIN, STRAIGHT, goal_yaw=1.0, goal_yaw_weight=-1.0)
    assert_finite_failure(res, controller.config.N)
    assert res.status.startswith('bad_goal_yaw')


@pytest.mark.parametrize('obstacles', ['abc', np.ones((3, 1)), np.ones((2, 2, 2))])
def test_bad_obstacles_fail_cleanly(controller, obstacles):
    res = controller.solve(AT_ORIGIN, STRAIGHT, obstacles)
    assert_finite_failure(res, controller.config.N)
    assert res.status.startswith('bad_obstacles'), res.status


def test_obstacles_with_a_z_column_and_empty_obstacles(controller):
    res = controller.solve(AT_ORIGIN, STRAIGHT, np.array([[3.0, 1.5, 0.2]]))
    assert res.success
    np.testing.assert_allclose(res.obstacles_used, [[3.0, 1.5]])
    res = controller.solve(AT_ORIGIN, STRAIGHT, np.zeros((0, 2)))
    assert res.success and res.obstacles_used.shape == (0, 2)


def test_non_finite_obstacle_points_are_ignored(controller):
    obstacles = np.array([[np.nan, 1.0], [1.0, np.inf], [3.0, 1.5]])
    res = controller.solve(AT_ORIGIN, STRAIGHT, obstacles)
    assert res.success, res.status
    np.testing.assert_allclose(res.obstacles_used, [[3.0, 1.5]])


def test_short_and_duplicate_paths_are_resampled(controller):
    two_points = np.array([[0.0, 0.0], [2.0, 0.0]])
    duplicates = np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    for path in (two_points, duplicates):
        controller.reset()
        res = controller.solve(AT_ORIGIN, path)
        assert res.success, res.status
        assert res.path_status == 'short_or_duplicate_path_resampled'
        assert res.u_opt[0, 0] > 0.3 and res.contour_error_m < 0.02


def test_single_point_path_drives_to_the_goal(controller):
    res = controller.solve(AT_ORIGIN, [(1.5, 0.0, 0.0)])
    assert res.success, res.status
    assert res.path_status == 'single_point_goal'
    assert res.u_opt[0, 0] > 0.3
    assert np.hypot(*(res.x_pred[-1, :2] - [1.5, 0.0])) < 0.05


def test_path_behind_robot_and_at_goal_hold_position(controller):
    behind = controller.solve([6.0, 0.0, 0.0, 0.0, 0.0, 0.0], STRAIGHT)
    assert behind.success and behind.path_status == 'path_behind_robot'
    assert behind.progress_m == pytest.approx(0.0, abs=1e-6)
    controller.reset()
    at_goal = controller.solve([5.0, 0.0, 0.0, 0.0, 0.0, 0.0], [(5.0, 0.0)])
    assert at_goal.success and at_goal.path_status == 'at_goal'
    assert np.max(np.abs(at_goal.u_opt[:, :3])) < 0.05
    np.testing.assert_allclose(at_goal.x_pred[-1, :2], [5.0, 0.0], atol=0.02)


def test_update_config_rebuilds_only_for_structure(controller):
    cfg = controller.config
    assert controller.update_config(replace(cfg, w_contour=10.0, vtheta_max=0.2)) is False
    res = controller.solve(AT_ORIGIN, STRAIGHT)
    assert res.success and np.all(res.u_opt[:, 3] <= 0.2 + 1e-6)      # new bound in force
    assert controller.update_config(replace(cfg, N=20)) is True
    res = controller.solve(AT_ORIGIN, STRAIGHT)
    assert res.success and res.x_pred.shape == (21, 7)
    with pytest.raises(ValueError):
        controller.update_config(replace(cfg, acceptable_tol=1e-6, tol=1e-3))


def test_config_validate_reports_cross_field_problems():
    assert MPCCConfig().validate() == []
    problems = MPCCConfig(tol=1e-2, acceptable_tol=1e-3, N=0).validate()
    assert any('acceptable_tol' in p for p in problems)
    assert any(p.startswith('N must be >=') for p in problems)


def test_ipopt_backend_agrees_with_default(controller):
    ipopt = MPCCTracker(replace(MPCCConfig(), backend='ipopt'))
    a = ipopt.solve(AT_ORIGIN, STRAIGHT)
    b = controller.solve(AT_ORIGIN, STRAIGHT)
    assert a.success and b.success
    np.testing.assert_allclose(a.u_opt[:5, :3], b.u_opt[:5, :3], atol=0.03)
