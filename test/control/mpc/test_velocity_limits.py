"""The (vx, vy) limit shapes: box and ellipse, in the controllers, the clamps and T*."""

import math

from a_star_mpc_planner.control.mpc_node_config import MPCNodeConfig
from a_star_mpc_planner.control.navigator import Navigator, NavState
from a_star_mpc_planner.control.filters import clamp_command
from a_star_mpc_planner.simulation.simulator import SimConfig, Simulator
from a_star_mpc_planner.simulation.time_optimal import (solve_time_optimal, straight_line_time,
                                                        TimeOptimalConfig)
from a_star_mpc_planner.control.mpc.registry import make_controller, parameter_groups, CONTROLLERS
import numpy as np
import pytest

VX, VY = 0.45, 0.20


def ratio(vx, vy):
    """Return (vx/VX)^2 + (vy/VY)^2."""
    return (np.asarray(vx) / VX) ** 2 + (np.asarray(vy) / VY) ** 2


@pytest.mark.parametrize('backend', ['fatrop', 'ipopt', 'acados'])
@pytest.mark.parametrize('mode', ['contouring', 'tracking'])
def test_the_ellipse_holds_at_every_stage_of_both_controllers(mode, backend):
    config = CONTROLLERS[mode].config_cls(velocity_limits='ellipse', jit='off', backend=backend,
                                          N=20)
    controller = make_controller(mode, config)
    # acados' real-time iteration meets the constraint as linearised at the last iterate:
    # measured within 1e-3 of the squared norm (0.05 % in speed), asserted within 1e-2;
    # the node's final clamp (test below) puts every published command on the ellipse
    tolerance = 1e-2 if controller.solver_summary.startswith('acados') else 1e-6
    path = np.array([[0.0, 0.0], [1.0, 0.8], [3.0, 0.8]])     # 39 deg off the heading
    state = [0.0, 0.0, 0.0, 0.3, 0.0, 0.0]
    for _ in range(3):
        result = controller.solve(state, path)
        assert result.success, result.status
        assert np.all(ratio(result.u_opt[:, 0], result.u_opt[:, 1]) <= 1.0 + tolerance)
        state = result.x_pred[1, :6]
    assert np.max(np.abs(result.u_opt[:, 1])) > 0.01        # it does use vy


def test_clamps_scale_onto_the_ellipse_and_the_box_clips():
    safe, clamped = clamp_command([1.0, 1.0, 0.0], VX, VY, 1.0, shape='ellipse')
    assert clamped and ratio(*safe[:2]) == pytest.approx(1.0)
    assert safe[1] / safe[0] == pytest.approx(1.0)             # radial: direction kept
    safe, _ = clamp_command([1.0, 1.0, 0.0], VX, VY, 1.0)
    assert safe[:2] == pytest.approx([VX, VY])
    inside, clamped = clamp_command([0.2, 0.1, 0.0], VX, VY, 1.0, shape='ellipse')
    assert not clamped and inside[:2] == pytest.approx([0.2, 0.1])
    sim = Simulator(SimConfig(velocity_limits='ellipse', vx_max=VX, vy_max=VY))
    sim.set_command(0.45, 0.2, 0.0)
    assert ratio(*sim.command[:2]) == pytest.approx(1.0)


def test_the_ellipse_bound_holds_on_every_command_in_closed_loop():
    controllers = {mode: config for mode, (config, _) in parameter_groups().items()}
    controllers = {mode: type(c)(**{**c.__dict__, 'velocity_limits': 'ellipse'})
                   for mode, c in controllers.items()}
    navigator = Navigator(MPCNodeConfig(require_obstacle_data=False), controllers)   # no sensor
    navigator.controller()             # built before the loop, as mpc_node does at start-up
    sim = Simulator(SimConfig(velocity_limits='ellipse'), start=(0.0, 0.0, 0.0))
    path = np.column_stack([np.linspace(0.0, 2.0, 21), np.linspace(0.0, 1.5, 21)])
    navigator.on_goal(0.0, 2.0, 1.5, 0.0, frame_id='map')
    commands = []
    while sim.time_s < 4.0:
        navigator.on_odom(sim.time_s, sim.odometry(), 'map', 'base_link')
        navigator.on_path(sim.time_s, path, 'map')
        out = navigator.cycle(sim.time_s)
        assert out.state in (NavState.NAVIGATING, NavState.GOAL_REACHED), out.reason
        commands.append(out.command)
        sim.set_command(*out.command)
        sim.step(0.1)
    commands = np.array(commands)
    assert np.all(ratio(commands[:, 0], commands[:, 1]) <= 1.0 + 1e-9)
    assert np.hypot(*sim.state[:2]) > 1.0                       # and it got somewhere


@pytest.mark.parametrize('limits', [{'velocity_limits': 'ellipse'}, {'max_speed': VX}])
def test_ellipse_and_face_certificates_on_a_straight_line(limits):
    """Crabbing buys nothing under the ellipse or the speed cap: T* = D / vx_max + tau."""
    cfg = TimeOptimalConfig(vx_max=VX, vy_max=VY, tau_v=0.15, **limits)
    result = solve_time_optimal(np.column_stack([np.linspace(0.0, 3.0, 31), np.zeros(31)]),
                                config=cfg)
    assert result.success, result.status
    assert result.t_star == pytest.approx(straight_line_time(3.0, VX, 0.15), rel=0.015)
    assert result.t_star > straight_line_time(3.0, math.hypot(VX, VY), 0.15) * 1.05
    assert np.all(ratio(*result.controls[:, :2].T) <= 1.0 + 1e-6) or 'max_speed' in limits
