"""The first-order actuator lag model of docs/MPCC.md section 1, symbolic or numeric."""

import math

import casadi as ca
import numpy as np


def lag_factor(step_s: float, tau_s: float) -> float:
    """Exact-ZOH first-order lag factor ``1 - exp(-step / tau)`` (docs/MPCC.md section 1)."""
    return 1.0 - math.exp(-step_s / tau_s)


def lag_step(x, u, lag_v: float, lag_w: float, dt: float):
    """
    One step of the model (docs/MPCC.md section 1) for x=[px,py,yaw,vx,vy,wz], u=[vx,vy,wz]_cmd.

    Works on casadi symbols and on plain numbers (returns a list of 6 entries).
    Positions integrate the post-lag body velocity.
    """
    px, py, yaw, vx, vy, wz = (x[i] for i in range(6))
    vx_n = (1.0 - lag_v) * vx + lag_v * u[0]
    vy_n = (1.0 - lag_v) * vy + lag_v * u[1]
    wz_n = (1.0 - lag_w) * wz + lag_w * u[2]
    c, s = ca.cos(yaw), ca.sin(yaw)
    return [px + (vx_n * c - vy_n * s) * dt,
            py + (vx_n * s + vy_n * c) * dt,
            yaw + wz_n * dt,
            vx_n, vy_n, wz_n]


# The shapes of the body-frame velocity limit: box |vx| <= vx_max, |vy| <= vy_max, or
# ellipse (vx / vx_max)^2 + (vy / vy_max)^2 <= 1 (a legged or mecanum base).
VELOCITY_LIMITS = ('box', 'ellipse')


def ellipse_ratio(vx, vy, vx_max: float, vy_max: float):
    """(vx / vx_max)^2 + (vy / vy_max)^2, with a zero limit counting only a zero velocity."""
    def term(v, v_max):
        return (v / v_max) ** 2 if v_max > 0.0 else (0.0 if v == 0.0 else math.inf)
    return term(vx, vx_max) + term(vy, vy_max)


def clamp_planar_velocity(vx: float, vy: float, vx_max: float, vy_max: float,
                          shape: str = 'box', vx_min: float = 0.0):
    """
    Return (vx, vy) inside the limit ``shape``: the box clipped, or the ellipse scaled.

    The ellipse scales the velocity radially onto its edge (the direction is kept); a
    negative vx (down to ``vx_min``) uses ``-vx_min`` as the semi-axis.
    """
    if shape == 'ellipse':
        vy = vy if vy_max > 0.0 else 0.0           # a zero semi-axis: that velocity is 0
        ratio = ellipse_ratio(vx, vy, -vx_min if vx < 0.0 else vx_max, vy_max)
        if ratio > 1.0:
            scale = 1.0 / math.sqrt(ratio) if math.isfinite(ratio) else 0.0
            vx, vy = vx * scale, vy * scale
    return min(max(vx, vx_min), vx_max), min(max(vy, -vy_max), vy_max)


def lag_rollout(state, command_times, commands, t_from: float, t_to: float, tau_v: float,
                tau_w: float, max_step_s: float = 0.005):
    """
    Predict ``state`` [px, py, yaw, vx, vy, wz] measured at ``t_from`` forward to ``t_to``.

    The commands (K, 3) take effect at ``command_times`` (K,, increasing); before the first
    one the first applies. Steps of at most ``max_step_s`` through :func:`lag_step`.
    Returns the state at ``t_to`` (a copy of ``state`` when ``t_to <= t_from``).
    """
    x = [float(v) for v in state]
    times = list(command_times)
    t = float(t_from)
    if not times or t_to <= t:
        return x
    edges = sorted({t, float(t_to)} | {c for c in times if t < c < t_to})
    for start, end in zip(edges[:-1], edges[1:]):
        index = max(0, sum(1 for c in times if c <= start + 1e-12) - 1)
        u = [float(v) for v in commands[index]]
        n = max(1, int(math.ceil((end - start) / max_step_s - 1e-9)))
        h = (end - start) / n
        lag_v, lag_w = lag_factor(h, tau_v), lag_factor(h, tau_w)
        for _ in range(n):
            x = [float(v) for v in lag_step(x, u, lag_v, lag_w, h)]
    return x


def hold_command_positions(state, commands, n_steps: int, dt: float, tau_v: float,
                           tau_w: float):
    """
    Positions (S, n_steps + 1, 2) of ``state`` under each constant command of ``commands``.

    The numpy form of ``n_steps`` :func:`lag_step` calls for S commands (S, 3) at once
    (a zero command is braking). Row 0 is the state's position.
    """
    return hold_command_states(state, commands, n_steps, dt, tau_v, tau_w)[:, :, :2]


def hold_command_states(state, commands, n_steps: int, dt: float, tau_v: float,
                        tau_w: float):
    """States (S, n_steps + 1, 6) [px, py, yaw, vx, vy, wz], as :func:`hold_command_positions`."""
    x = np.asarray(state, dtype=float).reshape(-1)
    u = np.asarray(commands, dtype=float).reshape(-1, 3)
    a_v, a_w = 1.0 - lag_factor(dt, tau_v), 1.0 - lag_factor(dt, tau_w)
    k = np.arange(1, n_steps + 1)
    decay_v, decay_w = a_v ** k, a_w ** k                      # (n,)
    vx = u[:, 0:1] + (x[3] - u[:, 0:1]) * decay_v              # post-lag, steps 1..n
    vy = u[:, 1:2] + (x[4] - u[:, 1:2]) * decay_v
    wz = u[:, 2:3] + (x[5] - u[:, 2:3]) * decay_w
    yaw = x[2] + dt * np.cumsum(wz, axis=1)                    # yaw after steps 1..n
    yaw_before = np.concatenate([np.full((len(u), 1), x[2]), yaw[:, :-1]], axis=1)
    c, s = np.cos(yaw_before), np.sin(yaw_before)
    out = np.empty((len(u), n_steps + 1, 6))
    out[:, 0] = x[:6]
    out[:, 1:, 0] = x[0] + dt * np.cumsum(vx * c - vy * s, axis=1)
    out[:, 1:, 1] = x[1] + dt * np.cumsum(vx * s + vy * c, axis=1)
    out[:, 1:, 2], out[:, 1:, 3], out[:, 1:, 4], out[:, 1:, 5] = yaw, vx, vy, wz
    return out
