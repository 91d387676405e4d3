"""
The interface every solver backend implements, its one retry ladder, and the backends' names.

A backend takes one :class:`~..ocp.OcpDefinition` when it is built and then solves
:class:`~..ocp.OcpInstance` s of it, returning :class:`~..ocp.OcpSolution` s; the
factory (:mod:`.factory`) picks one by the config's ``backend``.

The retry ladder (:meth:`SolverBase.solve`, the only one): the backend's rungs from the
problem's guess (warm: the previous solution shifted), the caller's ``check`` on their
answer, and only if that answer failed or was refused, the backend's rungs from the
caller's cold guess (:class:`ColdRetry`), checked alike. A backend names its rungs in
``rungs``; its answer's ``info['stage']`` says which one produced it.
"""

from dataclasses import dataclass, replace
import time
from typing import Callable, Dict, Optional, Protocol, runtime_checkable, Tuple

import numpy as np

from ..ocp import OcpInstance, OcpSolution

CASADI_BACKENDS = ('fatrop', 'ipopt')        # casadi nlpsol plugins (casadi_nlp)
SOLVER_BACKENDS = CASADI_BACKENDS + ('acados',)
# jit: 'off' never compiles; 'on' compiles on a cache miss (27-39 s at N=50); 'auto' uses
# the compiled solvers when the cache has them, else the non-jit ones (no compile).
JIT_MODES = ('off', 'auto', 'on')
# what a failed warm answer's status gets when no cold retry fits the solve budget
NO_ROOM = ' (no cold retry: solve budget spent)'

Check = Callable[[OcpSolution], OcpSolution]   # the answer, or a failure saying why not


@dataclass(frozen=True)
class ColdRetry:
    """The caller's cold guess, for the ladder to retry from when a warm answer fails."""

    guess: Callable[[], Tuple[np.ndarray, np.ndarray]]   # -> x (N+1, nx) with x[0] = x0, u
    started: float            # time.perf_counter() when the caller's solve began


@runtime_checkable
class OcpSolver(Protocol):
    """A built solver of one OCP structure (Fatrop, IPOPT or acados)."""

    backend: str              # one of SOLVER_BACKENDS
    variant: str              # 'jit', 'sx' (casadi) or 'rti' (acados)
    origin: Dict[str, str]    # solver stage -> where it came from ('vm', 'cache', ...)
    fallback_reason: str      # why acados was asked for and this is Fatrop ('' otherwise)
    rungs: Tuple[str, ...]    # the ladder's rungs in order: the values of info['stage']

    def solve(self, problem: OcpInstance, warm: Optional[OcpSolution] = None,
              deadline: Optional[float] = None, check: Optional[Check] = None,
              retry: Optional[ColdRetry] = None) -> OcpSolution:
        """Solve ``problem`` (warm-started from ``warm``); never raise on bad numbers."""


class SolverBase:
    """
    What every backend shares: the retry ladder over its own rungs, and its fallback reason.

    A backend sets ``backend``, ``variant``, ``origin`` and ``rungs`` and climbs its rungs
    from one guess in :meth:`_solve_from_guess`.
    """

    def __init__(self, fallback_reason: str = ''):
        self.fallback_reason = fallback_reason

    def solve(self, problem: OcpInstance, warm: Optional[OcpSolution] = None,
              deadline: Optional[float] = None, check: Optional[Check] = None,
              retry: Optional[ColdRetry] = None) -> OcpSolution:
        """
        Climb the retry ladder; never raises on bad numbers.

        The backend's rungs from ``problem``'s guess (warm-started from ``warm``, the
        previous solution) give one answer, which ``check`` (the caller's answer check;
        None accepts it as it is) accepts or refuses. A failed or refused answer from a
        warm start, with ``retry`` given, is retried once from ``retry``'s cold guess (the
        backend's cold rungs, checked alike) if the time left before ``deadline`` (a
        ``time.perf_counter()`` value, None = unbounded) is at least the time spent since
        ``retry.started``; else its status ends in :data:`NO_ROOM`.
        """
        check = check if check is not None else _accept
        sol = check(self._solve_from_guess(problem, warm, deadline))
        if sol.success or warm is None or retry is None:
            return sol
        now = time.perf_counter()
        if deadline is not None and deadline - now < now - retry.started:
            return replace(sol, status=sol.status + NO_ROOM)
        x, u = retry.guess()
        return check(self._solve_from_guess(replace(problem, x_guess=x, u_guess=u), None,
                                            deadline))

    def _solve_from_guess(self, problem: OcpInstance, warm: Optional[OcpSolution],
                          deadline: Optional[float]) -> OcpSolution:
        """Climb the backend's rungs from ``problem``'s guess; return its answer (warm or cold)."""
        raise NotImplementedError


def _accept(sol: OcpSolution) -> OcpSolution:
    """Accept every answer (no check given)."""
    return sol
