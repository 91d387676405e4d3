"""Plain unit tests of mpc_node's state machine (no ROS)."""

from dataclasses import dataclass, replace
import math
import os
import subprocess
import sys
from types import SimpleNamespace

from a_star_mpc_planner.config_fields import load_node_params, yaml_mismatches
from a_star_mpc_planner.geometry import wrap_angle
from a_star_mpc_planner.mpc_node_config import mpc_node_parameter_groups, MPCNodeConfig
from a_star_mpc_planner.navigator import ERROR, goal_heading_weight, Navigator, NavState, OK, WARN
import numpy as np
import pytest


@dataclass
class LimitsConfig:
    """The tracker-config fields the navigator reads."""

    vx_max: float = 0.5
    vy_max: float = 0.2
    omega_max: float = 1.0
    Q_goal_yaw: float = 40.0
    N: int = 10
    dt: float = 0.1
    tau_v: float = 0.15
    tau_w: float = 0.1


class ScriptedTracker:
    """
    A tracker double: replays scripted outcomes and records every call.

    Each script entry is a command (vx, vy, wz) for a successful solve, or None
    for a failed one; the last entry repeats.
    """

    STRUCTURAL_FIELDS = ('N',)

    def __init__(self, config, script=((0.4, 0.0, 0.0),)):
        self.config, self.script = config, list(script)
        self.calls, self.limits, self.resets, self.updates = [], [], 0, []

    def solve(self, state, path, obstacle_points_2d=None, goal_yaw=None, goal_yaw_weight=0.0,
              moving_obstacles=None):
        self.calls.append(SimpleNamespace(state=np.array(state), path=np.array(path),
                                          obstacles=obstacle_points_2d, goal_yaw=goal_yaw,
                                          goal_yaw_weight=goal_yaw_weight,
                                          moving=moving_obstacles))
        step = self.script[min(len(self.calls) - 1, len(self.script) - 1)]
        if isinstance(step, Exception):
            raise step
        x_pred = np.zeros((6, 7))
        x_pred[:, :6] = state
        if step is not None:
            x_pred[1:, 3:6] = step
        return SimpleNamespace(success=step is not None, x_pred=x_pred, solve_time_ms=2.0,
                               iterations=5, cost=1.0, status='ok' if step else 'failed',
                               progress_m=0.1, contour_error_m=0.0, lag_error_m=0.0)

    def update_velocity_limits(self, vx_max=None, vy_max=None, omega_max=None):
        self.limits.append(vx_max)

    def reset(self):
        self.resets += 1

    def update_config(self, config):
        rebuilt = config.N != self.config.N
        self.config = config
        self.updates.append(config)
        return rebuilt


DEFAULT_PARAMS = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                              'config', 'planner_params_default.yaml')
STRAIGHT_PATH = np.column_stack([np.linspace(0.0, 3.0, 31), np.zeros(31), np.zeros(31)])


def make_navigator(script=((0.4, 0.0, 0.0),), **node_overrides):
    built = {}

    def factory(mode):
        def build(cfg):
            built[mode] = ScriptedTracker(cfg, script)
            return built[mode]
        return build

    nav = Navigator(MPCNodeConfig(**node_overrides),
                    {'contouring': LimitsConfig(), 'tracking': LimitsConfig(vx_max=0.3)},
                    {'contouring': factory('contouring'), 'tracking': factory('tracking')})
    return nav, built


def feed(nav, now, pose=(0.0, 0.0, 0.0), goal=(3.0, 0.0, 0.0), path=STRAIGHT_PATH):
    nav.on_odom(now, [*pose, 0.0, 0.0, 0.0], 'map', 'base_link')
    if path is not None:
        nav.on_path(now, path, 'map')
    if goal is not None:
        nav.on_goal(now, *goal, 'map')


def test_idle_without_goal_holds_zero_and_reports_missing_inputs():
    nav, built = make_navigator()
    out = nav.cycle(0.0)
    assert out.state is NavState.IDLE and not out.command.any() and out.level == OK
    assert nav.waiting_for(0.0) == ['odom', 'path', 'goal']
    feed(nav, 0.0, goal=None)
    assert nav.waiting_for(0.1) == ['goal']
    assert nav.cycle(0.1).state is NavState.IDLE and not built


def test_navigating_publishes_the_first_predicted_velocity():
    nav, built = make_navigator()
    feed(nav, 0.0)
    out = nav.cycle(0.05)
    assert out.state is NavState.NAVIGATING
    np.testing.assert_allclose(out.command, [0.4, 0.0, 0.0])
    call = built['contouring'].calls[0]
    np.testing.assert_allclose(call.state, [0, 0, 0, 0, 0, 0])
    np.testing.assert_allclose(call.path, STRAIGHT_PATH)
    assert call.goal_yaw is None and call.goal_yaw_weight == 0.0
    assert out.diagnostics['success'] == 'true' and out.prediction.shape == (6, 7)
    assert out.diagnostics['distance_to_goal_m'] == '3.000'
    assert 'tracking' not in built      # the other tracker is built on first use only


def test_estop_stops_at_once_and_release_resumes():
    nav, _ = make_navigator()
    feed(nav, 0.0)
    assert nav.cycle(0.0).command[0] > 0.0
    assert nav.on_estop(True) and not nav.on_estop(True)
    out = nav.cycle(0.1)
    assert out.state is NavState.STOPPED and 'e-stop' in out.reason and out.level == WARN
    assert not out.command.any()
    nav.on_estop(False)
    feed(nav, 0.2)
    assert nav.cycle(0.2).command[0] > 0.0


def test_stale_and_non_finite_odometry_stop():
    nav, _ = make_navigator(odom_timeout=0.5)
    feed(nav, 0.0)
    assert nav.cycle(0.4).state is NavState.NAVIGATING
    out = nav.cycle(0.6)
    assert out.state is NavState.STOPPED and 'odometry stale' in out.reason
    assert not out.command.any()
    nav.on_path(0.6, STRAIGHT_PATH, 'map')
    assert nav.on_odom(0.6, [np.nan, 0, 0, 0, 0, 0], 'map', 'base_link') is not None
    out = nav.cycle(0.61)
    assert out.state is NavState.STOPPED and 'NaN' in out.reason and not out.command.any()
    assert nav.on_odom(0.7, [0, 0, 0, math.inf, 0, 0], 'map', 'base_link') is not None
    assert nav.cycle(0.7).state is NavState.STOPPED
    assert nav.on_odom(0.8, [0, 0, 0, 0, 0, 0], 'map', 'base_link') is None
    assert nav.cycle(0.8).state is NavState.NAVIGATING
    assert nav.counters['dropped_inputs'] == 2


def test_missing_stale_empty_and_wrong_frame_path_stop():
    nav, _ = make_navigator(path_timeout=2.0)
    feed(nav, 0.0, path=None)
    assert 'no path' in nav.cycle(0.0).reason
    nav.on_path(0.0, np.zeros((0, 3)), 'map')
    assert 'empty' in nav.cycle(0.0).reason
    nav.on_path(0.0, np.full((3, 3), np.nan), 'map', dropped=3)
    assert 'empty' in nav.cycle(0.0).reason
    nav.on_path(0.0, STRAIGHT_PATH, 'odom')
    assert 'path frame' in nav.cycle(0.0).reason
    nav.on_path(0.0, STRAIGHT_PATH, 'map')
    nav.on_odom(2.5, [0.0] * 6, 'map', 'base_link')
    out = nav.cycle(2.5)
    assert out.state is NavState.STOPPED and 'path stale' in out.reason


def test_one_point_path_goes_to_the_tracker():
    nav, built = make_navigator()
    feed(nav, 0.0, path=np.array([[3.0, 0.0]]))
    assert nav.cycle(0.0).state is NavState.NAVIGATING
    assert built['contouring'].calls[0].path.shape == (1, 2)


def test_required_obstacle_data_times_out():
    nav, _ = make_navigator(require_obstacle_data=True, obstacle_timeout=1.0)
    feed(nav, 0.0)
    assert 'no obstacle data' in nav.cycle(0.0).reason
    nav.on_obstacles(0.0, np.zeros((0, 2)), 'map')      # an empty cloud is still data
    assert nav.cycle(0.5).state is NavState.NAVIGATING
    feed(nav, 1.2)
    assert 'no obstacle data' in nav.cycle(1.2).reason


def test_obstacle_inside_robot_stops_with_error():
    nav, _ = make_navigator(robot_radius=0.25)
    feed(nav, 0.0)
    nav.on_obstacles(0.0, np.array([[2.0, 1.0], [0.1, 0.1]]), 'map')
    out = nav.cycle(0.0)
    assert out.state is NavState.STOPPED and out.level == ERROR
    assert 'robot_radius' in out.reason and not out.command.any()
    nav.on_obstacles(0.1, np.array([[2.0, 1.0]]), 'map')
    assert nav.cycle(0.1).state is NavState.NAVIGATING


def test_robot_frame_obstacles_are_placed_with_the_pose_and_other_frames_refused():
    nav, built = make_navigator()
    feed(nav, 0.0, pose=(1.0, 2.0, math.pi / 2))
    assert nav.on_obstacles(0.0, np.array([[1.0, 0.0], [np.nan, 0.0]]), 'base_link',
                            dropped=1) is not None
    assert 'neither' in nav.on_obstacles(0.0, np.array([[5.0, 5.0]]), 'laser', source='scan')
    assert nav.on_obstacles(0.1, np.array([[5.0, 5.0]]), 'laser', source='scan') is None
    nav.cycle(0.0)
    np.testing.assert_allclose(built['contouring'].calls[0].obstacles, [[1.0, 3.0]], atol=1e-12)


def test_goal_reached_holds_zero_until_a_new_goal():
    nav, built = make_navigator(goal_xy_tolerance=0.1)
    feed(nav, 0.0)
    nav.cycle(0.0)
    feed(nav, 0.1, pose=(2.95, 0.0, 0.0))
    out = nav.cycle(0.1)
    assert out.state is NavState.GOAL_REACHED and not out.command.any()
    feed(nav, 0.2, pose=(1.0, 0.0, 0.0))            # pushed away, same goal re-sent: ignored
    assert nav.cycle(0.2).state is NavState.GOAL_REACHED
    solves = len(built['contouring'].calls)
    nav.on_goal(0.3, 3.0, 1.0, 0.0, 'map')           # a new goal
    assert nav.cycle(0.3).state is NavState.NAVIGATING
    assert len(built['contouring'].calls) == solves + 1


def test_goal_heading_ramp_and_aligning():
    assert goal_heading_weight(2.0, 1.0, 40.0) == 0.0
    assert goal_heading_weight(0.25, 1.0, 40.0) == pytest.approx(30.0)
    assert goal_heading_weight(0.0, 1.0, 40.0) == 40.0
    nav, built = make_navigator(require_goal_heading=True, goal_align_start_dist=1.0,
                                goal_yaw_tolerance=0.1, align_yaw_gain=2.0)
    feed(nav, 0.0, pose=(2.5, 0.0, 0.0), goal=(3.0, 0.0, 1.0))
    nav.cycle(0.0)
    call = built['contouring'].calls[-1]
    assert call.goal_yaw == 1.0 and call.goal_yaw_weight == pytest.approx(20.0)
    feed(nav, 0.1, pose=(2.95, 0.0, 0.0), goal=None)
    out = nav.cycle(0.1)
    assert out.state is NavState.ALIGNING
    np.testing.assert_allclose(out.command, [0.0, 0.0, 1.0])   # 2.0 * 1.0 capped at omega_max
    feed(nav, 0.2, pose=(2.95, 0.0, 0.8), goal=None)
    assert nav.cycle(0.2).command[2] == pytest.approx(0.4)
    feed(nav, 0.3, pose=(2.95, 0.0, 0.95), goal=None)
    assert nav.cycle(0.3).state is NavState.GOAL_REACHED


def test_soft_hold_bridges_failed_solves_with_the_decayed_command():
    nav, _ = make_navigator(script=[(0.4, 0.0, 0.0), None])
    feed(nav, 0.0)
    commands = [nav.cycle(0.01 * i).command[0] for i in range(6)]
    np.testing.assert_allclose(commands, [0.4, 0.24, 0.144, 0.0864, 0.0, 0.0])
    assert nav.counters['consecutive_failures'] == 5


def test_adaptive_limit_reaches_the_tracker_and_the_diagnostics():
    nav, built = make_navigator(script=[None])
    feed(nav, 0.0)
    for i in range(21):
        nav.cycle(0.01 * i)
    assert built['contouring'].limits[-1] == pytest.approx(0.45)
    assert nav.cycle(0.3).diagnostics['vx_max_eff'] == '0.365'


def test_final_clamp_bounds_every_command_and_counts():
    nav, _ = make_navigator(script=[(0.9, 0.0, -5.0)])
    feed(nav, 0.0)
    out = nav.cycle(0.0)
    np.testing.assert_allclose(out.command, [0.5, 0.0, -1.0])
    assert out.diagnostics['clamped_commands'] == '1'


def test_tracker_exception_and_non_finite_prediction_are_failures():
    nav, _ = make_navigator(script=[(0.4, 0.0, 0.0), RuntimeError('boom'), (np.nan, 0, 0)])
    feed(nav, 0.0)
    nav.cycle(0.0)
    out = nav.cycle(0.1)
    assert 'RuntimeError' in out.reason and out.level == WARN
    assert out.command[0] == pytest.approx(0.24)
    out = nav.cycle(0.2)
    assert out.command[0] == pytest.approx(0.144) and nav.counters['solve_failures'] == 2
    assert out.prediction is None and out.diagnostics['success'] == 'false'


def test_mode_switch_and_tracker_config_change_take_effect_next_cycle():
    nav, built = make_navigator()
    feed(nav, 0.0)
    nav.cycle(0.0)
    nav.set_node_config(replace(nav.config, mpc_mode='tracking'))
    out = nav.cycle(0.1)
    assert out.diagnostics['mode'] == 'tracking' and len(built['tracking'].calls) == 1
    assert built['tracking'].resets == 1
    assert out.command[0] == pytest.approx(0.3)          # tracking config's vx_max
    nav.set_tracker_config('tracking', LimitsConfig(vx_max=0.2))
    out = nav.cycle(0.2)
    assert built['tracking'].updates[-1].vx_max == 0.2
    assert built['tracking'].limits[-1] == 0.2 and out.command[0] == pytest.approx(0.2)
    nav.set_node_config(replace(nav.config, mpc_mode='contouring'))
    assert nav.cycle(0.3).command[0] == pytest.approx(0.4)
    assert len(built['contouring'].calls) == 2


def test_structural_change_holds_zero_one_cycle_before_the_rebuild():
    nav, built = make_navigator()
    feed(nav, 0.0)
    nav.cycle(0.0)
    nav.tracker('tracking')
    nav.set_tracker_config('contouring', LimitsConfig(N=20))
    nav.set_tracker_config('tracking', LimitsConfig(vx_max=0.3, N=20))
    out = nav.cycle(0.1)
    assert out.state is NavState.STOPPED and 'N changed' in out.reason
    assert not out.command.any() and not built['contouring'].updates
    out = nav.cycle(0.2)                              # rebuilt (both), driving again
    assert out.state is NavState.NAVIGATING and out.command[0] == pytest.approx(0.4)
    assert built['contouring'].config.N == 20 and built['tracking'].config.N == 20
    assert built['contouring'].resets == 2            # the rebuilt NLP starts cold
    nav.set_tracker_config('contouring', LimitsConfig(N=20, vx_max=0.35))
    assert nav.cycle(0.3).command[0] == pytest.approx(0.35)   # no rebuild: no hold


def test_deadline_misses_are_counted():
    nav, _ = make_navigator()
    feed(nav, 0.0)
    nav.cycle(0.0, period_s=10.0)
    assert nav.counters['deadline_misses'] == 0
    nav.cycle(0.0, period_s=1e-9)
    assert nav.counters['deadline_misses'] == 1


def test_node_config_defaults_are_valid_and_cross_checked():
    assert MPCNodeConfig().validate() == []
    bad = MPCNodeConfig(adaptive_fail_rate_low=0.5, adaptive_fail_rate_high=0.3, odom_topic='')
    assert len(bad.validate()) == 2


def test_core_does_not_import_rclpy():
    code = ('import sys, a_star_mpc_planner.navigator, a_star_mpc_planner.mpc_node_config as c, '
            'a_star_mpc_planner.tracker_bank as b; c.mpc_node_parameter_groups(); '
            'b.default_tracker_factories(); print("rclpy" in sys.modules)')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == 'False'


def test_params_file_matches_the_node_parameters():
    groups = mpc_node_parameter_groups()
    specs = {s.name: s for _, group_specs in groups.values() for s in group_specs}
    values = load_node_params(DEFAULT_PARAMS, 'mpc_node')
    assert yaml_mismatches(values, list(specs.values())) == []
    assert values['mpc_mode'] == 'contouring' and values['odom_topic'] == 'odom'


@pytest.mark.parametrize('mode', ['contouring', 'tracking'])
def test_real_tracker_arrives_aligned_with_the_goal_heading(mode):
    """Closed loop on the plant model: the section 4 ramp turns the robot on the way in."""
    from a_star_mpc_planner.mpc_tracker import MPCConfig
    from a_star_mpc_planner.mpcc_tracker import MPCCConfig
    from tracker_harness import simulate_step
    cfg = MPCNodeConfig(mpc_mode=mode, require_goal_heading=True)
    nav = Navigator(cfg, {'contouring': MPCCConfig(), 'tracking': MPCConfig()})
    path = np.column_stack([np.linspace(0.0, 2.0, 41), np.zeros(41)])
    nav.on_goal(0.0, 2.0, 0.0, math.pi / 2, 'map')
    state, states = np.zeros(6), []
    for k in range(150):
        nav.on_odom(0.1 * k, state, 'map', 'base_link')
        nav.on_path(0.1 * k, path, 'map')
        out = nav.cycle(0.1 * k)
        states.append(out.state)
        if out.state is NavState.GOAL_REACHED:
            break
        state = simulate_step(state, out.command, nav.tracker().config)
    assert states[-1] is NavState.GOAL_REACHED, states[-5:]
    assert math.hypot(state[0] - 2.0, state[1]) <= cfg.goal_xy_tolerance
    assert abs(wrap_angle(state[2] - math.pi / 2)) <= cfg.goal_yaw_tolerance
    # an in-place turn of 90 degrees would take over 15 ALIGNING cycles at mpc_omega_max
    assert states.count(NavState.ALIGNING) < 12, states.count(NavState.ALIGNING)
    assert not nav.cycle(0.1 * k + 0.1).command.any()
