"""
Closed-loop harness for the controllers (tests and benchmarks): the plant is their own model.

The command rule is the node's (``navigator.Navigator._solve``, its ``command_rule``): by
default it publishes ``u_opt[0]``, the command the plan gives the lagged plant (``post_lag``,
the spec's ``x_pred[1, 3:6]``, stops later than planned: docs/MPCC.md); the plant's lag
then acts on that command.
"""

from dataclasses import dataclass
import math

import numpy as np

from ..control.mpc.lag_model import lag_factor, lag_step
from ..control.command_sources import command_of


def simulate_step(state: np.ndarray, command: np.ndarray, config) -> np.ndarray:
    """Apply one command for ``config.dt`` to the plant model (numpy)."""
    lag_v, lag_w = lag_factor(config.dt, config.tau_v), lag_factor(config.dt, config.tau_w)
    return np.array([float(v) for v in lag_step(state, command, lag_v, lag_w, config.dt)])


def node_command(result, rule: str = 'u0') -> np.ndarray:
    """Return the command the node publishes for a solve under ``rule`` (zero on failure)."""
    return command_of(result, rule) if result.success else np.zeros(3)


@dataclass
class ClosedLoopRun:
    """Outcome of :func:`closed_loop`."""

    states: np.ndarray        # (T+1, 6) robot states, plant-simulated
    results: list             # one controller result per step
    reached: bool             # ended within goal_tol of the path end
    time_to_goal_s: float     # steps x dt until reached (inf if never)
    min_obstacle_distance_m: float


def closed_loop(controller, state, path, obstacles=None, steps=150, goal_tol=0.05,
                goal_yaw=None, goal_yaw_weight=0.0) -> ClosedLoopRun:
    """
    Drive the plant model with ``controller`` (the node's command rule); stop at the path end.

    The plant is the controller's own lag model, so this checks the controller, not the
    model mismatch.
    """
    cfg = controller.config
    goal = np.asarray(path, dtype=float)[-1, :2]
    x = np.asarray(state, dtype=float).copy()
    states, results = [x.copy()], []
    reached, t_goal = False, math.inf
    for k in range(steps):
        res = controller.solve(x, path, obstacles, goal_yaw, goal_yaw_weight)
        results.append(res)
        x = simulate_step(x, node_command(res), cfg)
        states.append(x.copy())
        if np.hypot(*(x[:2] - goal)) < goal_tol:
            reached, t_goal = True, (k + 1) * cfg.dt
            break
    states = np.array(states)
    dmin = math.inf
    if obstacles is not None and len(obstacles):
        obs = np.asarray(obstacles, dtype=float).reshape(-1, 2)
        dmin = float(np.min(np.linalg.norm(states[:, None, :2] - obs[None], axis=2)))
    return ClosedLoopRun(states, results, reached, t_goal, dmin)
