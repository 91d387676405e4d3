"""
The casadi backend: an :class:`~.ocp.OcpDefinition` posed as one NLP, solved by Fatrop or IPOPT.

The NLP's variables are ordered stage by stage (x0, u0, x1, u1, ..., xN), the structure
Fatrop detects; its solvers are built once, and compiled to C and cached on disk as
``jit`` asks (:func:`build_stagewise_nlp`).
"""

import hashlib
import math
import os
import platform
import tempfile
from typing import Dict, Optional, Sequence

import casadi as ca
import numpy as np

from .interface import SolverBase
from ..ocp import OcpDefinition, OcpInstance, OcpSolution

# Cache of compiled solver code (jit); keyed by a hash of the NLP and solver options.
CACHE_DIR = os.path.join(os.path.expanduser(os.environ.get('XDG_CACHE_HOME', '~/.cache')),
                         'a_star_mpc_planner')
# Fatrop has no dual warm start; from a shifted primal guess a small initial barrier
# parameter and bound push halve its iterations (benchmarks/bench_controllers.py).
FATROP_WARM_OPTIONS = {'mu_init': 1e-3, 'bound_push': 1e-8, 'bound_frac': 1e-8}
JIT_FLAGS = ('-O1',)          # at N=50: -O0 10 s / 9.3 ms, -O1 39 s / 6.4 ms, -O3 60 s / 6.1 ms


class SolverNotCached(LookupError):
    """A compiled solver was asked for from the cache only, and the cache lacks it."""


def horizon_nlp(ocp: OcpDefinition, sym) -> dict:
    """
    Pose the whole horizon as an nlpsol problem, with ``sym`` (ca.SX or ca.MX) variables.

    w = [x0, u0, ..., xN]; p = [x0 (the initial state), p_0, ..., p_N];
    g = [x0 - x0_param, x1 - f(x0, u0), h(x0, u0, p_0), x2 - f(x1, u1), h(x1, u1, p_1), ...]:
    the gaps are equalities; the optional stage inequalities h of stage k follow its gap
    (the order Fatrop's structure detection accepts; flagged in 'equality'). With MX the graph
    is N calls of the stage Functions (small generated C code). Also returns the bounds
    'lbg', 'ubg' and the 'equality' flags of g.
    """
    N, nx, nu = ocp.N, ocp.nx, ocp.nu
    X = [sym.sym(f'x{k}', nx) for k in range(N + 1)]
    U = [sym.sym(f'u{k}', nu) for k in range(N)]
    x0, P = sym.sym('x0', nx), sym.sym('p', ocp.n_p, N + 1)
    cost = ocp.terminal_cost(X[N], P[:, N])
    gaps = [X[0] - x0]
    lower, upper, equality = [np.zeros(nx)], [np.zeros(nx)], [True] * nx
    lbh, ubh = ocp.constraint_bounds
    w = []
    for k in range(N):
        cost += ocp.stage_cost(X[k], U[k], P[:, k])
        gaps.append(X[k + 1] - ocp.dynamics(X[k], U[k]))
        lower.append(np.zeros(nx))
        upper.append(np.zeros(nx))
        equality += [True] * nx
        if ocp.n_h:
            gaps.append(ocp.stage_constraint(X[k], U[k], P[:, k]))
            lower.append(lbh)
            upper.append(ubh)
            equality += [False] * ocp.n_h
        w += [X[k], U[k]]
    w.append(X[N])
    return {'x': ca.vertcat(*w), 'p': ca.vertcat(x0, ca.vec(P)), 'f': cost,
            'g': ca.vertcat(*gaps), 'lbg': np.concatenate(lower),
            'ubg': np.concatenate(upper), 'equality': equality}


class StagewiseNlp(SolverBase):
    """
    The solvers of one :class:`~.ocp.OcpDefinition`: 'cold' and 'warm' (warm-start options).

    IPOPT and Fatrop get the same NLP (:func:`horizon_nlp`). ``compiled``: False builds
    the solvers for casadi's VM on the expanded SX graph. 'on' loads compiled solvers
    from :data:`CACHE_DIR`, compiling the missing ones, from the MX graph; 'cached' loads
    them only, raising :class:`SolverNotCached` before building anything when one is
    missing or unreadable. ``fallback_reason``: why this stands in for acados ('' when
    it does not).

    The ladder's rungs: 'warm' (the warm options, from the shifted previous solution),
    then 'cold' (the cold options, from the caller's cold guess).
    """

    rungs = ('warm', 'cold')

    def __init__(self, ocp: OcpDefinition, config, name: str, compiled=False,
                 fallback_reason: str = ''):
        super().__init__(fallback_reason)
        self.nx, self.nu, self.N, self.n_h = ocp.nx, ocp.nu, ocp.N, ocp.n_h
        nlp = horizon_nlp(ocp, ca.MX if compiled else ca.SX)
        self._lbg, self._ubg = nlp.pop('lbg'), nlp.pop('ubg')
        self._equality = nlp.pop('equality')
        self._gaps = np.array(self._equality, dtype=bool)
        self.nw = nlp['x'].shape[0]
        self.ng = nlp['g'].shape[0]
        self.backend = config.backend
        self.max_iter = config.max_iter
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

    def _solver_specs(self, config, name: str, expand: bool) -> dict:
        """{'cold': (solver name, options), 'warm': (...)} for ``config.backend``."""
        if config.backend == 'fatrop':
            opts = {'structure_detection': 'auto', 'equality': self._equality,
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

    def _unpack(self, w: np.ndarray):
        """(N+1, nx) states and (N, nu) controls of a stage-wise vector."""
        step = self.nx + self.nu
        body = w[:self.N * step].reshape(self.N, step)
        x = np.vstack([body[:, :self.nx], w[self.N * step:][None, :]])
        return x, body[:, self.nx:]

    def _pack(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Stage-wise vector of (N+1, nx) states and (N, nu) controls."""
        body = np.hstack([x[:self.N], u]).reshape(-1)
        return np.concatenate([body, x[self.N]])

    def _solve_from_guess(self, problem: OcpInstance, warm: Optional[OcpSolution],
                          deadline: Optional[float]) -> OcpSolution:
        """
        Solve ``problem`` from its guess (clipped to the bounds): one rung, 'warm' or 'cold'.

        ``deadline`` is not used: a casadi solve cannot be stopped from outside (IPOPT's
        own max_wall_time is the guard); the ladder still reads it for the cold retry.

        ``warm``: the previous solution, whose multipliers, shifted one stage, warm-start
        IPOPT (Fatrop has no dual warm start; both then use the 'warm' options).
        """
        lbw = self._pack(problem.lbx, problem.lbu)
        ubw = self._pack(problem.ubx, problem.ubu)
        w0 = np.clip(self._pack(problem.x_guess, problem.u_guess), lbw, ubw)
        p = np.concatenate([problem.x0, problem.params.reshape(-1)])
        mode = 'warm' if warm is not None else 'cold'
        solver = self._solvers[mode]
        args = {'x0': w0, 'p': p, 'lbx': lbw, 'ubx': ubw, 'lbg': self._lbg, 'ubg': self._ubg}
        if warm is not None and self.backend == 'ipopt':
            args['lam_g0'] = shift_stagewise(warm.duals[0], (self.nx, self.n_h))
            args['lam_x0'] = shift_stagewise(warm.duals[1], (self.nx, self.nu))
        try:
            sol = solver(**args)
        except RuntimeError as exc:                  # casadi raises on evaluation errors
            x, u = self._unpack(w0)
            return OcpSolution(x, u, math.inf, False,
                               f'solver_error: {exc}'.splitlines()[0], 0,
                               (np.zeros(self.ng), np.zeros(self.nw)))
        stats = solver.stats()
        if self.backend == 'ipopt':
            status = str(stats.get('return_status', '?'))
            ok = status in ('Solve_Succeeded', 'Solved_To_Acceptable_Level')
        else:
            # Fatrop returns 1 both for early accept (acceptable_iter) and for max_iter.
            code, iters = stats.get('return_status'), int(stats.get('iter_count', 0))
            g = np.asarray(sol['g'], dtype=float).ravel()
            gap = float(np.max(np.abs(g[self._gaps]), initial=0.0))
            if not self._gaps.all():           # the inequalities, within a small tolerance
                gap = max(gap, float(np.max(np.maximum(self._lbg - g, g - self._ubg)[
                    ~self._gaps], initial=0.0)))
            ok = code == 0 or (code == 1 and iters <= self.max_iter and gap < 1e-4)
            status = {0: 'fatrop: solved', 1: 'fatrop: acceptable' if ok else
                      'fatrop: max_iter'}.get(code, f'fatrop: return {code}')
        w = np.asarray(sol['x'], dtype=float).ravel()
        cost = float(sol['f'])
        if not (np.all(np.isfinite(w)) and math.isfinite(cost)):
            ok, status = False, f'non_finite_solution ({status})'
        x, u = self._unpack(w)
        return OcpSolution(x, u, cost, ok, status, int(stats.get('iter_count', 0)),
                           (np.asarray(sol['lam_g'], float).ravel(),
                            np.asarray(sol['lam_x'], float).ravel()), {'stage': mode})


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


def build_stagewise_nlp(config, ocp: OcpDefinition, name: str,
                        fallback_reason: str = '') -> StagewiseNlp:
    """
    Build the solvers of ``ocp`` in the variant ``config.jit`` asks for.

    * 'off': the expanded SX graph, evaluated by casadi's VM;
    * 'on': an MX graph of N per-stage calls (small C code), compiled to C, from the
      on-disk cache or compiled now (27-39 s at N=50);
    * 'auto': the compiled solvers when the cache has them, else the SX graph at once
      (the cache key is computed from the MX graph; nothing is compiled).

    The result's ``variant`` says which one was built ('jit' or 'sx');
    ``fallback_reason``: why it stands in for acados ('' when it does not).
    """
    if config.jit in ('on', 'auto'):
        try:
            return StagewiseNlp(ocp, config, name,
                                compiled='on' if config.jit == 'on' else 'cached',
                                fallback_reason=fallback_reason)
        except SolverNotCached:
            pass
    return StagewiseNlp(ocp, config, name, fallback_reason=fallback_reason)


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
