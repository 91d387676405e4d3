"""
Code shared by the two trackers (MPCC and tracking MPC); numpy + casadi, no ROS.

* :class:`TrackerConfig`: the fields both trackers share (horizon, lag model, limits,
  effort weights, obstacle barrier, solver settings).
* the first-order actuator lag model, spec section 2 (:func:`lag_step`);
* the local path fit p(theta), spec section 3 (:func:`fit_path`);
* obstacle selection, nearest point per angular sector (:func:`select_obstacles`);
* the obstacle barrier B(d), spec appendix A.5 (:func:`barrier`);
* :class:`StagewiseNlp`: an NLP whose variables are ordered stage by stage
  (x0, u0, x1, u1, ..., xN) and its solvers (IPOPT or Fatrop), built once, compiled
  to C and cached on disk as ``jit`` asks (:func:`build_stagewise_nlp`).
"""

import atexit
from dataclasses import dataclass
import hashlib
import math
import os
import platform
import tempfile
import time
from typing import Callable, Dict, List, Sequence, Tuple

import casadi as ca
import numpy as np

from .config_fields import param, param_specs

BACKENDS = ('fatrop', 'ipopt')
# jit: 'off' never compiles; 'on' compiles on a cache miss (27-39 s at N=50); 'auto' uses
# the compiled solvers when the cache has them, else the non-jit ones (no compile).
JIT_MODES = ('off', 'auto', 'on')
# Far sentinel for unused obstacle slots: its barrier term is exp(-alpha * 1e3) ~ 0.
SENTINEL_DISTANCE_M = 1.0e3
# Cache of compiled solver code (jit); keyed by a hash of the NLP and solver options.
CACHE_DIR = os.path.join(os.path.expanduser(os.environ.get('XDG_CACHE_HOME', '~/.cache')),
                         'a_star_mpc_planner')
# Fatrop has no dual warm start; from a shifted primal guess a small initial barrier
# parameter and bound push halve its iterations (benchmarks/bench_controllers.py).
FATROP_WARM_OPTIONS = {'mu_init': 1e-3, 'bound_push': 1e-8, 'bound_frac': 1e-8}
JIT_FLAGS = ('-O1',)          # at N=50: -O0 10 s / 9.3 ms, -O1 39 s / 6.4 ms, -O3 60 s / 6.1 ms


@dataclass
class TrackerConfig:
    """Fields shared by the MPCC and the tracking MPC (ROS names: ``mpc_`` + field)."""

    N: int = param(50, 'horizon length [steps]', min=5, max=200)
    dt: float = param(0.1, 'horizon step [s]', min=0.01, max=1.0)
    tau_v: float = param(0.15, 'translational actuator lag time constant [s]', min=1e-3,
                         max=5.0)
    tau_w: float = param(0.10, 'rotational actuator lag time constant [s]', min=1e-3,
                         max=5.0)
    vx_max: float = param(0.45, 'max forward body velocity [m/s] (no reversing)', min=0.0,
                          max=5.0)
    vy_max: float = param(0.20, 'max lateral body velocity [m/s] (holonomic crab-walk)',
                          min=0.0, max=5.0)
    omega_max: float = param(1.0, 'max yaw rate [rad/s]', min=0.0, max=10.0)
    R_vx: float = param(0.5, 'effort weight on the forward velocity command', min=0.0,
                        max=1e4)
    R_vy: float = param(2.0, 'effort weight on the lateral velocity command', min=0.0,
                        max=1e4)
    R_omega: float = param(0.5, 'effort weight on the yaw-rate command', min=0.0, max=1e4)
    R_jerk: float = param(2.0, 'weight on the change of command between steps', min=0.0,
                          max=1e4)
    W_obs_sigmoid: float = param(100.0, 'obstacle barrier weight W (per point, per step)',
                                 min=0.0, max=1e5)
    obs_alpha: float = param(40.0, 'obstacle barrier sharpness alpha [1/m]', min=0.1,
                             max=100.0)
    obs_r: float = param(0.30, 'obstacle barrier radius r, robot centre to point [m]',
                         min=0.0, max=5.0)
    max_obs_constraints: int = param(14, 'obstacle points in the barrier (one per sector)',
                                     min=0, max=64)
    max_iter: int = param(100, 'solver iteration cap', min=1, max=10000)
    tol: float = param(1e-3, 'solver KKT tolerance (control-grade)', min=1e-12, max=1.0)
    acceptable_tol: float = param(1e-2, 'early-accept KKT tolerance', min=1e-12, max=10.0)
    acceptable_iter: int = param(3, 'iterations at acceptable_tol before early accept',
                                 min=0, max=1000)
    max_cpu_time: float = param(0.3, 'IPOPT hang guard [s] (not a per-cycle budget)',
                                min=0.001, max=60.0)
    warm_start: bool = param(True, 'warm-start each solve from the previous one, shifted')
    backend: str = param('fatrop', 'NLP solver: fatrop (structure-exploiting) or ipopt',
                         choices=BACKENDS)
    jit: str = param('auto', 'compiled (C) solver: auto = if already in the on-disk cache '
                     '(fill it with python -m a_star_mpc_planner.mpc_model), else not '
                     'compiled; on = compile when missing (~40 s once); off = never',
                     choices=JIT_MODES, read_only=True)

    def validate(self) -> List[str]:
        """Cross-field problems (an empty list when the config is usable)."""
        problems = []
        for spec in param_specs(type(self)):
            reason = spec.validate(getattr(self, spec.field_name))
            if reason:
                problems.append(reason)
        if self.acceptable_tol < self.tol:
            problems.append(f'acceptable_tol ({self.acceptable_tol}) must be >= tol '
                            f'({self.tol})')
        return problems


def tracker_param_specs() -> Dict[str, tuple]:
    """
    Return ParamSpecs of both trackers: {'contouring': MPCC, 'tracking': MPC}.

    Shared fields carry ``mpc_`` and are the same objects in both groups.
    """
    from .mpc_tracker import MPCConfig
    from .mpcc_tracker import MPCCConfig
    shared = param_specs(TrackerConfig, 'mpc_')
    return {
        'contouring': param_specs(MPCCConfig, 'mpcc_', exclude=TrackerConfig) + shared,
        'tracking': param_specs(MPCConfig, 'mpc_', exclude=TrackerConfig) + shared,
    }


def structural_key(config, structural_fields: Sequence[str]) -> Tuple:
    """Return the values of the fields that shape the NLP (a change needs a rebuild)."""
    return tuple((name, getattr(config, name)) for name in structural_fields)


# Shared structural fields: change the NLP's size or the solver's fixed options.
SHARED_STRUCTURAL_FIELDS = ('N', 'dt', 'tau_v', 'tau_w', 'max_obs_constraints', 'max_iter',
                            'tol', 'acceptable_tol', 'acceptable_iter', 'max_cpu_time',
                            'backend', 'jit')


# ----------------------------------------------------------------------------- lag model
def lag_gains(dt: float, tau_v: float, tau_w: float) -> Tuple[float, float]:
    """Exact ZOH gains of the first-order lag: lag = 1 - exp(-dt / tau)."""
    return 1.0 - math.exp(-dt / tau_v), 1.0 - math.exp(-dt / tau_w)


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


def simulate_step(state: np.ndarray, command: np.ndarray, config: TrackerConfig) -> np.ndarray:
    """Apply one command to the plant model (numpy); used by tests and benchmarks."""
    lag_v, lag_w = lag_gains(config.dt, config.tau_v, config.tau_w)
    return np.array([float(v) for v in lag_step(state, command, lag_v, lag_w, config.dt)])


# ------------------------------------------------------------------------------ path fit
@dataclass
class PathFit:
    """Local path p(theta) = sum_j c_j (theta/L)^j, theta from the robot's closest point."""

    cx: np.ndarray            # (d+1,) x coefficients in normalised arc length tau
    cy: np.ndarray            # (d+1,) y coefficients
    length: float             # L: arc length of the fitted window [m]
    s_max: float              # upper bound of theta [m]
    status: str               # 'ok' or the degenerate case handled
    closest: np.ndarray       # (2,) closest point on the path
    remaining: float          # path length from the closest point to the end [m]
    fit_error_m: float        # max distance of the fit from the path samples in the window

    def point(self, theta) -> np.ndarray:
        """p(theta), shape (..., 2)."""
        tau = np.asarray(theta, dtype=float) / self.length
        return np.stack([np.polynomial.polynomial.polyval(tau, self.cx),
                         np.polynomial.polynomial.polyval(tau, self.cy)], axis=-1)

    def tangent(self, theta) -> np.ndarray:
        """Return the unit tangent t(theta), shape (..., 2)."""
        tau = np.asarray(theta, dtype=float) / self.length
        d = np.stack([np.polynomial.polynomial.polyval(tau, np.polynomial.polynomial.polyder(
            self.cx)), np.polynomial.polynomial.polyval(tau, np.polynomial.polynomial.polyder(
                self.cy))], axis=-1)
        return d / np.maximum(np.linalg.norm(d, axis=-1, keepdims=True), 1e-9)


def _line_fit(point: np.ndarray, direction: np.ndarray, degree: int, status: str,
              remaining: float) -> PathFit:
    """Fit a line through ``point`` along ``direction``, theta pinned at 0 (hold it)."""
    length = 1.0
    cx = np.zeros(degree + 1)
    cy = np.zeros(degree + 1)
    cx[0], cy[0] = point
    if degree >= 1:
        cx[1], cy[1] = direction * length
    return PathFit(cx, cy, length, 0.0, status, point.copy(), remaining, 0.0)


def _shorten_at_corner(pts, cum, s0, length, corner_window_m, turn_rad=math.pi / 4):
    """Cut the fit window ``corner_window_m`` past the first sharp turn (> ``turn_rad``)."""
    s = np.linspace(s0, s0 + length, 60)
    xy = np.column_stack([np.interp(s, cum, pts[:, 0]), np.interp(s, cum, pts[:, 1])])
    d = np.diff(xy, axis=0)
    heading = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
    turned = np.nonzero(np.abs(heading - heading[0]) > turn_rad)[0]
    if len(turned) == 0:
        return length
    return float(min(length, s[turned[0]] - s0 + corner_window_m))


def fit_path(position: Sequence[float], yaw: float, path, degree: int, window_m: float,
             reach_m: float, near_weight_m: float = 0.0, samples: int = 40,
             corner_window_m: float = 0.0) -> PathFit:
    """
    Fit the path ahead of the robot by normalised arc length (weighted Vandermonde LSQ).

    ``path``: (K, 2) or (K, 3) points (a third column, yaw, is ignored), assumed finite.
    The fit starts at the path's closest point to ``position`` and spans at most
    ``window_m`` of path; theta is bounded by ``s_max = min(remaining, reach_m)``.
    ``near_weight_m`` > 0 weights samples by exp(-s / near_weight_m) so the fit is exact
    near the robot; ``corner_window_m`` > 0 ends the window that far past the first
    turn sharper than 45 degrees (one cubic cannot hold a sharp corner over a long
    window). Degenerate cases (one point, all duplicates, path
    behind the robot) give a straight fit with s_max = 0: the robot holds the point.
    """
    pos = np.asarray(position, dtype=float)[:2]
    pts = np.asarray(path, dtype=float).reshape(len(path), -1)[:, :2]
    heading = np.array([math.cos(yaw), math.sin(yaw)])
    seg = np.diff(pts, axis=0)
    keep = np.concatenate([[True], np.linalg.norm(seg, axis=1) > 1e-6])
    pts = pts[keep]                                  # drop duplicate points
    if len(pts) == 1:
        to_goal = pts[0] - pos
        dist = float(np.linalg.norm(to_goal))
        if dist < 1e-3:
            return _line_fit(pts[0], heading, degree, 'at_goal', 0.0)
        pts = np.vstack([pos, pts[0]])               # one point: a line robot -> goal
        single = True
    else:
        single = False
    seg = np.diff(pts, axis=0)
    seg_len = np.linalg.norm(seg, axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg_len)])
    # closest point on each segment
    t = np.clip(np.einsum('ij,ij->i', pos - pts[:-1], seg) / seg_len ** 2, 0.0, 1.0)
    proj = pts[:-1] + t[:, None] * seg
    i = int(np.argmin(np.linalg.norm(proj - pos, axis=1)))
    s0 = cum[i] + t[i] * seg_len[i]
    remaining = float(cum[-1] - s0)
    closest = proj[i]
    if remaining < 1e-3:
        status = 'path_behind_robot' if not single else 'at_goal'
        return _line_fit(pts[-1], seg[-1] / seg_len[-1], degree, status, 0.0)
    length = float(min(remaining, window_m))
    if corner_window_m > 0.0:
        length = _shorten_at_corner(pts, cum, s0, length, corner_window_m)
    s = np.linspace(0.0, length, samples)
    xs = np.interp(s0 + s, cum, pts[:, 0])
    ys = np.interp(s0 + s, cum, pts[:, 1])
    tau = s / length
    vander = np.vander(tau, degree + 1, increasing=True)
    weights = np.exp(-s / near_weight_m) if near_weight_m > 0 else np.ones_like(s)
    weights[0] = 10.0 * weights.max()                # pin the start at the closest point
    sw = np.sqrt(weights)[:, None]
    coef = np.linalg.lstsq(vander * sw, np.column_stack([xs, ys]) * sw, rcond=None)[0]
    fitted = vander @ coef
    fit_error = float(np.max(np.hypot(fitted[:, 0] - xs, fitted[:, 1] - ys)))
    if single:
        status = 'single_point_goal'
    elif len(keep) < degree + 1 or keep.sum() < len(keep):
        status = 'short_or_duplicate_path_resampled'
    else:
        status = 'ok'
    return PathFit(coef[:, 0].copy(), coef[:, 1].copy(), length,
                   float(min(length, reach_m)), status, closest, remaining, fit_error)


def poly_expr(coef, theta, length):
    """p(theta) and dp/dtheta for symbolic coefficients (casadi), tau = theta / L."""
    tau = theta / length
    value = coef[0]
    deriv = 0
    power = 1
    for j in range(1, coef.shape[0]):
        deriv = deriv + j * coef[j] * power / length
        power = power * tau
        value = value + coef[j] * power
    return value, deriv


# ------------------------------------------------------------------------------ obstacles
def select_obstacles(position: Sequence[float], points, slots: int) -> Tuple[np.ndarray, int]:
    """
    Pick at most ``slots`` points covering every direction around the robot.

    The circle is cut into ``slots`` angular sectors and the nearest point in each
    sector is taken; leftover slots go to the nearest remaining points. Returns a
    (slots, 2) array (unused slots hold far sentinels) and the number of real points.
    Non-finite rows are ignored.
    """
    pos = np.asarray(position, dtype=float)[:2]
    out = np.tile(pos + SENTINEL_DISTANCE_M, (slots, 1))
    if points is None or slots == 0:
        return out, 0
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    pts = pts[np.isfinite(pts).all(axis=1)]
    if len(pts) == 0:
        return out, 0
    rel = pts - pos
    dist = np.hypot(rel[:, 0], rel[:, 1])
    sector = ((np.arctan2(rel[:, 1], rel[:, 0]) + math.pi) / (2 * math.pi) * slots).astype(int)
    sector = np.minimum(sector, slots - 1)
    order = np.lexsort((dist, sector))               # by sector, then distance
    first = np.ones(len(order), dtype=bool)
    first[1:] = sector[order][1:] != sector[order][:-1]
    chosen = list(order[first])
    if len(chosen) < slots:
        rest = order[~first]
        rest = rest[np.argsort(dist[rest])][:slots - len(chosen)]
        chosen.extend(rest)
    chosen = np.array(chosen[:slots], dtype=int)
    out[:len(chosen)] = pts[chosen]
    return out, len(chosen)


def barrier(d, weight, alpha, radius):
    """B(d) = W/2 (1 - tanh(alpha/2 (d - r))) + 2 W max(0, r - d)^2 (spec A.5)."""
    return (0.5 * weight * (1.0 - ca.tanh(0.5 * alpha * (d - radius)))
            + 2.0 * weight * ca.fmax(0.0, radius - d) ** 2)


def obstacle_cost(px, py, obstacles, weight, alpha, radius):
    """Sum of the barrier over the (M, 2) symbolic obstacle points at position (px, py)."""
    total = 0
    for i in range(obstacles.shape[0]):
        d = ca.sqrt((px - obstacles[i, 0]) ** 2 + (py - obstacles[i, 1]) ** 2 + 1e-9)
        total = total + barrier(d, weight, alpha, radius)
    return total


def stop_short_distance(fit: PathFit, obstacles: np.ndarray, n_used: int,
                        clearance: float) -> float:
    """
    Arc length along the fit where it first comes within ``clearance`` of an obstacle.

    Used by the cold guess so the initial plan stops short of obstacles on the path.
    Returns ``fit.s_max`` when the path is clear.
    """
    if n_used == 0 or fit.s_max <= 0.0:
        return fit.s_max
    s = np.linspace(0.0, fit.s_max, 60)
    p = fit.point(s)
    d = np.min(np.linalg.norm(p[:, None, :] - obstacles[None, :n_used, :], axis=2), axis=1)
    hit = np.nonzero(d < clearance)[0]
    if len(hit) == 0:
        return fit.s_max
    return float(max(0.0, s[hit[0]] - 0.5 * clearance))


# --------------------------------------------------------------------------- NLP + solver
class ParamLayout:
    """Named blocks of the NLP parameter vector p, so packing cannot drift from building."""

    def __init__(self):
        self._blocks: List[Tuple[str, Tuple[int, int]]] = []
        self.size = 0

    def add(self, name: str, rows: int, cols: int = 1):
        """Reserve a block of rows x cols entries."""
        self._blocks.append((name, (rows, cols)))
        self.size += rows * cols

    def build(self, sym=ca.SX):
        """Return the parameter symbol (``sym``: SX or MX) and a dict of named views."""
        p = sym.sym('p', self.size)
        views, offset = {}, 0
        for name, (rows, cols) in self._blocks:
            n = rows * cols
            block = p[offset:offset + n]
            views[name] = ca.reshape(block, cols, rows).T if cols > 1 else block
            offset += n
        return p, views

    def pack(self, values: Dict[str, object]) -> np.ndarray:
        """Return a numeric p from named values (matrices are packed row-major)."""
        out = np.zeros(self.size)
        offset = 0
        for name, (rows, cols) in self._blocks:
            n = rows * cols
            out[offset:offset + n] = np.asarray(values[name], dtype=float).reshape(-1)
            offset += n
        return out


@dataclass
class NlpSolution:
    """Raw result of one NLP solve."""

    w: np.ndarray
    lam_g: np.ndarray
    lam_x: np.ndarray
    cost: float
    success: bool
    status: str
    iterations: int


class SolverNotCached(LookupError):
    """A compiled solver was asked for from the cache only, and the cache lacks it."""


class StagewiseNlp:
    """
    An OCP posed as an NLP with stage-wise variables w = [x0, u0, x1, u1, ..., xN].

    g = [x0 - x0_param, x1 - f(x0,u0), ..., xN - f(x_{N-1},u_{N-1})] (all equalities),
    which is the structure Fatrop detects automatically. IPOPT gets the same NLP.
    Two solver instances: 'cold' and 'warm' (warm-start options).

    ``compiled``: False builds the solvers for casadi's VM (the graph should be the
    expanded SX one). 'on' loads compiled solvers from :data:`CACHE_DIR`, compiling
    the missing ones (the graph should be MX, see :func:`build_stagewise_nlp`);
    'cached' loads them only, raising :class:`SolverNotCached` before building
    anything when one is missing or unreadable.
    """

    def __init__(self, nx: int, nu: int, N: int, states, controls, p, cost, gaps,
                 config: TrackerConfig, name: str, compiled=False):
        self.nx, self.nu, self.N = nx, nu, N
        w = []
        for k in range(N):
            w += [states[k], controls[k]]
        w.append(states[N])
        self.nw = nx * (N + 1) + nu * N
        nlp = {'x': ca.vertcat(*w), 'p': p, 'f': cost, 'g': ca.vertcat(*gaps)}
        self.ng = nlp['g'].shape[0]
        self.backend = config.backend
        self.max_iter = config.max_iter
        # SX graph: expanded, evaluated by casadi's VM. MX graph (jit): N calls of one
        # per-stage function, so the generated C is small and compiles 3-4x faster.
        specs = self._solver_specs(config, name, expand=not compiled)
        self.variant = 'jit' if compiled else 'sx'
        self.origin = {}                             # mode -> 'vm', 'cache' or 'compiled'
        if not compiled:
            self._solvers = {mode: ca.nlpsol(solver_name, self.backend, nlp, opts)
                             for mode, (solver_name, opts) in specs.items()}
            self.origin = {mode: 'vm' for mode in specs}
            return
        paths = cache_paths(nlp, self.backend, specs)
        missing = [path for path in paths.values() if not os.path.exists(path)]
        if compiled == 'cached' and missing:          # check all before loading any
            raise SolverNotCached(', '.join(missing))
        loaded = {mode: _load_cached(path) for mode, path in paths.items()}
        if compiled == 'cached' and any(s is None for s in loaded.values()):
            raise SolverNotCached('unreadable: ' + ', '.join(
                path for mode, path in paths.items() if loaded[mode] is None))
        self._solvers = {}
        for mode, (solver_name, opts) in specs.items():
            if loaded[mode] is not None:
                self._solvers[mode], self.origin[mode] = loaded[mode], 'cache'
            else:
                self._solvers[mode] = _compile_to_cache(solver_name, self.backend, nlp,
                                                        opts, paths[mode])
                self.origin[mode] = 'compiled'

    def _solver_specs(self, config: TrackerConfig, name: str, expand: bool) -> dict:
        """{'cold': (solver name, options), 'warm': (...)} for ``config.backend``."""
        if config.backend == 'fatrop':
            opts = {'structure_detection': 'auto', 'equality': [True] * self.ng,
                    'expand': expand, 'print_time': False, 'debug': False,
                    'fatrop': {'print_level': 0, 'max_iter': config.max_iter,
                               'tol': config.tol, 'tol_acceptable': config.acceptable_tol,
                               'acceptable_iter': config.acceptable_iter}}
            warm = dict(opts, fatrop=dict(opts['fatrop'], **FATROP_WARM_OPTIONS))
            return {'cold': (name, opts), 'warm': (name + '_warm', warm)}
        base = {'print_level': 0, 'sb': 'yes', 'max_iter': config.max_iter,
                'tol': config.tol, 'acceptable_tol': config.acceptable_tol,
                'acceptable_iter': config.acceptable_iter,
                'max_cpu_time': config.max_cpu_time, 'max_wall_time': config.max_cpu_time}
        # primal-dual warm start: multipliers passed back in, barrier restarted small
        warm = dict(base, warm_start_init_point='yes', mu_init=1e-3,
                    mu_strategy='adaptive', warm_start_bound_push=1e-6,
                    warm_start_mult_bound_push=1e-6, warm_start_slack_bound_push=1e-6)
        return {mode: (f'{name}_{mode}', {'expand': expand, 'print_time': False,
                                          'ipopt': ipopt})
                for mode, ipopt in (('cold', base), ('warm', warm))}

    def unpack(self, w: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
        """(N+1, nx) states and (N, nu) controls of a stage-wise vector."""
        step = self.nx + self.nu
        body = w[:self.N * step].reshape(self.N, step)
        x = np.vstack([body[:, :self.nx], w[self.N * step:][None, :]])
        return x, body[:, self.nx:]

    def pack(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Stage-wise vector of (N+1, nx) states and (N, nu) controls."""
        body = np.hstack([x[:self.N], u]).reshape(-1)
        return np.concatenate([body, x[self.N]])

    def solve(self, w0, p, lbw, ubw, lam_g0=None, lam_x0=None) -> NlpSolution:
        """Solve from ``w0``; multipliers given means a primal-dual warm start."""
        warm = lam_g0 is not None
        solver = self._solvers['warm' if warm else 'cold']
        args = {'x0': w0, 'p': p, 'lbx': lbw, 'ubx': ubw, 'lbg': 0.0, 'ubg': 0.0}
        if warm and self.backend == 'ipopt':
            args['lam_g0'] = lam_g0
            args['lam_x0'] = lam_x0
        try:
            sol = solver(**args)
        except RuntimeError as exc:                  # casadi raises on evaluation errors
            return NlpSolution(np.asarray(w0, float), np.zeros(self.ng), np.zeros(self.nw),
                               math.inf, False, f'solver_error: {exc}'.splitlines()[0], 0)
        stats = solver.stats()
        if self.backend == 'ipopt':
            status = str(stats.get('return_status', '?'))
            ok = status in ('Solve_Succeeded', 'Solved_To_Acceptable_Level')
        else:
            # Fatrop returns 1 both for early accept (acceptable_iter) and for max_iter.
            code, iters = stats.get('return_status'), int(stats.get('iter_count', 0))
            gap = float(np.max(np.abs(np.asarray(sol['g'])))) if self.ng else 0.0
            ok = code == 0 or (code == 1 and iters <= self.max_iter and gap < 1e-4)
            status = {0: 'fatrop: solved', 1: 'fatrop: acceptable' if ok else
                      'fatrop: max_iter'}.get(code, f'fatrop: return {code}')
        w = np.asarray(sol['x'], dtype=float).ravel()
        cost = float(sol['f'])
        if not (np.all(np.isfinite(w)) and math.isfinite(cost)):
            ok, status = False, f'non_finite_solution ({status})'
        return NlpSolution(w, np.asarray(sol['lam_g'], float).ravel(),
                           np.asarray(sol['lam_x'], float).ravel(), cost, ok, status,
                           int(stats.get('iter_count', 0)))


def cache_paths(nlp: dict, plugin: str, specs: dict) -> Dict[str, str]:
    """
    Cache file of each compiled solver in ``specs`` ({mode: (name, options)}).

    The key hashes the serialised NLP graph, the solver and its options, the jit
    compiler flags, the casadi version and the CPU architecture; computing it
    compiles nothing.
    """
    graph = ca.Function('nlp', [nlp['x'], nlp['p']], [nlp['f'], nlp['g']])
    fingerprint = hashlib.sha1(graph.serialize().encode()).hexdigest()
    paths = {}
    for mode, (name, opts) in specs.items():
        key = hashlib.sha1(repr((ca.__version__, platform.machine(), plugin,
                                 sorted(opts.items()), JIT_FLAGS,
                                 fingerprint)).encode()).hexdigest()[:20]
        paths[mode] = os.path.join(CACHE_DIR, f'{name}_{key}.casadi')
    return paths


def _load_cached(path: str):
    """Return the solver saved at ``path``, or None when it is missing or unreadable."""
    if not os.path.exists(path):
        return None
    try:
        return ca.Function.load(path)
    except Exception:                                # unreadable entry: treated as missing
        return None


def _compile_to_cache(name: str, plugin: str, nlp: dict, opts: dict, path: str):
    """
    Build ``nlpsol`` compiled to C and save it, binary embedded, to ``path``.

    casadi writes the generated C to the working directory (and leaves it there), so
    the compile runs in a private temporary directory; the compiler's objects, and
    the binary extracted when a cached solver is loaded, go to the system temp dir.
    """
    opts = dict(opts, jit=True, compiler='shell', jit_serialize='embed',
                jit_options={'flags': list(JIT_FLAGS), 'verbose': False,
                             'directory': tempfile.gettempdir() + os.sep})
    cwd = os.getcwd()
    with tempfile.TemporaryDirectory(prefix='a_star_mpc_jit_') as work:
        os.chdir(work)
        try:
            solver = ca.nlpsol(name, plugin, nlp, opts)
        finally:
            os.chdir(cwd)
    os.makedirs(os.path.dirname(path), exist_ok=True)
    tmp = f'{path}.{os.getpid()}.tmp'
    try:
        solver.save(tmp)
        os.replace(tmp, path)                        # atomic: concurrent builders are safe
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
    return solver


def build_stagewise_nlp(config: TrackerConfig, nx: int, nu: int, layout: 'ParamLayout',
                        horizon: Callable, name: str) -> StagewiseNlp:
    """
    Build a tracker's NLP and its solvers in the variant ``config.jit`` asks for.

    ``horizon(sym, p, views)`` returns ``(X, U, cost, gaps)`` of the whole horizon with
    ``sym`` (ca.SX or ca.MX) variables and the parameter ``p`` (its named ``views``);
    the per-stage casadi Functions inside it are built once, with SX.

    * 'off': the expanded SX graph, evaluated by casadi's VM;
    * 'on': an MX graph of N per-stage calls (small C code), compiled to C, from the
      on-disk cache or compiled now (27-39 s at N=50);
    * 'auto': the compiled solvers when the cache has them, else the SX graph at once
      (the cache key is computed from the MX graph; nothing is compiled).

    The result's ``variant`` says which one was built ('jit' or 'sx').
    """
    if config.jit in ('on', 'auto'):
        p_mx, views_mx = layout.build(ca.MX)
        X, U, cost, gaps = horizon(ca.MX, p_mx, views_mx)
        try:
            return StagewiseNlp(nx, nu, config.N, X, U, p_mx, cost, gaps, config, name,
                                compiled='on' if config.jit == 'on' else 'cached')
        except SolverNotCached:
            pass
    p, views = layout.build(ca.SX)
    X, U, cost, gaps = horizon(ca.SX, p, views)
    return StagewiseNlp(nx, nu, config.N, X, U, p, cost, gaps, config, name)


def shift_stagewise(values: np.ndarray, block_sizes: Sequence[int]) -> np.ndarray:
    """Shift a vector made of repeating stage blocks by one stage (last block repeated)."""
    out = np.array(values, dtype=float, copy=True)
    step = sum(block_sizes)
    n_full = (len(values) - block_sizes[0]) // step
    body = out[:n_full * step].reshape(n_full, step)
    tail = out[n_full * step:]
    if n_full >= 2:
        body[:-1] = body[1:].copy()
        body[-1, :len(tail)] = tail
    return out


# ------------------------------------------------------------------------ tracker skeleton
@dataclass
class SolveInputs:
    """Validated per-solve data handed to a tracker's formulation."""

    state: np.ndarray         # (6,) [px, py, yaw, vx, vy, wz]
    fit: PathFit
    obstacles: np.ndarray     # (M, 2) incl. sentinels
    n_obstacles: int          # real points among them
    goal_yaw: float
    goal_yaw_weight: float


_BUILD_CACHE: Dict[Tuple, tuple] = {}
# A loaded jit solver deletes its extracted binary (system temp dir) when destroyed;
# at interpreter exit only an explicit release destroys it.
atexit.register(_BUILD_CACHE.clear)


class TrackerBase:
    """
    Solve flow shared by both trackers: input checks, path fit, obstacles, warm start.

    A subclass provides the formulation: ``_build(config)`` returning
    ``(StagewiseNlp, ParamLayout)`` (see :func:`build_stagewise_nlp`), the hooks
    ``_param_values``, ``_bounds``, ``_cold_guess``, ``_rebase`` and ``_result``, and
    ``RESULT_CLS`` / ``RESULT_NX`` for the failure result built here.
    """

    CONFIG_CLS = TrackerConfig
    RESULT_CLS = None         # the result dataclass (MPCCResult / MPCResult)
    STRUCTURAL_FIELDS: Tuple[str, ...] = SHARED_STRUCTURAL_FIELDS
    NX = 6                    # stage state size (incl. previous control)
    NU = 3
    RESULT_NX = 6             # columns of the result's x_pred

    def __init__(self, config=None):
        self.config = config if config is not None else self.CONFIG_CLS()
        problems = self.config.validate()
        if problems:
            raise ValueError('invalid tracker config: ' + '; '.join(problems))
        self._limits = {'vx_max': self.config.vx_max, 'vy_max': self.config.vy_max,
                        'omega_max': self.config.omega_max}
        self._warm = None
        self._build_solver()

    # -- public API --------------------------------------------------------------------
    def update_velocity_limits(self, vx_max=None, vy_max=None, omega_max=None) -> None:
        """
        Change the velocity limits for the next solve (no rebuild); None keeps one.

        Negative or non-finite values are ignored.
        """
        for name, value in (('vx_max', vx_max), ('vy_max', vy_max),
                            ('omega_max', omega_max)):
            if value is not None and math.isfinite(value) and value >= 0.0:
                self._limits[name] = float(value)

    @property
    def velocity_limits(self) -> Dict[str, float]:
        """Return the limits in force (config values unless changed at run time)."""
        return dict(self._limits)

    def reset(self) -> None:
        """Drop the warm start: the next solve starts from the cold guess."""
        self._warm = None

    def update_config(self, config) -> bool:
        """
        Adopt ``config``; returns True if the NLP had to be rebuilt.

        Weights and limits are NLP parameters or per-solve bounds and take effect at the
        next solve; structural fields (see ``STRUCTURAL_FIELDS``) rebuild the NLP.
        """
        problems = config.validate()
        if problems:
            raise ValueError('invalid tracker config: ' + '; '.join(problems))
        old = self.config
        self.config = config
        for name in self._limits:
            if getattr(old, name) != getattr(config, name):
                self._limits[name] = getattr(config, name)
        if structural_key(old, self.STRUCTURAL_FIELDS) == structural_key(
                config, self.STRUCTURAL_FIELDS):
            return False
        self._warm = None
        self._build_solver()
        return True

    def solve(self, state, path, obstacle_points_2d=None, goal_yaw=None,
              goal_yaw_weight=0.0, budget_s=None):
        """
        One receding-horizon solve; never raises (see the result's ``status``).

        ``budget_s`` (wall time [s], None = unbounded): a failed warm solve is retried
        cold only while the time spent so far leaves room for a second solve.
        """
        start = time.perf_counter()
        try:
            inputs, problem = self._check_inputs(state, path, obstacle_points_2d, goal_yaw,
                                                 goal_yaw_weight)
            if problem:
                return self._failure(state, problem, start)
            return self._solve(inputs, start, budget_s)
        except Exception as exc:                     # last-resort guard: never raise
            return self._failure(state, f'internal_error: {type(exc).__name__}: {exc}',
                                 start)

    # -- shared flow -------------------------------------------------------------------
    def _build_solver(self) -> None:
        key = (type(self).__name__, structural_key(self.config, self.STRUCTURAL_FIELDS))
        if key not in _BUILD_CACHE:
            started = time.perf_counter()
            nlp, layout = self._build(self.config)
            _BUILD_CACHE[key] = (nlp, layout, time.perf_counter() - started)
        self._nlp, self._layout, self.build_time_s = _BUILD_CACHE[key]

    @property
    def solver_variant(self) -> str:
        """Return 'jit' (compiled C solvers) or 'sx' (casadi's VM on the expanded graph)."""
        return self._nlp.variant

    @property
    def solver_summary(self) -> str:
        """One line for logs, e.g. 'fatrop jit (cache)' or 'fatrop sx (jit auto: not cached)'."""
        nlp = self._nlp
        if nlp.variant == 'jit':
            how = '/'.join(sorted(set(nlp.origin.values())))
        else:
            how = 'jit auto: not cached' if self.config.jit == 'auto' else 'jit off'
        return f'{nlp.backend} {nlp.variant} ({how})'

    def _reach_m(self) -> float:
        """Farthest theta reachable in one horizon (bounds s_max)."""
        return self._limits['vx_max'] * self.config.N * self.config.dt

    def _fit_settings(self) -> Tuple[int, float, float, float]:
        """(poly degree, fit window, near-end weighting length, corner window) [m]."""
        return 3, 2.0 * self._reach_m() + 0.5, 0.0, 0.0

    def _check_inputs(self, state, path, obstacles, goal_yaw, goal_yaw_weight):
        try:
            x = np.asarray(state, dtype=float).reshape(6)
        except (TypeError, ValueError):
            return None, 'bad_state: expected 6 values [px, py, yaw, vx, vy, wz]'
        if not np.all(np.isfinite(x)):
            return None, 'non_finite_input: state'
        try:
            pts = np.asarray(path if path is not None else [], dtype=float)
        except (TypeError, ValueError):
            return None, 'bad_path: not a sequence of (x, y[, yaw]) points'
        if pts.size == 0:
            return None, 'empty_path'
        if pts.ndim != 2 or pts.shape[1] not in (2, 3):
            return None, 'bad_path: expected (K, 2) or (K, 3) points'
        if not np.all(np.isfinite(pts[:, :2])):
            return None, 'non_finite_input: path'
        try:
            weight = 0.0 if goal_yaw is None else float(goal_yaw_weight)
            yaw_goal = 0.0 if goal_yaw is None else float(goal_yaw)
        except (TypeError, ValueError):
            return None, 'bad_goal_yaw: goal_yaw and goal_yaw_weight must be numbers'
        if not (math.isfinite(weight) and math.isfinite(yaw_goal)):
            return None, 'non_finite_input: goal_yaw / goal_yaw_weight'
        if weight < 0.0:
            return None, 'bad_goal_yaw: goal_yaw_weight must be >= 0'
        if obstacles is not None:
            try:
                obstacles = np.asarray(obstacles, dtype=float)
            except (TypeError, ValueError):
                return None, 'bad_obstacles: expected (M, 2) points'
            if obstacles.size and (obstacles.ndim != 2 or obstacles.shape[1] < 2):
                return None, 'bad_obstacles: expected (M, 2) points'
            obstacles = obstacles[:, :2] if obstacles.size else None
        degree, window, near, corner = self._fit_settings()
        fit = fit_path(x[:2], x[2], pts, degree, window, self._reach_m(), near,
                       corner_window_m=corner)
        obs, n_used = select_obstacles(x[:2], obstacles, self.config.max_obs_constraints)
        return SolveInputs(x, fit, obs, n_used, yaw_goal, weight), None

    def _solve(self, inputs: SolveInputs, start: float, budget_s=None):
        p = self._layout.pack(self._param_values(inputs))
        lbw, ubw = self._bounds(inputs)
        nlp = self._nlp
        lam_g = lam_x = None
        if self.config.warm_start and self._warm is not None:
            w_prev, lam_g_prev, lam_x_prev = self._warm
            x, u = nlp.unpack(shift_stagewise(w_prev, (nlp.nx, nlp.nu)))
            x, u = self._rebase(x, u, inputs)
            lam_g = shift_stagewise(lam_g_prev, (nlp.nx,))
            lam_x = shift_stagewise(lam_x_prev, (nlp.nx, nlp.nu))
        else:
            x, u = self._cold_guess(inputs)
        x[0] = self._initial_state(inputs)
        w0 = np.clip(nlp.pack(x, u), lbw, ubw)
        sol = nlp.solve(w0, p, lbw, ubw, lam_g, lam_x)
        spent = time.perf_counter() - start
        if not sol.success and lam_g is not None and budget_s is not None \
                and budget_s - spent < spent:         # no room for a second solve
            sol.status += ' (no cold retry: solve budget spent)'
        elif not sol.success and lam_g is not None:   # retry once from the cold guess
            x, u = self._cold_guess(inputs)
            x[0] = self._initial_state(inputs)
            sol = nlp.solve(np.clip(nlp.pack(x, u), lbw, ubw), p, lbw, ubw)
        if not sol.success:
            self._warm = None
            return self._failure(inputs.state, f'solver_failed: {sol.status}', start,
                                 sol.iterations, inputs)
        self._warm = (sol.w, sol.lam_g, sol.lam_x)
        x, u = nlp.unpack(sol.w)
        return self._result(inputs, x, u, sol, (time.perf_counter() - start) * 1e3)

    # -- formulation hooks -------------------------------------------------------------
    def _build(self, config):
        raise NotImplementedError

    def _initial_state(self, inputs: SolveInputs) -> np.ndarray:
        raise NotImplementedError

    def _param_values(self, inputs: SolveInputs) -> dict:
        raise NotImplementedError

    def _bounds(self, inputs: SolveInputs):
        raise NotImplementedError

    def _cold_guess(self, inputs: SolveInputs):
        raise NotImplementedError

    def _rebase(self, x, u, inputs: SolveInputs):
        return x, u

    def _result(self, inputs, x, u, sol, solve_ms):
        raise NotImplementedError

    def _failure(self, state, status, start, iterations=0, inputs=None):
        """Return a failed result: the state held at rest, zero controls, and why."""
        n = self.config.N
        ms = (time.perf_counter() - start) * 1e3
        obstacles = (inputs.obstacles[:inputs.n_obstacles].copy() if inputs is not None
                     else np.zeros((0, 2)))
        ref = (inputs.fit.point(0.0) if inputs is not None
               else held_state(state, 1, 6)[0, :2])
        return self.RESULT_CLS(False, held_state(state, n + 1, self.RESULT_NX),
                               np.zeros((n, self.NU)), math.inf, ms, iterations, status,
                               obstacles_used=obstacles, ref_point=ref,
                               path_status=inputs.fit.status if inputs is not None else '')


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


def cold_guess_states(inputs: SolveInputs, thetas: np.ndarray, dt: float,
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
    yaw = inputs.state[2] + np.angle(np.exp(1j * (yaw - inputs.state[2])))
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


@dataclass
class ClosedLoopRun:
    """Outcome of :func:`closed_loop`."""

    states: np.ndarray        # (T+1, 6) robot states, plant-simulated
    results: list             # one tracker result per step
    reached: bool             # ended within goal_tol of the path end
    time_to_goal_s: float     # steps x dt until reached (inf if never)
    min_obstacle_distance_m: float


def closed_loop(tracker, state, path, obstacles=None, steps=150, goal_tol=0.05,
                goal_yaw=None, goal_yaw_weight=0.0) -> ClosedLoopRun:
    """
    Drive the plant model with ``tracker`` (cmd = u_opt[0]); stop at the path end.

    The plant is the tracker's own lag model, so this checks the controller, not the
    model mismatch. Used by the tests and benchmarks.
    """
    cfg = tracker.config
    goal = np.asarray(path, dtype=float)[-1, :2]
    x = np.asarray(state, dtype=float).copy()
    states, results = [x.copy()], []
    reached, t_goal = False, math.inf
    for k in range(steps):
        res = tracker.solve(x, path, obstacles, goal_yaw, goal_yaw_weight)
        results.append(res)
        x = simulate_step(x, res.u_opt[0, :3], cfg)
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


def precompile(params_file: str = '', node_name: str = 'mpc_node') -> List[str]:
    """
    Fill the on-disk cache with the compiled solvers a node would use.

    Builds both trackers, each with its 'cold' and 'warm' solvers, with the config a
    node reads from ``params_file`` (its section, over the dataclass defaults) and
    ``jit`` forced 'on', so that a node with ``mpc_jit: auto`` (the default) then loads
    them in well under a second. Run once per robot configuration: at set-up
    (scripts/env.sh build_ws) or deploy time. A no-op (a second or two) when cached;
    trackers whose ``mpc_jit`` is 'off' are skipped. Returns one summary per tracker.
    """
    from dataclasses import replace
    from .config_fields import apply_params, load_node_params
    from .mpc_tracker import MPCConfig, MPCTracker
    from .mpcc_tracker import MPCCConfig, MPCCTracker
    values = load_node_params(params_file, node_name) if params_file else {}
    specs = tracker_param_specs()
    lines = []
    for key, cls, tracker_cls in (('contouring', MPCCConfig, MPCCTracker),
                                  ('tracking', MPCConfig, MPCTracker)):
        config = apply_params(cls(), specs[key], values)
        if config.jit == 'off':
            lines.append(f'{key}: mpc_jit off, nothing to compile')
            continue
        started = time.perf_counter()
        tracker = tracker_cls(replace(config, jit='on'))
        lines.append(f'{key} N={config.N} {tracker.solver_summary} in '
                     f'{time.perf_counter() - started:.1f} s')
    return lines


if __name__ == '__main__':
    import argparse
    parser = argparse.ArgumentParser(description='Compile the tracker solvers into the '
                                     'on-disk jit cache (a no-op when cached).')
    parser.add_argument('--params-file', default='', help='ROS params file (optional)')
    parser.add_argument('--node-name', default='mpc_node')
    args = parser.parse_args()
    print(f'jit solvers: {"; ".join(precompile(args.params_file, args.node_name))} '
          f'(cache {CACHE_DIR})')
