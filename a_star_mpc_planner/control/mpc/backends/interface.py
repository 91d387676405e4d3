"""
The interface every solver backend implements, and the backends' names.

A backend takes one :class:`~..ocp.OcpDefinition` when it is built and then solves
:class:`~..ocp.OcpInstance` s of it, returning :class:`~..ocp.OcpSolution` s; the
factory (:mod:`.factory`) picks one by the config's ``backend``.
"""

from typing import Dict, Optional, Protocol, runtime_checkable

from ..ocp import OcpInstance, OcpSolution

CASADI_BACKENDS = ('fatrop', 'ipopt')        # casadi nlpsol plugins (casadi_nlp)
SOLVER_BACKENDS = CASADI_BACKENDS + ('acados',)
# jit: 'off' never compiles; 'on' compiles on a cache miss (27-39 s at N=50); 'auto' uses
# the compiled solvers when the cache has them, else the non-jit ones (no compile).
JIT_MODES = ('off', 'auto', 'on')


@runtime_checkable
class OcpSolver(Protocol):
    """A built solver of one OCP structure (Fatrop, IPOPT or acados)."""

    backend: str              # one of SOLVER_BACKENDS
    variant: str              # 'jit', 'sx' (casadi) or 'rti' (acados)
    origin: Dict[str, str]    # solver stage -> where it came from ('vm', 'cache', ...)
    fallback_reason: str      # why acados was asked for and this is Fatrop ('' otherwise)

    def solve(self, problem: OcpInstance, warm: Optional[OcpSolution] = None,
              deadline: Optional[float] = None) -> OcpSolution:
        """Solve ``problem`` (warm-started from ``warm``); never raise on bad numbers."""
