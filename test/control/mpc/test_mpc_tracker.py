"""Behaviour of the tracking MPC, and the closed-loop MPCC-versus-tracking comparison."""

from dataclasses import replace
import math

import numpy as np
import pytest

from a_star_mpc_planner.mpc_tracker import MPCConfig, MPCResult, MPCTracker
from a_star_mpc_planner.mpcc_tracker import MPCCTracker
from a_star_mpc_planner.simulation.closed_loop import closed_loop

STRAIGHT = np.column_stack([np.linspace(0.0, 5.0, 51), np.zeros(51)])
AT_ORIGIN = np.zeros(6)


@pytest.fixture(scope='module')
def controller():
    return MPCTracker()


@pytest.fixture(autouse=True)
def fresh(controller):
    controller.reset()
    controller.update_config(MPCConfig())
    controller.update_velocity_limits(vx_max=MPCConfig().vx_max)


def assert_finite_failure(res, n):
    assert not res.success
    assert res.x_pred.shape == (n + 1, 6) and res.u_opt.shape == (n, 3)
    assert np.all(np.isfinite(res.x_pred)) and np.all(res.u_opt == 0.0)


def test_result_layout(controller):
    n = controller.config.N
    state = np.array([0.1, -0.2, 0.3, 0.2, 0.0, 0.1])
    res = controller.solve(state, STRAIGHT)
    assert isinstance(res, MPCResult) and res.success, res.status
    assert res.x_pred.shape == (n + 1, 6) and res.u_opt.shape == (n, 3)
    np.testing.assert_allclose(res.x_pred[0], state, atol=1e-6)
    assert res.solve_time_ms > 0.0 and res.iterations > 0 and math.isfinite(res.cost)
    assert res.ref_point.shape == (2,) and res.obstacles_used.shape == (0, 2)
    assert res.progress_m > 1.0


def test_cruises_at_v_ref_on_a_clear_path(controller):
    run = closed_loop(controller, AT_ORIGIN, STRAIGHT, steps=30)
    assert all(r.success for r in run.results)
    np.testing.assert_allclose(run.states[-10:, 3], controller.config.v_ref, atol=0.02)


def test_obstacle_on_path_not_run_over(controller):
    obstacle = np.array([[2.0, 0.0]])
    run = closed_loop(controller, AT_ORIGIN, STRAIGHT, obstacle, steps=90)
    keep_out = 0.7 * controller.config.obs_r
    for res in run.results:
        assert res.success, res.status
        assert np.min(np.linalg.norm(res.x_pred[:, :2] - obstacle, axis=1)) > keep_out
    assert 1.0 < run.states[-1, 0] < 2.0 - keep_out and abs(run.states[-1, 3]) < 0.05


def test_velocity_limit_update_caps_command(controller):
    controller.update_velocity_limits(vx_max=0.10)
    res = controller.solve(AT_ORIGIN, STRAIGHT)
    assert res.success, res.status
    assert np.all(res.u_opt[:, 0] <= 0.10 + 1e-6) and res.u_opt[0, 0] > 0.08


def test_contour_error_on_curved_path(controller):
    s = np.linspace(0.0, 5.0, 80)
    s_curve = np.column_stack([s, 0.6 * np.sin(s * 2.0 * np.pi / 5.0)])
    yaw = math.atan2(s_curve[1, 1], s_curve[1, 0])
    run = closed_loop(controller, [0, 0, yaw, 0, 0, 0], s_curve, steps=200)
    assert run.reached
    assert max(r.contour_error_m for r in run.results) < 0.10


def test_goal_heading_term_turns_terminal_yaw(controller):
    short = np.column_stack([np.linspace(0.0, 1.0, 11), np.zeros(11)])
    off = controller.solve(AT_ORIGIN, short, goal_yaw=math.pi / 2, goal_yaw_weight=0.0)
    controller.reset()
    on = controller.solve(AT_ORIGIN, short, goal_yaw=math.pi / 2,
                          goal_yaw_weight=controller.config.Q_goal_yaw)
    assert off.success and on.success
    assert abs(off.x_pred[-1, 2]) < 0.1 and abs(on.x_pred[-1, 2] - math.pi / 2) < 0.3


@pytest.mark.parametrize('path, expected', [
    (np.zeros((0, 2)), 'empty_path'),
    (np.array([[0.0, 0.0], [np.nan, 1.0]]), 'non_finite_input'),
    ('not a path', 'bad_path'),
])
def test_bad_paths_fail_cleanly(controller, path, expected):
    res = controller.solve(AT_ORIGIN, path)
    assert_finite_failure(res, controller.config.N)
    assert res.status.startswith(expected), res.status


def test_bad_state_fails_cleanly(controller):
    res = controller.solve([0.0, np.nan, 0.0, 0.0, 0.0, 0.0], STRAIGHT)
    assert_finite_failure(res, controller.config.N)
    assert res.status.startswith('non_finite_input')


def test_degenerate_paths(controller):
    res = controller.solve(AT_ORIGIN, [(0.0, 0.0), (0.0, 0.0), (1.0, 0.0)])
    assert res.success and res.path_status == 'short_or_duplicate_path_resampled'
    res = controller.solve(AT_ORIGIN, [(1.0, 0.0)])
    assert res.success and res.path_status == 'single_point_goal' and res.u_opt[0, 0] > 0.2
    res = controller.solve([6.0, 0.0, 0.0, 0.0, 0.0, 0.0], STRAIGHT)
    assert res.success and res.path_status == 'path_behind_robot'
    assert np.all(np.isfinite(res.x_pred))


def test_update_config_rebuilds_only_for_structure(controller):
    cfg = controller.config
    assert controller.update_config(replace(cfg, v_ref=0.15)) is False
    run = closed_loop(controller, AT_ORIGIN, STRAIGHT, steps=30)
    np.testing.assert_allclose(run.states[-5:, 3], 0.15, atol=0.02)
    assert controller.update_config(replace(cfg, max_obs_constraints=4)) is True
    # a speed limit below the cruise speed is a valid config (the node then cruises at
    # min(v_ref, vx_max)): lowering mpc_vx_max at run time is never refused
    assert MPCConfig(v_ref=0.5, vx_max=0.4).validate() == []


def test_mpcc_reaches_the_end_faster_than_tracking():
    """Curved 5 m path with an obstacle beside it: MPCC is faster, neither touches it."""
    s = np.linspace(0.0, 4.8, 60)
    path = np.column_stack([s, 0.6 * np.sin(s * np.pi / 4.8)])          # ~5 m arc length
    length = float(np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1)))
    assert 4.8 < length < 5.2
    obstacle = np.array([[2.4, 0.1]])                                      # 0.5 m beside it
    yaw = math.atan2(path[1, 1], path[1, 0])
    start = [0.0, 0.0, yaw, 0.0, 0.0, 0.0]
    runs = {}
    for name, controller in (('contouring', MPCCTracker()),
                             ('tracking', MPCTracker(MPCConfig(v_ref=0.30)))):
        run = closed_loop(controller, start, path, obstacle, steps=230)
        assert run.reached, name
        assert all(r.success for r in run.results), name
        assert run.min_obstacle_distance_m > controller.config.obs_r, name
        runs[name] = run.time_to_goal_s
    assert runs['contouring'] < 0.8 * runs['tracking']
    assert runs['contouring'] < 1.15 * length / MPCConfig().vx_max
