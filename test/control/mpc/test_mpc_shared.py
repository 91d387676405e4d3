"""The MPCs' shared parts: lag model, path fit, obstacles, barrier, parameters, jit cache."""

from dataclasses import replace
import math

import casadi as ca
import numpy as np
import pytest

from a_star_mpc_planner.common.param_fields import load_node_params, yaml_mismatches
from a_star_mpc_planner.control.mpc import base
from a_star_mpc_planner.control.mpc.backends import casadi_nlp
from a_star_mpc_planner.control.mpc.base import ControllerConfig
from a_star_mpc_planner.control.mpc.lag_model import lag_factor
from a_star_mpc_planner.control.mpc.obstacles import (barrier, select_obstacles,
                                                      SENTINEL_DISTANCE_M, stop_short_distance)
from a_star_mpc_planner.control.mpc.path_fit import fit_path
from a_star_mpc_planner.control.mpc.precompile import precompile
from a_star_mpc_planner.control.mpc.registry import controller_param_specs
from a_star_mpc_planner.control.mpc.backends.casadi_nlp import shift_stagewise
from a_star_mpc_planner.simulation.closed_loop import simulate_step
from repo_paths import DEFAULT_PARAMS

PARAMS = DEFAULT_PARAMS


def test_params_file_carries_the_controller_defaults():
    values = load_node_params(PARAMS, 'mpc_node')
    groups = controller_param_specs()
    specs = {s.name: s for group in groups.values() for s in group}
    controller_values = {k: v for k, v in values.items() if k in specs}
    assert yaml_mismatches(controller_values, list(specs.values())) == []


def test_shared_specs_are_identical_in_both_groups():
    groups = controller_param_specs()
    contouring = {s.name: s for s in groups['contouring']}
    tracking = {s.name: s for s in groups['tracking']}
    shared = set(contouring) & set(tracking)
    assert shared == {'mpc_' + name for name in ControllerConfig.__dataclass_fields__}
    assert all(contouring[n] is tracking[n] for n in shared)
    assert all(n.startswith('mpcc_') for n in set(contouring) - shared)
    assert 'mpc_v_ref' in tracking and 'mpcc_w_contour' in contouring


def test_lag_model_matches_the_exact_first_order_response():
    cfg = ControllerConfig()
    lag_v = lag_factor(cfg.dt, cfg.tau_v)
    x = np.zeros(6)
    for _ in range(10):
        x = simulate_step(x, np.array([0.4, 0.0, 0.0]), cfg)
    expected_v = 0.4 * (1.0 - math.exp(-10 * cfg.dt / cfg.tau_v))
    assert x[3] == pytest.approx(expected_v, rel=1e-9)
    assert lag_v == pytest.approx(1.0 - math.exp(-cfg.dt / cfg.tau_v))
    # body frame: facing +y, forward velocity moves the robot along +y
    y = simulate_step(np.array([0, 0, math.pi / 2, 0.3, 0, 0]), np.array([0.3, 0, 0]), cfg)
    assert y[1] == pytest.approx(0.03) and abs(y[0]) < 1e-12


def test_fit_starts_at_the_closest_point_and_follows_the_path():
    s = np.linspace(0.0, 4.0, 41)
    path = np.column_stack([s, 0.3 * np.sin(s)])
    fit = fit_path([1.0, 0.5], 0.0, path, 3, window_m=3.0, reach_m=2.0)
    assert fit.status == 'ok'
    assert fit.length == pytest.approx(3.0) and fit.s_max == pytest.approx(2.0)
    assert fit.point(0.0)[0] == pytest.approx(fit.closest[0], abs=0.01)
    assert 0.9 < fit.closest[0] < 1.2                     # projection, not the first point
    assert fit.fit_error_m < 0.02


def test_corner_window_keeps_a_sharp_corner_close():
    corner = np.vstack([np.column_stack([np.linspace(0, 1.0, 11), np.zeros(11)]),
                        np.column_stack([np.full(20, 1.0), np.linspace(0.1, 2.0, 20)])])
    dense = np.vstack([np.column_stack([np.linspace(0, 1, 101), np.zeros(101)]),
                       np.column_stack([np.ones(200), np.linspace(0.01, 2.0, 200)])])

    def deviation(fit):
        p = fit.point(np.linspace(0.0, fit.s_max, 40))
        return np.max(np.min(np.linalg.norm(p[:, None] - dense[None], axis=2), axis=1))
    whole = fit_path([0, 0], 0.0, corner, 3, 3.0, 2.75, near_weight_m=1.5)
    cut = fit_path([0, 0], 0.0, corner, 3, 3.0, 2.75, near_weight_m=1.5,
                   corner_window_m=0.8)
    assert cut.length == pytest.approx(1.0 + 0.8, abs=0.1)
    assert deviation(cut) < 0.10 < deviation(whole)
    straight = fit_path([0, 0], 0.0, [[0, 0], [4, 0]], 3, 3.0, 2.75, corner_window_m=0.8)
    assert straight.length == pytest.approx(3.0)


def test_fit_degenerate_cases():
    single = fit_path([0, 0], 0.0, np.array([[2.0, 0.0]]), 3, 3.0, 2.0)
    assert single.status == 'single_point_goal' and single.s_max == pytest.approx(2.0)
    at_goal = fit_path([2.0, 0], 0.0, np.array([[2.0, 0.0]]), 3, 3.0, 2.0)
    assert at_goal.status == 'at_goal' and at_goal.s_max == 0.0
    behind = fit_path([6.0, 0], 0.0, np.array([[0.0, 0.0], [5.0, 0.0]]), 3, 3.0, 2.0)
    assert behind.status == 'path_behind_robot' and behind.s_max == 0.0
    np.testing.assert_allclose(behind.point(0.0), [5.0, 0.0])
    dup = fit_path([0, 0], 0.0, np.array([[0.0, 0.0]] * 3 + [[1.0, 0.0]]), 3, 3.0, 2.0)
    assert dup.status == 'short_or_duplicate_path_resampled'
    assert dup.s_max == pytest.approx(1.0)
    for fit in (single, at_goal, behind, dup):
        assert np.all(np.isfinite(fit.cx)) and np.all(np.isfinite(fit.tangent(0.0)))


def test_obstacle_selection_covers_every_direction():
    rng = np.random.default_rng(0)
    near_cluster = np.array([1.0, 0.0]) + 0.05 * rng.standard_normal((50, 2))
    behind = np.array([[-3.0, 0.0]])
    chosen, used = select_obstacles([0, 0], np.vstack([near_cluster, behind]), 8)
    assert used == 8
    assert any(np.allclose(c, behind[0]) for c in chosen)   # far but alone in its sector
    few, used = select_obstacles([0, 0], np.array([[1.0, 0.0], [np.nan, 0.0]]), 4)
    assert used == 1
    np.testing.assert_allclose(few[0], [1.0, 0.0])
    assert np.all(np.linalg.norm(few[1:], axis=1) > 0.5 * SENTINEL_DISTANCE_M)
    none, used = select_obstacles([0, 0], None, 3)
    assert used == 0 and none.shape == (3, 2)


def test_barrier_is_soft_outside_and_steep_inside():
    cfg = ControllerConfig()
    d = ca.SX.sym('d')
    f = ca.Function('b', [d], [barrier(d, cfg.W_obs_sigmoid, cfg.obs_alpha, cfg.obs_r)])
    at_door_wall = float(f(0.5))                            # doorway wall, 0.5 m off path
    at_radius = float(f(cfg.obs_r))
    inside = float(f(0.0))
    assert at_door_wall < 0.05 * at_radius
    assert at_radius == pytest.approx(0.5 * cfg.W_obs_sigmoid)
    assert inside > 1.9 * at_radius
    assert float(f(SENTINEL_DISTANCE_M)) < 1e-12


def test_stop_short_distance_and_shift():
    fit = fit_path([0, 0], 0.0, np.array([[0.0, 0.0], [5.0, 0.0]]), 3, 3.0, 2.5)
    obs = np.array([[2.0, 0.0]])
    s_stop = stop_short_distance(fit, obs, 1, 0.4)
    assert 1.2 < s_stop < 1.6
    assert stop_short_distance(fit, obs, 0, 0.4) == fit.s_max
    w = np.arange(2 + 1 + 2 + 1 + 2, dtype=float)           # x0 u0 x1 u1 x2 (nx=2, nu=1)
    shifted = shift_stagewise(w, (2, 1))
    np.testing.assert_allclose(shifted, [3, 4, 5, 6, 7, 5, 6, 7])


def test_config_validate():
    assert ControllerConfig().validate() == []
    assert ControllerConfig(backend='nope').validate()
    assert any('acceptable_tol' in p for p in ControllerConfig(acceptable_tol=1e-4).validate())
    assert ControllerConfig(jit='sometimes').validate() and ControllerConfig(jit=True).validate()
    assert ControllerConfig(jit='off').validate() == []


@pytest.fixture
def jit_cache(tmp_path, monkeypatch):
    """Point the jit cache at an empty temp directory and forget in-memory builds."""
    cache = tmp_path / 'cache'
    monkeypatch.setattr(casadi_nlp, 'CACHE_DIR', str(cache))
    monkeypatch.setattr(base, '_BUILD_CACHE', {})
    return cache


def forbid_compiling(monkeypatch):
    """Make any jit compile fail the test."""

    def compile_to_cache(*args, **kwargs):
        raise AssertionError('compiled a solver')
    monkeypatch.setattr(casadi_nlp, '_compile_to_cache', compile_to_cache)


def test_jit_auto_with_an_empty_cache_builds_the_sx_solver_at_once(jit_cache, monkeypatch):
    from a_star_mpc_planner.mpcc_tracker import MPCCConfig, MPCCTracker
    forbid_compiling(monkeypatch)
    assert MPCCConfig().jit == 'auto'
    controller = MPCCTracker(MPCCConfig(N=5, max_obs_constraints=1, backend='fatrop'))
    assert controller.solver_variant == 'sx'
    assert controller.solver_summary == 'fatrop sx (jit auto: not cached)'
    res = controller.solve(np.zeros(6), [(0.0, 0.0), (2.0, 0.0)], [[1.0, 1.0]])
    assert res.success and res.u_opt[0, 0] > 0.2
    assert not jit_cache.exists()                             # nothing written


def test_jit_solvers_are_precompiled_once_and_reused_from_disk(jit_cache, monkeypatch):
    """precompile() fills the cache; 'on' and 'auto' then load it, 'off' never uses it."""
    from a_star_mpc_planner.mpc_tracker import MPCConfig, MPCTracker
    params = jit_cache.parent / 'params.yaml'
    params.write_text('/**/mpc_node:\n  ros__parameters:\n    mpc_N: 5\n'
                      '    mpc_max_obs_constraints: 1\n    mpc_backend: fatrop\n')
    lines = precompile(str(params))
    assert len(lines) == 2 and all('N=5 fatrop jit (compiled)' in line for line in lines)
    cached = sorted(p.name for p in jit_cache.iterdir())
    assert len(cached) == 4 and all(n.endswith('.casadi') for n in cached)  # 2 x cold/warm
    assert any(n.startswith('mpcc_warm_') for n in cached)
    assert any(n.startswith('mpc_warm_') for n in cached)
    forbid_compiling(monkeypatch)
    monkeypatch.setattr(base, '_BUILD_CACHE', {})      # forget the in-memory builds
    config = MPCConfig(N=5, max_obs_constraints=1, backend='fatrop')
    controllers = {jit: MPCTracker(replace(config, jit=jit)) for jit in ('on', 'auto', 'off')}
    assert controllers['on'].solver_summary == 'fatrop jit (cache)'
    assert controllers['auto'].solver_summary == 'fatrop jit (cache)'
    assert controllers['off'].solver_summary == 'fatrop sx (jit off)'
    assert sorted(p.name for p in jit_cache.iterdir()) == cached  # nothing recompiled
    path = [(0.0, 0.0), (2.0, 0.0)]
    results = {jit: t.solve(np.zeros(6), path, [[1.0, 1.0]]) for jit, t in controllers.items()}
    assert all(r.success for r in results.values())
    np.testing.assert_allclose(results['auto'].u_opt, results['off'].u_opt, atol=1e-6)
    np.testing.assert_allclose(results['on'].u_opt, results['off'].u_opt, atol=1e-6)
    # another NLP has another key: auto finds nothing for it and does not compile
    assert MPCTracker(replace(config, max_obs_constraints=0)).solver_variant == 'sx'


def test_unreadable_cache_entry_auto_falls_back_and_on_rebuilds_it(jit_cache, monkeypatch):
    from a_star_mpc_planner.mpc_tracker import MPCConfig, MPCTracker
    config = MPCConfig(N=5, max_obs_constraints=1, jit='on', backend='fatrop')
    MPCTracker(config)
    warm = next(p for p in jit_cache.iterdir() if p.name.startswith('mpc_warm_'))
    warm.write_bytes(b'truncated')
    monkeypatch.setattr(base, '_BUILD_CACHE', {})
    with monkeypatch.context() as banned:
        forbid_compiling(banned)
        assert MPCTracker(replace(config, jit='auto')).solver_variant == 'sx'
    monkeypatch.setattr(base, '_BUILD_CACHE', {})
    rebuilt = MPCTracker(config)
    assert rebuilt.solver_summary == 'fatrop jit (cache/compiled)'  # cold loaded, warm rebuilt
    assert len(list(jit_cache.iterdir())) == 2                # replaced, no temp files left
    monkeypatch.setattr(base, '_BUILD_CACHE', {})
    forbid_compiling(monkeypatch)
    assert MPCTracker(replace(config, jit='auto')).solver_summary == 'fatrop jit (cache)'


@pytest.mark.parametrize('mode, own_terms', [
    ('contouring', {'contour', 'lag', 'progress'}), ('tracking', {'position'})])
def test_cost_terms_are_named_and_add_up_to_the_cost(mode, own_terms):
    from a_star_mpc_planner.control.mpc.registry import make_controller, CONTROLLERS
    controller = make_controller(mode, CONTROLLERS[mode].config_cls(N=10, jit='off'))
    path = [(0.0, 0.0), (1.0, 0.3), (3.0, 0.0)]
    person = np.tile([1.5, 0.2, 0.25], (1, 11, 1))              # a disc by the path
    res = controller.solve(np.zeros(6), path, [[1.0, 0.6]], goal_yaw=0.5, goal_yaw_weight=5.0,
                           moving_obstacles=person)
    assert res.success, res.status
    assert res.cost_terms['moving_barrier'] > 0.0
    shared = {'yaw', 'effort', 'jerk', 'barrier', 'goal_heading', 'moving_barrier'}
    assert set(res.cost_terms) == shared | own_terms
    assert sum(res.cost_terms.values()) == pytest.approx(res.cost, rel=1e-9, abs=1e-9)
    assert res.cost_terms['barrier'] > 0.0 and res.cost_terms['goal_heading'] > 0.0
    assert controller.solve(np.zeros(6), None).cost_terms == {}     # failure: no terms


@pytest.mark.parametrize('mode', ['contouring', 'tracking'])
def test_a_predicted_crossing_disc_is_barred_at_its_own_stage(mode):
    """A person crossing the path at 0.8 m/s: the plan keeps clear of them at every stage."""
    from a_star_mpc_planner.control.mpc.registry import make_controller, CONTROLLERS
    config = CONTROLLERS[mode].config_cls(jit='off')
    controller = make_controller(mode, config)
    path = np.column_stack([np.linspace(0.0, 6.0, 61), np.zeros(61)])
    state = [0.0, 0.0, 0.0, 0.4, 0.0, 0.0]
    t = config.dt * np.arange(config.N + 1)
    radius = 0.3
    person = np.column_stack([np.full_like(t, 1.5), -2.6 + 0.8 * t, np.full_like(t, radius)])
    blind = controller.solve(state, path)
    controller.reset()
    seen = controller.solve(state, path, moving_obstacles=person[None])
    assert blind.success and seen.success, (blind.status, seen.status)

    def gap(result):
        return np.min(np.hypot(*(result.x_pred[:, :2] - person[:, :2]).T)) - radius

    assert gap(blind) < config.obs_r                 # it would walk into the person's way
    assert gap(seen) > config.obs_r - 0.05           # the barrier's radius is r + obs_r
    # a disc standing where the person crosses, but only at stage 0, is far later: no effect
    early = np.tile([1.5, 0.0, radius], (config.N + 1, 1))
    early[1:, :2] = [1.5, -20.0]
    controller.reset()
    assert controller.solve(state, path, moving_obstacles=early[None]).progress_m == pytest.approx(
        blind.progress_m, abs=0.05)
    # bad input is refused with a clear status, never raised
    assert controller.solve(state, path, moving_obstacles=[[1.0, 2.0]]).status.startswith(
        'bad_moving_obstacles')
