"""
Random obstacle scenes on both backends: no accepted plan through an obstacle, no collision.

Seeded scenes (their own generator, below): a straight or arc local path, 1-3 obstacle
points 0.5-2 m ahead of the robot or beside the path, a start speed of 0 to vx_max, and
1-8 people walking across at constant velocity (their predictions are exact). Each
scene gets a fresh controller's cold solve and two warm ones; every accepted plan is
measured here, independently of the controllers' own check. Then short closed loops on the
lag plant with the node's command rule (``x_pred[1, 3:6]``, zero on a failure) count
collisions: the robot centre within ``robot_radius`` of a point or a person's disc.
"""

from dataclasses import replace
import math

import numpy as np
import pytest

from a_star_mpc_planner.mpcc_tracker import MPCCConfig, MPCCTracker
from a_star_mpc_planner.control.mpc.obstacles import CLEARANCE_TOLERANCE_M
from a_star_mpc_planner.simulation.closed_loop import node_command, simulate_step
from a_star_mpc_planner.simulation.random_scenes import make_scene as new_scene, predictions

CONFIG = MPCCConfig(N=40, dt=0.1, vx_max=0.45, vy_max=0.45, vtheta_max=0.55, max_iter=120)
ROBOT_RADIUS = 0.20           # mpc_node's robot_radius
SCENES, LOOPS, LOOP_STEPS = 16, 6, 40


def make_scene(rng):
    """Return a scene of :func:`~.random_scenes.make_scene` at this config's vx_max."""
    return new_scene(rng, CONFIG.vx_max)


def braking(state, steps):
    """Positions (steps + 1, 2) of a zero command from ``state`` on the plant."""
    out, x = [np.asarray(state)[:2]], np.asarray(state, dtype=float)
    for _ in range(steps):
        x = simulate_step(x, np.zeros(3), CONFIG)
        out.append(x[:2])
    return np.array(out)


def plan_shortfall(result, state, points, discs):
    """How far the plan comes inside obs_r of the points or of any person, slotted or not [m]."""
    xy = result.x_pred[:, :2]
    worst = float(np.max(CONFIG.obs_r - np.linalg.norm(xy[:, None] - points[None], axis=2)))
    brake = braking(state, CONFIG.N)
    gap = np.linalg.norm(xy[None] - discs[:, :, :2], axis=2) - discs[:, :, 2]
    need = np.minimum(CONFIG.obs_r,
                      np.linalg.norm(brake[None] - discs[:, :, :2], axis=2) - discs[:, :, 2])
    return max(worst, float(np.max(need - gap)))


@pytest.fixture(scope='module', params=['acados', 'fatrop'])
def controller(request):
    return MPCCTracker(replace(CONFIG, backend=request.param))


def test_no_accepted_plan_passes_an_obstacle_cold_or_warm(controller):
    rng = np.random.default_rng(20)
    accepted, worst = 0, -math.inf
    for scene in range(SCENES):
        state, path, points, walkers, radii = make_scene(rng)
        controller.reset()
        x = state
        for k in range(3):                       # cold, then warm
            discs = predictions(walkers, radii, k * CONFIG.dt, CONFIG.N + 1, CONFIG.dt)
            result = controller.solve(x, path, points, moving_obstacles=discs)
            if result.success:
                accepted += 1
                short = plan_shortfall(result, x, points, discs)
                worst = max(worst, short)
                assert short <= CLEARANCE_TOLERANCE_M + 1e-9, (scene, k, short, result.status)
                x = simulate_step(x, node_command(result), CONFIG)
    assert accepted >= 2 * SCENES, accepted      # the check must not refuse everything


def test_closed_loops_among_points_and_people_never_collide(controller):
    rng = np.random.default_rng(2020)
    least, moved = math.inf, 0.0
    for scene in range(LOOPS):
        state, path, points, walkers, radii = make_scene(rng)
        controller.reset()
        x = state
        for k in range(LOOP_STEPS):
            t = k * CONFIG.dt
            discs = predictions(walkers, radii, t, CONFIG.N + 1, CONFIG.dt)
            result = controller.solve(x, path, points, moving_obstacles=discs)
            x = simulate_step(x, node_command(result), CONFIG)
            now = predictions(walkers, radii, t + CONFIG.dt, 1, CONFIG.dt)[:, 0]
            gaps = np.concatenate([np.linalg.norm(points - x[:2], axis=1),
                                   np.linalg.norm(now[:, :2] - x[:2], axis=1) - now[:, 2]])
            least = min(least, float(gaps.min()))
            assert gaps.min() >= ROBOT_RADIUS, (scene, k, gaps.min(), controller.config.backend)
        moved += float(np.hypot(*(x[:2] - state[:2])))
    assert moved > 0.5 * LOOPS, moved            # the loops drove, they did not only stop
