"""
The solver's initial guesses that need no previous solution: a held robot, and the cold guess.

:func:`cold_guess_states` follows the path fit at given arc lengths, at the speeds their
increments give; :func:`held_state` is the prediction of a robot held at rest.
"""

from typing import Tuple

import numpy as np

from ...common.geometry import wrap_angle


def held_state(state, n_rows: int, n_cols: int) -> np.ndarray:
    """(n_rows, n_cols) prediction holding ``state`` (zeros where it is non-finite)."""
    out = np.zeros((n_rows, n_cols))
    try:
        x = np.asarray(state, dtype=float).reshape(-1)[:6]
        x = np.where(np.isfinite(x), x, 0.0)
        out[:, :len(x)] = x
        out[:, 3:6] = 0.0                            # a held robot is at rest
    except (TypeError, ValueError):
        pass
    return out


def cold_guess_states(inputs, thetas: np.ndarray, dt: float,
                      vx_max: float) -> Tuple[np.ndarray, np.ndarray]:
    """
    Physical states (N+1, 6) and commands (N, 3) that follow the fit at ``thetas``.

    Yaw follows the path tangent (unwrapped near the robot's yaw); speeds follow the
    theta increments, so a guess that stops short of an obstacle also stops the robot.
    """
    fit = inputs.fit
    n = len(thetas) - 1
    pos = fit.point(thetas)
    tangent = fit.tangent(thetas)
    yaw = np.arctan2(tangent[:, 1], tangent[:, 0])
    yaw = inputs.state[2] + wrap_angle(yaw - inputs.state[2])
    if fit.s_max <= 0.0:
        pos[:] = inputs.state[:2]
        yaw[:] = inputs.state[2]
    x = np.zeros((n + 1, 6))
    x[:, 0:2] = pos
    x[:, 2] = yaw
    speed = np.minimum(np.diff(thetas) / dt, vx_max)
    x[1:, 3] = speed
    x[1:, 5] = np.diff(yaw) / dt
    x[0] = inputs.state
    u = np.column_stack([speed, np.zeros(n), x[1:, 5]])
    return x, u
