"""The first-order actuator lag model of MPCC_spec section 2, symbolic or numeric."""

import math

import casadi as ca


def lag_factor(step_s: float, tau_s: float) -> float:
    """Exact-ZOH first-order lag factor ``1 - exp(-step / tau)`` (spec section 2)."""
    return 1.0 - math.exp(-step_s / tau_s)


def lag_step(x, u, lag_v: float, lag_w: float, dt: float):
    """
    One step of the spec's model (section 2) for x=[px,py,yaw,vx,vy,wz], u=[vx,vy,wz]_cmd.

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
