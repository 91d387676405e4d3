"""
T*: the minimum time to drive a given path under the robot's model and limits.

A free-final-time optimal control problem in CasADi (solved with IPOPT), used as a
time-optimality certificate for the closed-loop runs (``T_closed_loop / T*``)::

    min  T
    over T, x_0..x_N, u_0..u_{N-1}, s_0..s_N          h = T / N
    s.t. x_0 = start state [px, py, yaw, vx, vy, wz]
         x_{k+1} = f(x_k, u_k; h)                     the lag model, docs/MPCC.md section 1
         0 <= vx_cmd <= vx_max, |vy_cmd| <= vy_max, |wz_cmd| <= omega_max
         vx_cmd^2 + vy_cmd^2 <= max_speed^2           T*_face (max_speed = vx_max), optional
         (vx_cmd/vx_max)^2 + (vy_cmd/vy_max)^2 <= 1   velocity_limits = ellipse, optional
         |p_k - r(s_k)| <= corridor, k >= 1           lateral deviation in a small corridor
         0 <= s_k <= s_{k+1} <= L                      progress along the path, monotone
         |p_N - r(L)| <= goal_tolerance               arrive (speed free at arrival)

``r(s)`` is the path by arc length (a cubic B-spline through points resampled every
``resample_m``). The robot may crab (vy) and turn freely within the limits, so T* is the
time of the best manoeuvre the model allows, not of one that faces the path (T*_box).
With ``max_speed = vx_max`` crabbing buys no speed: T*_face, the certificate of a robot
that walks facing where it goes. The problem
is non-convex (the yaw decides which body velocities are usable): it is solved from four
initial guesses and the fastest local optimum is kept, so T* is the best time *found*
(an upper bound on the true minimum; a ratio T / T* can only be flattered by a miss).

On a straight path with vy_max = 0, T* has a closed form: the distance D is covered when
``V (T - tau_v (1 - exp(-T / tau_v))) = D`` (V = vx_max), i.e. T* ~ D / V + tau_v.
"""

from dataclasses import dataclass
import math
import time
from typing import Optional, Sequence

import casadi as ca
import numpy as np

from ..common.geometry import arc_lengths, distance_to_polyline, points_at_arc_length
from ..common.param_fields import param
from ..control.mpc.lag_model import lag_factor, lag_step, VELOCITY_LIMITS


@dataclass
class TimeOptimalConfig:
    """Model, limits and discretisation of the T* problem."""

    vx_max: float = param(0.45, 'max forward body velocity [m/s]', min=0.0, max=5.0)
    vy_max: float = param(0.20, 'max lateral body velocity [m/s]', min=0.0, max=5.0)
    omega_max: float = param(1.0, 'max yaw rate [rad/s]', min=0.0, max=10.0)
    tau_v: float = param(0.15, 'translational lag time constant [s]', min=1e-3, max=5.0)
    tau_w: float = param(0.10, 'rotational lag time constant [s]', min=1e-3, max=5.0)
    velocity_limits: str = param('box', 'shape of the (vx, vy) limit: box or ellipse',
                                 choices=VELOCITY_LIMITS)
    max_speed: float = param(0.0, 'cap on the command speed norm [m/s]; 0 = none (box); '
                             'vx_max = T*_face', min=0.0, max=5.0)
    corridor_m: float = param(0.05, 'allowed distance from the path [m]', min=1e-3, max=2.0)
    goal_tolerance_m: float = param(0.0, 'arrival radius round the path end [m] (0: exact)',
                                    min=0.0, max=2.0)
    step_s: float = param(0.1, 'target time step of the discretisation [s]', min=1e-3,
                          max=1.0)
    min_intervals: int = param(40, 'fewest time intervals N', min=4, max=100000)
    max_intervals: int = param(600, 'most time intervals N', min=4, max=100000)
    resample_m: float = param(0.05, 'path resampling step for r(s) [m]', min=1e-3, max=1.0)
    max_iter: int = param(3000, 'IPOPT iteration cap', min=1, max=100000)

    @classmethod
    def from_controller(cls, controller_config, **overrides) -> 'TimeOptimalConfig':
        """Take the limits and lag constants of a controller config (``ControllerConfig``)."""
        values = {name: getattr(controller_config, name) for name in (
            'vx_max', 'vy_max', 'omega_max', 'tau_v', 'tau_w', 'velocity_limits')}
        values.update(overrides)
        return cls(**values)


@dataclass
class TimeOptimalResult:
    """The T* solution: ``t_star`` [s] and the optimal trajectory."""

    success: bool
    t_star: float              # NaN when unsolved
    states: np.ndarray         # (N+1, 6) [px, py, yaw, vx, vy, wz]
    controls: np.ndarray       # (N, 3) [vx_cmd, vy_cmd, wz_cmd]
    path_length_m: float
    status: str
    solve_time_s: float
    max_deviation_m: float     # largest distance of the trajectory's nodes from the path


def straight_line_time(distance_m: float, v_max: float, tau_v: float) -> float:
    """Closed-form T* from rest on a straight line: solve V (T - tau (1 - e^{-T/tau})) = D."""
    from scipy.optimize import brentq
    if distance_m <= 0.0:
        return 0.0

    def shortfall(t):
        return v_max * (t - tau_v * (1.0 - math.exp(-t / tau_v))) - distance_m
    return float(brentq(shortfall, 0.0, distance_m / v_max + tau_v + 1.0, xtol=1e-12))


def _resample(path: np.ndarray, step: float):
    """Path points at arc-length spacing ``step`` (ends kept), and their arc lengths."""
    seg = np.hypot(*np.diff(path, axis=0).T)
    keep = np.concatenate([[True], seg > 1e-9])
    path = path[keep]
    cum = arc_lengths(path)
    n = max(4, int(math.ceil(cum[-1] / step)) + 1)
    s = np.linspace(0.0, cum[-1], n)
    return points_at_arc_length(path, s, cum), s


def _rollout_guess(cfg, x_start, ref, s_grid, heading, h, n, crab_angle):
    """
    Roll out a simple path follower through the model: a dynamically consistent guess.

    It moves along the path at a guessed speed with its body velocity ``crab_angle`` off
    the heading (yaw = path heading - crab_angle), steering back onto the path.
    """
    lag_v, lag_w = lag_factor(h, cfg.tau_v), lag_factor(h, cfg.tau_w)
    speed = 0.9 * _top_speed(cfg, crab_angle)
    length = float(s_grid[-1])
    x = np.array(x_start, dtype=float)
    states, controls, s_nodes = [x.copy()], [], [0.0]
    s_now = 0.0
    for _ in range(n):
        s_ahead = min(s_now + speed * h * 3.0, length)
        target = np.array([np.interp(s_ahead, s_grid, ref[:, 0]),
                           np.interp(s_ahead, s_grid, ref[:, 1])])
        phi = float(np.interp(min(s_now, s_grid[-2]), s_grid[:-1], heading))
        remaining = max(length - s_now, 0.0)
        v_world = speed * np.array([math.cos(phi), math.sin(phi)]) * min(1.0, 2.0 * remaining)
        v_world = v_world + 2.0 * (target - x[:2] - v_world * h * 3.0)
        c, s = math.cos(x[2]), math.sin(x[2])
        body = np.array([c * v_world[0] + s * v_world[1], -s * v_world[0] + c * v_world[1]])
        yaw_err = math.remainder(phi - crab_angle - x[2], 2.0 * math.pi)
        u = np.array([np.clip(body[0], 0.0, cfg.vx_max),
                      np.clip(body[1], -cfg.vy_max, cfg.vy_max),
                      np.clip(3.0 * yaw_err, -cfg.omega_max, cfg.omega_max)])
        x = np.array([float(v) for v in lag_step(x, u, lag_v, lag_w, h)])
        near = np.hypot(ref[:, 0] - x[0], ref[:, 1] - x[1])
        window = (s_grid >= s_now - 0.2) & (s_grid <= s_now + 0.5)
        s_now = max(s_now, float(s_grid[window][np.argmin(near[window])]))
        states.append(x.copy())
        controls.append(u)
        s_nodes.append(s_now)
    return np.array(states), np.array(controls), np.array(s_nodes)


def _top_speed(cfg, crab_angle: float) -> float:
    """Return the speed the limits allow crabbing (any ``crab_angle``) or facing the path."""
    speed = math.hypot(cfg.vx_max, cfg.vy_max) if crab_angle else cfg.vx_max
    return min(speed, cfg.max_speed) if cfg.max_speed > 0.0 else speed


def _path_guess(x_start, ref, s_grid, heading, t_guess, n):
    """Guess the path itself at constant speed, facing it (not dynamically consistent)."""
    length = float(s_grid[-1])
    frac = np.linspace(0.0, 1.0, n + 1)
    s_nodes = frac * length
    yaw_path = np.interp(s_nodes, s_grid[:-1], heading)
    yaw = yaw_path + (x_start[2] - yaw_path[0]) * np.exp(-5.0 * frac)
    speed = length / t_guess
    states = np.column_stack([np.interp(s_nodes, s_grid, ref[:, 0]),
                              np.interp(s_nodes, s_grid, ref[:, 1]), yaw,
                              np.full(n + 1, speed), np.zeros(n + 1), np.zeros(n + 1)])
    controls = np.column_stack([np.full(n, speed), np.zeros(n), np.diff(yaw) / (t_guess / n)])
    return states, controls, s_nodes


def _failure(status: str, length: float, start: Sequence[float], t0: float):
    return TimeOptimalResult(False, float('nan'), np.array([list(start)[:6]]),
                             np.zeros((0, 3)), length, status, time.perf_counter() - t0,
                             float('nan'))


def solve_time_optimal(path, start_state: Optional[Sequence[float]] = None,
                       config: Optional[TimeOptimalConfig] = None,
                       verbose: bool = False) -> TimeOptimalResult:
    """
    Find the minimum time along ``path`` ((K, 2) points) from ``start_state``.

    The default start is at rest on the path's first point, facing its first segment.
    Never raises: bad input or no solution gives ``success=False`` and a ``status``.
    """
    t0 = time.perf_counter()
    cfg = config or TimeOptimalConfig()
    pts = np.asarray(path, dtype=float).reshape(-1, np.shape(path)[-1])[:, :2]
    if len(pts) < 2 or not np.isfinite(pts).all():
        return _failure('path needs at least two finite points', 0.0, [0.0] * 6, t0)
    ref, s_grid = _resample(pts, cfg.resample_m)
    length = float(s_grid[-1])
    heading = np.unwrap(np.arctan2(*np.diff(ref, axis=0).T[::-1]))
    if start_state is None:
        start_state = [ref[0, 0], ref[0, 1], heading[0], 0.0, 0.0, 0.0]
    x_start = np.asarray(start_state, dtype=float)
    if x_start.shape != (6,) or not np.isfinite(x_start).all():
        return _failure('start_state must be 6 finite numbers', length, [0.0] * 6, t0)
    if length < 1e-3:
        return _failure('path has no length', length, x_start, t0)

    speed = max(min(cfg.vx_max, math.hypot(cfg.vx_max, cfg.vy_max)), 1e-3)
    t_guess = 1.2 * length / speed + cfg.tau_v + 0.5
    n = int(np.clip(math.ceil(t_guess / cfg.step_s), cfg.min_intervals, cfg.max_intervals))

    r_x = ca.interpolant('r_x', 'bspline', [s_grid], ref[:, 0])
    r_y = ca.interpolant('r_y', 'bspline', [s_grid], ref[:, 1])

    opti = ca.Opti()
    T = opti.variable()
    X = opti.variable(6, n + 1)        # [px, py, yaw, vx, vy, wz]
    U = opti.variable(3, n)            # [vx_cmd, vy_cmd, wz_cmd]
    S = opti.variable(1, n + 1)        # arc length of each node's reference point
    h = T / n
    lag_v = 1.0 - ca.exp(-h / cfg.tau_v)
    lag_w = 1.0 - ca.exp(-h / cfg.tau_w)

    opti.minimize(T)
    opti.subject_to(X[:, 0] == x_start)
    for k in range(n):
        opti.subject_to(X[:, k + 1] == ca.vertcat(*lag_step(X[:, k], U[:, k], lag_v, lag_w, h)))
    opti.subject_to(opti.bounded(0.0, U[0, :], cfg.vx_max))
    opti.subject_to(opti.bounded(-cfg.vy_max, U[1, :], cfg.vy_max))
    opti.subject_to(opti.bounded(-cfg.omega_max, U[2, :], cfg.omega_max))
    if cfg.max_speed > 0.0:
        opti.subject_to(U[0, :] ** 2 + U[1, :] ** 2 <= cfg.max_speed ** 2)
    if cfg.velocity_limits == 'ellipse' and cfg.vx_max > 0.0 and cfg.vy_max > 0.0:
        opti.subject_to((U[0, :] / cfg.vx_max) ** 2 + (U[1, :] / cfg.vy_max) ** 2 <= 1.0)
    opti.subject_to(opti.bounded(0.0, S, length))
    opti.subject_to(S[1:] >= S[:-1])
    for k in range(1, n + 1):
        dx = X[0, k] - r_x(S[k])
        dy = X[1, k] - r_y(S[k])
        opti.subject_to(dx * dx + dy * dy <= cfg.corridor_m ** 2)
    end_gap = (X[0, n] - ref[-1, 0]) ** 2 + (X[1, n] - ref[-1, 1]) ** 2
    opti.subject_to(end_gap <= max(cfg.goal_tolerance_m, 1e-3) ** 2)
    opti.subject_to(opti.bounded(0.1 * length / speed, T, 100.0 * t_guess))

    # The problem is non-convex (the yaw decides which body velocities are usable), so it
    # is solved from several guesses and the fastest local optimum is kept: a path
    # follower rolled out through the model facing the path or crabbing either way at the
    # widest body-velocity angle, and the path itself at constant speed.
    crab = math.atan2(cfg.vy_max, cfg.vx_max)
    seeds = [('rollout', 0.0), ('path', 0.0)]
    if cfg.vy_max > 0.0:
        seeds += [('rollout', crab), ('rollout', -crab)]
    best = None
    for kind, crab_angle in seeds:
        result = _solve_from_guess(opti, (T, X, U, S), cfg, x_start, ref, s_grid, heading,
                                   t_guess, kind, crab_angle, verbose)
        if result is not None and (best is None or result[0] < best[0]):
            best = result
    if best is None:
        return _failure('IPOPT found no solution', length, x_start, t0)
    t_star, states, controls, status = best
    deviation = float(distance_to_polyline(states[1:, :2], ref).max())
    return TimeOptimalResult(True, t_star, states, controls, length, status,
                             time.perf_counter() - t0, deviation)


def _solve_from_guess(opti, variables, cfg, x_start, ref, s_grid, heading, t_guess,
                      kind, crab_angle, verbose):
    """
    Solve ``opti`` from one guess (``kind`` 'rollout' or 'path', body velocity ``crab_angle``).

    Return (T*, states, controls, status), or None when IPOPT does not converge.
    """
    T, X, U, S = variables
    n = U.shape[1]
    speed = 0.9 * _top_speed(cfg, crab_angle)
    t_guess = 1.1 * float(s_grid[-1]) / max(speed, 1e-3) + cfg.tau_v + 0.3
    if kind == 'rollout':
        states, controls, s_nodes = _rollout_guess(cfg, x_start, ref, s_grid, heading,
                                                   t_guess / n, n, crab_angle)
    else:
        states, controls, s_nodes = _path_guess(x_start, ref, s_grid, heading, t_guess, n)
    opti.set_initial(T, t_guess)
    opti.set_initial(S, s_nodes)
    opti.set_initial(X, states.T)
    opti.set_initial(U, controls.T)
    opti.solver('ipopt', {'print_time': False, 'expand': True},
                {'max_iter': cfg.max_iter, 'print_level': 5 if verbose else 0,
                 'sb': 'yes', 'tol': 1e-8, 'mu_strategy': 'adaptive'})
    try:
        sol = opti.solve()
    except RuntimeError:
        return None
    if not sol.stats().get('success', False):
        return None
    return (float(sol.value(T)), np.asarray(sol.value(X)).T,
            np.asarray(sol.value(U)).T.reshape(n, 3), str(sol.stats().get('return_status')))
