"""The backend factory: the config's ``backend`` (and ``jit``) to a built :class:`OcpSolver`."""

from dataclasses import replace

from ..ocp import OcpDefinition
from .acados_build import AcadosUnavailable
from .acados_solver import AcadosStagewise
from .casadi_nlp import build_stagewise_nlp
from .interface import OcpSolver


def build_ocp_solver(config, ocp: OcpDefinition, name: str) -> OcpSolver:
    """
    Build ``ocp``'s solver for ``config.backend`` (and ``config.jit`` for the casadi ones).

    'acados' loads its compiled solvers from the cache, building them on a miss; where
    that cannot work (no acados, no C compiler, a failed build) it falls back to Fatrop,
    and the returned solver's ``fallback_reason`` says why.
    """
    if config.backend != 'acados':
        return build_stagewise_nlp(config, ocp, name)
    try:
        return AcadosStagewise(ocp, name)
    except (AcadosUnavailable, OSError, RuntimeError, ValueError) as exc:
        return build_stagewise_nlp(replace(config, backend='fatrop'), ocp, name,
                                   fallback_reason=str(exc).splitlines()[0][:200])
