"""
Braking as planned: the default command rule stops the robot where its plan said.

A robot cruising at 0.45 m/s meets an obstacle point 0.6 m ahead on its path and must
stop. The tracking MPC plans a full stop (about 0.05 m on); the simulator (its lag in
10 ms steps) then runs the commands. With ``u0`` (the default) the robot stops within
2 cm of the plan; with ``post_lag`` (``x_pred[1, 3:6]``, whose command the base lags
a second time) it runs on about twice as far.
"""

from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest

from a_star_mpc_planner.control.mpc_node_config import MPCNodeConfig
from a_star_mpc_planner.control.command_sources import command_of
from a_star_mpc_planner.mpc_tracker import MPCConfig, MPCTracker
from a_star_mpc_planner.simulation.simulator import SimConfig, Simulator

POINT = np.array([[0.6, 0.0]])
PATH = np.column_stack([np.linspace(0.0, 8.0, 81), np.zeros(81)])


@pytest.fixture(scope='module')
def controller():
    return MPCTracker(replace(MPCConfig(), backend='fatrop'))


def brake(controller, rule):
    """Return (the first plan's travel, the real travel) [m] of the braking scene."""
    controller.reset()
    sim = Simulator(SimConfig(physics_dt=0.01, vx_max=0.6, vy_max=0.6))
    sim.state[3] = 0.45
    planned = None
    for _ in range(40):
        result = controller.solve(sim.state.copy(), PATH, POINT)
        assert result.success, result.status
        planned = float(result.x_pred[-1, 0]) if planned is None else planned
        sim.set_command(*command_of(result, rule))
        sim.step(controller.config.dt)
        if abs(sim.state[3]) < 1e-3:
            break
    return planned, float(sim.state[0])


def test_the_default_rule_stops_where_the_plan_says(controller):
    assert MPCNodeConfig().command_rule == 'u0'
    planned, real = brake(controller, 'u0')
    assert planned < 0.1, planned                          # the plan is a full stop
    assert real - planned < 0.025, (planned, real)
    _, late = brake(controller, 'post_lag')
    assert late - planned > 0.04, (planned, late)          # the spec's rule runs on


def test_command_of_reads_the_rule():
    result = SimpleNamespace(x_pred=np.array([[0.0] * 7, [0, 0, 0, 0.2, 0.1, 0.3, 0]]),
                             u_opt=np.array([[0.05, 0.02, 0.1, 9.0]]))
    np.testing.assert_allclose(command_of(result, 'u0'), [0.05, 0.02, 0.1])
    np.testing.assert_allclose(command_of(result, 'post_lag'), [0.2, 0.1, 0.3])
