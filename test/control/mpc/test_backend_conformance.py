"""
Every solver backend conforms to ``backends.interface.OcpSolver`` and climbs its ladder.

Each backend class (casadi Fatrop, casadi IPOPT, acados) is built on a tiny real OCP (a
double integrator driven to a target, N = 6) and checked: the Protocol's attributes, the
``solve`` signature (parameter names, kinds and defaults), the returned
:class:`~a_star_mpc_planner.control.mpc.ocp.OcpSolution`'s fields and types on a cold and
a warm solve, and how ``solve`` uses the caller's ``check`` and ``retry``. Where acados
is missing, its case checks the factory's Fatrop fallback instead (nothing is skipped).
"""

from dataclasses import fields, replace
import inspect
import math
import time

import casadi as ca
import numpy as np
import pytest

from a_star_mpc_planner.control.mpc.backends import factory
from a_star_mpc_planner.control.mpc.backends.acados_build import (availability,
                                                                  AcadosUnavailable)
from a_star_mpc_planner.control.mpc.backends.casadi_nlp import StagewiseNlp
from a_star_mpc_planner.control.mpc.backends.interface import (ColdRetry, NO_ROOM, OcpSolver,
                                                               SOLVER_BACKENDS)
from a_star_mpc_planner.control.mpc.config import ControllerConfig
from a_star_mpc_planner.control.mpc.ocp import (OcpDefinition, OcpInstance, OcpSolution,
                                                shift_trajectory)

PROBLEM = availability()          # None: acados usable here
N, DT, TARGET = 6, 0.2, 0.5


def tiny_ocp() -> OcpDefinition:
    """Return a double integrator (position, speed; acceleration command) driven to p_ref."""
    x, u, p = ca.SX.sym('x', 2), ca.SX.sym('u', 1), ca.SX.sym('p', 1)
    return OcpDefinition.from_terms(
        x, u, p, ca.vertcat(x[0] + DT * x[1], x[1] + DT * u[0]),
        {'track': (x[0] - p[0]) ** 2, 'effort': 0.1 * u[0] ** 2},
        {'track': 10.0 * (x[0] - p[0]) ** 2}, N, DT)


def tiny_problem(x0=(0.0, 0.0)) -> OcpInstance:
    """One solve's numbers: at rest at ``x0``, |u| <= 1, a guess that stays put."""
    x = np.tile(np.asarray(x0, dtype=float), (N + 1, 1))
    return OcpInstance(x[0].copy(), np.full((N + 1, 1), TARGET), np.full((N + 1, 2), -np.inf),
                       np.full((N + 1, 2), np.inf), np.full((N, 1), -1.0),
                       np.full((N, 1), 1.0), x, np.zeros((N, 1)))


def build(backend: str) -> OcpSolver:
    """Build the backend class itself (acados: the factory's fallback where it is missing)."""
    ocp = tiny_ocp()
    if backend != 'acados':
        return StagewiseNlp(ocp, ControllerConfig(backend=backend), f'conformance_{backend}')
    if PROBLEM is None:
        from a_star_mpc_planner.control.mpc.backends.acados_solver import AcadosStagewise
        return AcadosStagewise(ocp, 'conformance_acados')
    solver = factory.build_ocp_solver(ControllerConfig(backend='acados'), ocp,
                                      'conformance_acados')
    assert solver.backend == 'fatrop' and solver.fallback_reason, 'the documented fallback'
    return solver


@pytest.fixture(scope='module', params=['fatrop', 'ipopt', 'acados'])
def solver(request):
    return build(request.param)


def assert_solution(sol, solver, nx=2, nu=1):
    """``sol`` is a successful OcpSolution with every field of the documented type."""
    assert type(sol) is OcpSolution, type(sol)
    assert [f.name for f in fields(sol)] == [f.name for f in fields(OcpSolution)]
    assert isinstance(sol.x, np.ndarray) and sol.x.shape == (N + 1, nx)
    assert isinstance(sol.u, np.ndarray) and sol.u.shape == (N, nu)
    assert sol.x.dtype == float and sol.u.dtype == float
    assert np.isfinite(sol.x).all() and np.isfinite(sol.u).all()
    assert type(sol.success) is bool and sol.success, sol.status
    assert isinstance(sol.cost, float) and math.isfinite(sol.cost)
    assert isinstance(sol.status, str) and sol.status
    assert type(sol.iterations) is int and sol.iterations >= 0
    assert isinstance(sol.duals, tuple) and isinstance(sol.info, dict)
    assert sol.info.get('stage') in solver.rungs, (sol.info, solver.rungs)


def assert_conforms(solver):
    """Check ``solver`` against the OcpSolver Protocol on the tiny problem."""
    assert isinstance(solver, OcpSolver), [name for name in (
        'backend', 'variant', 'origin', 'fallback_reason', 'rungs', 'solve')
        if not hasattr(solver, name)]
    assert solver.backend in SOLVER_BACKENDS and solver.variant in ('jit', 'sx', 'rti')
    assert isinstance(solver.origin, dict) and all(
        isinstance(k, str) and isinstance(v, str) for k, v in solver.origin.items())
    assert isinstance(solver.fallback_reason, str)
    assert isinstance(solver.rungs, tuple) and solver.rungs and all(
        isinstance(rung, str) for rung in solver.rungs)
    wanted = list(inspect.signature(OcpSolver.solve).parameters.values())[1:]   # no self
    have = list(inspect.signature(solver.solve).parameters.values())
    assert [(p.name, p.kind, p.default) for p in have] == [
        (p.name, p.kind, p.default) for p in wanted], inspect.signature(solver.solve)
    cold = solver.solve(tiny_problem())
    assert_solution(cold, solver)
    assert abs(cold.x[-1, 0] - TARGET) < 0.1 and np.all(np.abs(cold.u) <= 1.0 + 1e-6)
    x, u = shift_trajectory(cold.x, cold.u)
    warm = solver.solve(replace(tiny_problem(cold.x[1]), x_guess=x, u_guess=u), cold)
    assert_solution(warm, solver)
    assert warm.info['stage'] != cold.info['stage']      # the warm rungs answered


def test_every_backend_conforms_to_the_protocol(solver):
    assert_conforms(solver)


class Refusing:
    """A check that refuses every answer, counting the ones it saw."""

    def __init__(self):
        self.seen = []

    def __call__(self, sol):
        self.seen.append(sol.info.get('stage'))
        return replace(sol, success=False, status=sol.status + ': refused')


def test_solve_checks_each_guess_and_retries_a_refused_warm_answer_once(solver):
    cold = solver.solve(tiny_problem())
    guesses = []

    def cold_guess():
        guesses.append(1)
        return tiny_problem().x_guess, tiny_problem().u_guess
    check = Refusing()
    sol = solver.solve(tiny_problem(), cold, check=check,
                       retry=ColdRetry(cold_guess, time.perf_counter()))
    # the warm answer, refused, then the cold guess's answer: one check each, no more
    assert not sol.success and sol.status.endswith(': refused') and len(guesses) == 1
    assert len(check.seen) == 2 and check.seen[0] != check.seen[1], check.seen
    assert set(check.seen) <= set(solver.rungs)
    check, guesses[:] = Refusing(), []
    assert not solver.solve(tiny_problem(), cold, check=check).success    # no retry given
    assert len(check.seen) == 1 and not guesses
    check = Refusing()
    assert not solver.solve(tiny_problem(), None, check=check,             # already cold
                            retry=ColdRetry(cold_guess, time.perf_counter())).success
    assert len(check.seen) == 1 and not guesses
    # half the budget spent by the time the warm answer is refused: no room for a retry
    now = time.perf_counter()
    sol = solver.solve(tiny_problem(), cold, now + 1.0, Refusing(),
                       ColdRetry(cold_guess, now - 1.0))
    assert sol.status.endswith(NO_ROOM) and not guesses
    accepted = solver.solve(tiny_problem(), cold, check=lambda s: s,
                            retry=ColdRetry(cold_guess, time.perf_counter()))
    assert accepted.success and not guesses                  # an accepted answer: no retry


def test_the_factory_gives_the_fallback_its_reason_through_the_constructor(monkeypatch):
    def unavailable(ocp, name):
        raise AcadosUnavailable('no acados here\nsecond line')
    monkeypatch.setattr(factory, 'AcadosStagewise', unavailable)
    solver = factory.build_ocp_solver(ControllerConfig(backend='acados'), tiny_ocp(),
                                      'conformance_fallback')
    assert type(solver) is StagewiseNlp and solver.backend == 'fatrop'
    assert solver.fallback_reason == 'no acados here'
    assert_conforms(solver)
    assert build('fatrop').fallback_reason == ''


class MissingRungs:
    """A backend without ``rungs``."""

    def __init__(self, inner):
        self.inner = inner
        self.backend, self.variant = inner.backend, inner.variant
        self.origin, self.fallback_reason = inner.origin, inner.fallback_reason

    def solve(self, problem, warm=None, deadline=None, check=None, retry=None):
        return self.inner.solve(problem, warm, deadline, check, retry)


class OldSignature(MissingRungs):
    """A backend whose ``solve`` takes no check nor retry (the one before the ladder)."""

    def __init__(self, inner):
        super().__init__(inner)
        self.rungs = inner.rungs

    def solve(self, problem, warm=None, deadline=None):
        return self.inner.solve(problem, warm, deadline)


class WrongAnswer(OldSignature):
    """A backend whose ``solve`` returns (x, u), not an OcpSolution."""

    def solve(self, problem, warm=None, deadline=None, check=None, retry=None):
        sol = self.inner.solve(problem, warm, deadline, check, retry)
        return sol.x, sol.u


class FloatIterations(OldSignature):
    """A backend whose answer counts iterations as a float."""

    def solve(self, problem, warm=None, deadline=None, check=None, retry=None):
        return replace(self.inner.solve(problem, warm, deadline, check, retry),
                       iterations=3.0)


@pytest.mark.parametrize('broken', [MissingRungs, OldSignature, WrongAnswer, FloatIterations])
def test_the_conformance_check_refuses_a_backend_that_breaks_the_protocol(broken):
    with pytest.raises(AssertionError):
        assert_conforms(broken(build('fatrop')))
