"""
A controller's optimal control problem, described independently of the solver that solves it.

:class:`OcpDefinition` is the structure (sizes and casadi Functions, built once per
structural config); :class:`OcpInstance` is one solve's numbers (initial state, per-stage
parameters, bounds, initial guess). A backend takes the definition once and then solves
instances; :mod:`.backends.casadi_nlp` is the casadi one (Fatrop or IPOPT)::

    min   sum_{k<N} stage_cost(x_k, u_k, p_k) + terminal_cost(x_N, p_N)
    s.t.  x_0 = x0,  x_{k+1} = dynamics(x_k, u_k),
          lbx_k <= x_k <= ubx_k (k <= N),  lbu_k <= u_k <= ubu_k (k < N)
          lbh <= h(x_k, u_k, p_k) <= ubh (k < N; optional, e.g. an elliptic velocity limit)

Every stage has the same parameter layout (:class:`ParamLayout`, n_p entries); what
varies along the horizon (a tracking reference, a weight that is zero at k = 0) is a
per-stage block. Costs are sums of named terms, so the terms' values on a solution can
be reported (:meth:`OcpDefinition.cost_terms`).
"""

from dataclasses import dataclass, field
from functools import cached_property
from typing import Dict, List, Optional, Tuple

import casadi as ca
import numpy as np


class ParamLayout:
    """Named blocks of one stage's parameter vector p_k, so packing cannot drift from building."""

    def __init__(self):
        self._blocks: List[Tuple[str, Tuple[int, int], bool]] = []
        self.size = 0

    def add(self, name: str, rows: int, cols: int = 1, per_stage: bool = False):
        """Reserve a block of rows x cols entries; ``per_stage``: its value varies with k."""
        self._blocks.append((name, (rows, cols), per_stage))
        self.size += rows * cols

    def build(self):
        """Return the stage parameter symbol p (SX) and a dict of its named views."""
        p = ca.SX.sym('p', self.size)
        views, offset = {}, 0
        for name, (rows, cols), _ in self._blocks:
            n = rows * cols
            block = p[offset:offset + n]
            views[name] = ca.reshape(block, cols, rows).T if cols > 1 else block
            offset += n
        return p, views

    def pack(self, values: Dict[str, object], n_stages: int) -> np.ndarray:
        """
        Return the (n_stages, size) parameters from named values (matrices row-major).

        A per-stage block takes an array whose first axis is the stage; any other block
        takes one value, the same at every stage.
        """
        out = np.empty((n_stages, self.size))
        offset, per_stage_blocks = 0, []
        for name, (rows, cols), per_stage in self._blocks:  # the same at every stage: row 0
            n = rows * cols
            if per_stage:
                per_stage_blocks.append((name, offset, n))
            elif n == 1 and isinstance(values[name], (float, int)):
                out[0, offset] = values[name]
            else:
                out[0, offset:offset + n] = np.asarray(values[name], dtype=float).reshape(n)
            offset += n
        out[1:] = out[0]
        for name, offset, n in per_stage_blocks:
            out[:, offset:offset + n] = np.asarray(values[name], dtype=float).reshape(
                n_stages, n)
        return out


@dataclass(frozen=True)
class OcpDefinition:
    """The structure of an OCP: sizes and the casadi Functions of one stage."""

    nx: int
    nu: int
    N: int
    dt: float
    n_p: int
    dynamics: ca.Function         # (x, u) -> x_next
    stage_cost: ca.Function       # (x, u, p_k) -> scalar
    terminal_cost: ca.Function    # (x, p_N) -> scalar
    stage_terms: ca.Function      # (x, u, p_k) -> the stage's named terms
    terminal_terms: ca.Function   # (x, p_N) -> the terminal's named terms
    stage_term_names: Tuple[str, ...]
    terminal_term_names: Tuple[str, ...]
    # states that may have finite bounds on stages 1..N (their values change per solve);
    # a backend that compiles the constraint structure (acados) bounds only these
    bounded_states: Tuple[int, ...] = ()
    stage_constraint: Optional[ca.Function] = None   # (x, u, p_k) -> h (n_h,), k < N
    constraint_bounds: Tuple[np.ndarray, np.ndarray] = (np.zeros(0), np.zeros(0))  # lbh, ubh

    @property
    def n_h(self) -> int:
        """Return the number of stage inequalities h (0: none)."""
        return 0 if self.stage_constraint is None else int(self.stage_constraint.size1_out(0))

    @classmethod
    def from_terms(cls, x, u, p, x_next, stage_terms: Dict[str, ca.SX],
                   terminal_terms: Dict[str, ca.SX], N: int, dt: float,
                   bounded_states: Tuple[int, ...] = (), constraint=None) -> 'OcpDefinition':
        """
        Build the Functions from SX symbols and named cost terms (the costs are the sums).

        ``constraint``: optional ``(h, lbh, ubh)``, an SX vector of x, u, p and its bounds.
        """
        def function(name, args, terms):
            return ca.Function(name, args, [ca.vertcat(*terms.values())])
        extra = {}
        if constraint is not None:
            h, lower, upper = constraint
            extra = {'stage_constraint': ca.Function('h', [x, u, p], [h]),
                     'constraint_bounds': (np.asarray(lower, dtype=float).reshape(-1),
                                           np.asarray(upper, dtype=float).reshape(-1))}
        return cls(x.shape[0], u.shape[0], N, dt, p.shape[0],
                   ca.Function('f', [x, u], [x_next]),
                   ca.Function('stage', [x, u, p], [sum(stage_terms.values())]),
                   ca.Function('terminal', [x, p], [sum(terminal_terms.values())]),
                   function('stage_terms', [x, u, p], stage_terms),
                   function('terminal_terms', [x, p], terminal_terms),
                   tuple(stage_terms), tuple(terminal_terms), tuple(bounded_states), **extra)

    def _flat_horizon(self, with_params: bool):
        """Return a flat symbol [x (N+1, nx), u (N, nu)(, params)], row-major, and its views."""
        N, nx, nu, n_p = self.N, self.nx, self.nu, self.n_p
        sizes = [(N + 1) * nx, N * nu] + ([(N + 1) * n_p] if with_params else [])
        z = ca.SX.sym('z', sum(sizes))
        cuts = np.cumsum([0] + sizes)
        views = [ca.reshape(z[a:b], rows, cols) for a, b, (rows, cols) in
                 zip(cuts[:-1], cuts[1:], [(nx, N + 1), (nu, N), (n_p, N + 1)])]
        return z, views                # each view: one stage per column

    @cached_property
    def _horizon_terms(self) -> Tuple[Tuple[str, ...], ca.Function]:
        """Names, and each named term summed over the horizon from one flat vector (one call)."""
        z, (x, u, p) = self._flat_horizon(True)
        stages = ca.sum2(self.stage_terms.map(self.N)(x[:, :self.N], u, p[:, :self.N]))
        terminal = self.terminal_terms(x[:, self.N], p[:, self.N])
        totals = dict(zip(self.stage_term_names, ca.vertsplit(stages)))
        for name, value in zip(self.terminal_term_names, ca.vertsplit(terminal)):
            totals[name] = totals.get(name, 0.0) + value
        return tuple(totals), _numpy_call(
            ca.Function('horizon_terms', [z], [ca.vertcat(*totals.values())]))

    @cached_property
    def _horizon_defects(self):
        """x_{k+1} - f(x_k, u_k) on every stage, from one flat vector."""
        z, (x, u) = self._flat_horizon(False)
        gaps = x[:, 1:] - self.dynamics.map(self.N)(x[:, :self.N], u)
        return _numpy_call(ca.Function('horizon_defects', [z], [ca.vec(gaps)]))

    def cost_terms(self, x: np.ndarray, u: np.ndarray, params: np.ndarray) -> Dict[str, float]:
        """Each named term summed over the horizon (stages and terminal) at (x, u)."""
        names, horizon_terms = self._horizon_terms
        values = horizon_terms(np.concatenate([x.ravel(), u.ravel(), params.ravel()]))
        return dict(zip(names, values.tolist()))

    @cached_property
    def _horizon_rollout(self):
        """x_1..x_N from x_0 and the controls, through the dynamics (one call)."""
        z = ca.SX.sym('z', self.nx + self.N * self.nu)
        u = ca.reshape(z[self.nx:], self.nu, self.N)
        xs = self.dynamics.mapaccum(self.N)(z[:self.nx], u)
        return _numpy_call(ca.Function('horizon_rollout', [z], [ca.vec(xs)]))

    def rollout(self, x0: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Return the states (N+1, nx) that the controls ``u`` (N, nu) drive ``x0`` through."""
        xs = self._horizon_rollout(np.concatenate([np.ravel(x0), np.ravel(u)]))
        return np.vstack([np.ravel(x0), xs.reshape(self.N, self.nx)])

    def total_cost(self, x: np.ndarray, u: np.ndarray, params: np.ndarray) -> float:
        """Return the objective (the sum of every named term) at (x, u)."""
        return float(sum(self.cost_terms(x, u, params).values()))

    def dynamics_defect(self, x: np.ndarray, u: np.ndarray) -> float:
        """Return max |x_{k+1} - f(x_k, u_k)| over the horizon (how dynamic-feasible (x, u) is)."""
        gaps = self._horizon_defects(np.concatenate([x.ravel(), u.ravel()]))
        return float(np.max(np.abs(gaps)))


def _numpy_call(function: ca.Function):
    """
    Evaluate a one-input, one-output ``function`` on a flat float64 array, zero-copy.

    Its buffer interface skips casadi's numpy conversion (~0.3 ms for 3500 numbers at
    N=50, five times the evaluation itself). Returns a fresh 1-D array.
    """
    buffer, evaluate = function.buffer()

    def call(z: np.ndarray) -> np.ndarray:
        z = np.ascontiguousarray(z, dtype=float)
        out = np.empty(function.nnz_out(0))
        buffer.set_arg(0, memoryview(z))
        buffer.set_res(0, memoryview(out))
        evaluate()
        return out
    return call


@dataclass
class OcpInstance:
    """One solve's numbers for an :class:`OcpDefinition`."""

    x0: np.ndarray                # (nx,) the initial state, an equality
    params: np.ndarray            # (N+1, n_p) per-stage parameters
    lbx: np.ndarray               # (N+1, nx) state bounds
    ubx: np.ndarray
    lbu: np.ndarray               # (N, nu) control bounds
    ubu: np.ndarray
    x_guess: np.ndarray           # (N+1, nx) initial guess
    u_guess: np.ndarray           # (N, nu)


@dataclass
class OcpSolution:
    """A backend's answer: the trajectory, its cost, and whether to trust it."""

    x: np.ndarray                 # (N+1, nx)
    u: np.ndarray                 # (N, nu)
    cost: float
    success: bool
    status: str
    iterations: int
    duals: tuple = ()             # backend-specific data for a warm start
    info: Dict[str, object] = field(default_factory=dict)   # backend figures (stage, ...)


def shift_trajectory(x: np.ndarray, u: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """Shift a solution one stage ahead (the last stage repeated): the warm-start guess."""
    return np.concatenate([x[1:], x[-1:]]), np.concatenate([u[1:], u[-1:]])
