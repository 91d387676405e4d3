"""
More people than slots: who fills the slots, and who the answer is checked against.

With more predicted discs than ``max_moving_obstacles`` the slots go, at each stage, to
the people nearest where the robot will be then: the shifted warm plan, or with no warm
plan the cold guess along the path, never the robot's current position alone (issue 33,
item 6). The answer is then checked against every person the solve was given, slotted
or not: a plan through a person left out of the slots is a solve failure.
"""

import numpy as np
import pytest

from a_star_mpc_planner.mpc_tracker import MPCConfig, MPCTracker
from a_star_mpc_planner.mpcc_tracker import MPCCConfig, MPCCTracker
from a_star_mpc_planner.control.mpc.lag_model import hold_command_positions
from a_star_mpc_planner.control.mpc.obstacles import CLEARANCE_TOLERANCE_M, clearance_shortfall

LINE = np.column_stack([np.linspace(0.0, 6.0, 61), np.zeros(61)])
AT_REST = np.zeros(6)
RADIUS = 0.25                 # every person's disc
# nine people standing beside the start, one standing on the path 1.8 m ahead (the last)
BESIDE = ((-0.8, 0.8), (-0.4, -0.8), (0.0, 0.8), (0.3, -0.8), (0.6, 0.85), (-1.0, -0.9),
          (-0.2, 1.1), (0.4, -1.1), (0.8, -0.9))
AHEAD = (1.8, 0.0)
CONTROLLERS = {'mpcc': (MPCCTracker, MPCCConfig), 'mpc': (MPCTracker, MPCConfig)}


def standing(places, n_stages):
    """Predicted discs (n, n_stages, 3) of people standing at ``places``."""
    return np.array([np.tile([x, y, RADIUS], (n_stages, 1)) for x, y in places])


def solve_seeing_slots(controller, state, people):
    """Solve along LINE; return the result and the discs (N+1, K, 3) put in the slots."""
    seen = []
    param_values = controller._param_values

    def record(inputs):
        seen.append(inputs.moving.copy())
        return param_values(inputs)
    controller._param_values = record
    try:
        result = controller.solve(state, LINE, None, moving_obstacles=people)
    finally:
        del controller._param_values
    return result, seen[0]


def slotted(slots, person):
    """Per stage (N+1,): whether ``person`` (N+1, 3) fills one of the slots."""
    return np.isclose(slots, person[:, None, :]).all(axis=2).any(axis=1)


def shortfall(controller, state, result, people):
    """How far the plan comes inside obs_r of any of ``people`` beyond braking [m]."""
    cfg = controller.config
    brake = hold_command_positions(state, np.zeros((1, 3)), cfg.N, cfg.dt, cfg.tau_v,
                                   cfg.tau_w)[0]
    return clearance_shortfall(result.x_pred[:, :2], brake, np.zeros((0, 2)),
                               people.transpose(1, 0, 2), cfg.obs_r)


@pytest.mark.parametrize('backend', ['acados', 'fatrop'])
@pytest.mark.parametrize('mode', sorted(CONTROLLERS))
def test_with_no_warm_plan_the_person_ahead_on_the_path_fills_a_slot(mode, backend):
    tracker, config = CONTROLLERS[mode]
    controller = tracker(config(backend=backend))
    n_stages = controller.config.N + 1
    people = standing(BESIDE + (AHEAD,), n_stages)
    assert len(people) > controller.config.max_moving_obstacles
    result, slots = solve_seeing_slots(controller, AT_REST, people)       # no warm plan
    ahead = slotted(slots, people[-1])
    near = int(np.argmin(np.linalg.norm(result.x_pred[:, :2] - AHEAD, axis=1)))
    # before: ranked by the robot's position at rest, the nine beside it took every slot
    assert ahead[near] and ahead[-1], (near, np.flatnonzero(ahead))
    assert result.success, result.status
    # before: the plan went 0.55 m (MPCC) / 0.23 m (tracking) inside obs_r of the person
    assert shortfall(controller, AT_REST, result, people)[0] <= CLEARANCE_TOLERANCE_M


@pytest.mark.parametrize('backend', ['acados', 'fatrop'])
def test_a_plan_through_a_person_left_out_of_the_slots_is_refused(backend):
    controller = MPCCTracker(MPCCConfig(backend=backend))
    cfg = controller.config
    assert controller.solve(AT_REST, LINE).success        # a warm plan: full speed ahead
    n_stages = cfg.N + 1
    t = np.arange(n_stages) * cfg.dt
    group = standing(((2.0, 0.0), (2.3, 0.3), (2.3, -0.3)), n_stages)   # ahead on the path
    walker = np.column_stack([np.full(n_stages, 1.2), -1.5 + 0.3 * t,  # crosses at 1.2 m
                              np.full(n_stages, RADIUS)])
    people = np.concatenate([group, walker[None]])
    result, slots = solve_seeing_slots(controller, AT_REST, people)
    out = np.flatnonzero(~slotted(slots, walker))
    # the warm plan runs into the group: there the group fills the three slots
    assert len(out) and out[-1] == cfg.N, out
    if result.success:                    # a plan may only stand if it keeps clear of all
        short, where = shortfall(controller, AT_REST, result, people)
        # before: accepted, 0.41 m inside obs_r of the walker (checked against the slots)
        assert short <= CLEARANCE_TOLERANCE_M, (short, where)
    else:
        assert 'inside obs_r at moving obstacle 3' in result.status, result.status
        assert np.all(result.u_opt == 0.0)                     # a failure: soft-hold
    controller.reset()
    assert controller.solve(AT_REST, LINE, None, moving_obstacles=group).success, (
        'the same scene without the walker is fine')
