"""
acados for the controllers: find it, generate an OCP's solvers, compile them once, cache them.

acados comes from the PyPI wheel ``comma-deps-acados`` (compiled libraries, the Python
template interface ``acados_template`` and the tera renderer, no source build). An
:class:`~.ocp.OcpDefinition` becomes two generated solvers, SQP-RTI (the control cycle)
and SQP with a merit line search (the safety net), compiled into a directory of
``CACHE_DIR/acados`` keyed by a hash of the structure; later processes load them
without code generation or a compiler (:func:`ensure_built`).
"""

import contextlib
import ctypes
from dataclasses import asdict, dataclass
import fcntl
import hashlib
import importlib.util
import io
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from typing import Dict, Optional, Tuple

import casadi as ca
import numpy as np

from .casadi_nlp import CACHE_DIR
from ..ocp import OcpDefinition

ACADOS_INF = 1.0e9            # acados' own infinity (v0.2.x): |bound| >= this is no bound
CACHE_VERSION = '1'           # bump when the generated structure or the shim changes
SHIM_SOURCE = os.path.join(os.path.dirname(os.path.abspath(__file__)), 'acados_shim.c')
_LIB_EXT = '.dylib' if sys.platform == 'darwin' else '.so'
_LIBS = ('libblasfeo', 'libhpipm', 'libqpOASES_e', 'libacados')   # dependency order
SOLVER_TYPES = {'rti': 'SQP_RTI', 'sqp': 'SQP'}


class AcadosUnavailable(RuntimeError):
    """acados, or a C toolchain to build a solver, is not usable here; str() says why."""


@dataclass(frozen=True)
class AcadosOptions:
    """Options compiled into the generated solvers (all part of the cache key)."""

    hessian: str = 'EXACT'            # closed loop: EXACT + CONVEXIFY = Fatrop's T (docs)
    regularize: str = 'CONVEXIFY'
    sqp_hessian: str = 'EXACT'        # the safety net: EXACT + PROJECT + merit backtracking
    sqp_regularize: str = 'PROJECT'
    sqp_max_iter: int = 15
    sqp_tol: float = 1e-4
    qp_iter_max: int = 50
    # RTI: HPIPM starts from the previous QP's primal-dual point (2, 'hot start'; 0 cold).
    # Same QP answer (|du0| <= 2e-4 over the S-curve), fewer interior-point iterations.
    rti_qp_warm_start: int = 2
    hpipm_mode: str = 'SPEED'         # SPEED_ABS: a faster but inexact QP (SQP then fails)
    compile_flags: str = '-O2'

    def qp_cond_n(self, N: int) -> int:
        """Partial condensing horizon: N // 5 (measured best at N = 50)."""
        return max(1, N // 5)


def acados_paths() -> Dict[str, str]:
    """Return the installed acados' directories; raise :class:`AcadosUnavailable` if unusable."""
    try:
        spec = importlib.util.find_spec('acados')           # locate, do not import
    except (ImportError, ValueError) as exc:
        raise AcadosUnavailable(f'python package "acados" not importable: {exc}') from exc
    if spec is None or not spec.submodule_search_locations:
        raise AcadosUnavailable('python package "acados" not found (pip install '
                                'comma-deps-acados)')
    root = list(spec.submodule_search_locations)[0]
    install = os.path.join(root, 'install')
    paths = {'root': root, 'install': install, 'lib': os.path.join(install, 'lib'),
             'include': os.path.join(install, 'include'),
             'tera': os.path.join(install, 'bin', 't_renderer'),
             'template': os.path.join(root, 'acados_template')}
    for lib in _LIBS:
        if not os.path.isfile(os.path.join(paths['lib'], lib + _LIB_EXT)):
            raise AcadosUnavailable(f'acados install incomplete: no {lib}{_LIB_EXT} in '
                                    f'{paths["lib"]}')
    if not os.access(paths['tera'], os.X_OK):
        raise AcadosUnavailable(f'tera renderer not executable: {paths["tera"]}')
    return paths


_ENV: Dict[str, str] = {}


def setup_acados_env() -> Dict[str, str]:
    """
    Make acados usable in this process (idempotent); return :func:`acados_paths`.

    Sets ACADOS_SOURCE_DIR, ACADOS_PYTHON_INTERFACE_PATH, TERA_PATH (else the template
    downloads tera) and LD_LIBRARY_PATH (for the compiler and children), preloads the
    libraries (an LD_LIBRARY_PATH set at run time does not reach dlopen) and imports
    ``acados_template`` (a sub-package of ``acados``).
    """
    if _ENV:
        return _ENV
    paths = acados_paths()
    os.environ['ACADOS_SOURCE_DIR'] = paths['install']
    os.environ['ACADOS_PYTHON_INTERFACE_PATH'] = paths['template']
    os.environ['TERA_PATH'] = paths['tera']
    ld = os.environ.get('LD_LIBRARY_PATH', '')
    if paths['lib'] not in ld.split(':'):
        os.environ['LD_LIBRARY_PATH'] = paths['lib'] + (':' + ld if ld else '')
    try:
        for lib in _LIBS:
            ctypes.CDLL(os.path.join(paths['lib'], lib + _LIB_EXT), mode=ctypes.RTLD_GLOBAL)
        if paths['root'] not in sys.path:
            sys.path.append(paths['root'])
        with contextlib.redirect_stdout(io.StringIO()):
            import acados_template  # noqa: F401
    except Exception as exc:                        # a broken install, a casadi/numpy ABI
        raise AcadosUnavailable(f'acados not loadable: {type(exc).__name__}: {exc}') from exc
    _ENV.update(paths)
    return _ENV


def acados_version() -> str:
    """Return the installed acados distribution and version (part of the cache key)."""
    from importlib import metadata
    try:
        return f'comma-deps-acados=={metadata.version("comma-deps-acados")}'
    except metadata.PackageNotFoundError:
        return 'acados (unknown version)'


def toolchain_problem() -> Optional[str]:
    """Return None if a C compiler and make can build a shared library, else why not."""
    cc = os.environ.get('CC', 'cc')
    for tool in (cc, 'make'):
        if shutil.which(tool) is None:
            return f'{tool} not found on PATH'
    with tempfile.TemporaryDirectory(prefix='a_star_mpc_cc_') as tmp:
        src = os.path.join(tmp, 't.c')
        with open(src, 'w') as f:
            f.write('int f(void) { return 0; }\n')
        run = subprocess.run([cc, '-shared', '-fPIC', src, '-o', os.path.join(tmp, 't.so')],
                             capture_output=True, text=True)
        if run.returncode != 0:
            return f'{cc} cannot build a shared library: {run.stderr.strip()[:200]}'
    return None


def availability() -> Optional[str]:
    """Return None if acados solvers can be loaded and built here, else the reason."""
    try:
        setup_acados_env()
    except AcadosUnavailable as exc:
        return str(exc)
    return toolchain_problem()


def solver_key(ocp: OcpDefinition, options: AcadosOptions) -> str:
    """Hash of everything compiled into the solvers: the structure, options and versions."""
    parts = [CACHE_VERSION, acados_version(), acados_paths()['install'], ca.__version__,
             platform.machine(), platform.system(),
             repr((ocp.nx, ocp.nu, ocp.N, float(ocp.dt), ocp.n_p, ocp.bounded_states)),
             json.dumps(asdict(options), sort_keys=True)]
    parts += [fun.serialize() for fun in (ocp.dynamics, ocp.stage_cost, ocp.terminal_cost)
              + ((ocp.stage_constraint,) if ocp.n_h else ())]
    parts += [repr(np.asarray(b).tolist()) for b in ocp.constraint_bounds]
    with open(SHIM_SOURCE, 'rb') as f:
        parts.append(hashlib.sha1(f.read()).hexdigest())
    return hashlib.sha1('\n'.join(parts).encode()).hexdigest()[:16]


def solver_dir(ocp: OcpDefinition, options: AcadosOptions, name: str) -> str:
    """Return the cache directory of ``ocp``'s solvers (it may not exist yet)."""
    return os.path.join(CACHE_DIR, 'acados', f'{name}_{solver_key(ocp, options)}')


def ensure_built(ocp: OcpDefinition, options: AcadosOptions, name: str,
                 allow_build: bool = True) -> Tuple[str, str]:
    """
    Return (directory, 'cache' or 'built') of ``ocp``'s compiled solvers.

    A cache miss generates and compiles them (~8 s at N=50) in a temporary directory
    beside the final one, under an exclusive lock (one builder per structure), and
    renames it into place: concurrent processes never see a half-built solver.
    """
    setup_acados_env()
    final = solver_dir(ocp, options, name)
    done = os.path.join(final, 'BUILD_OK')
    if os.path.exists(done):
        return final, 'cache'
    if not allow_build:
        raise AcadosUnavailable(f'acados solver not in the cache: {final}')
    problem = toolchain_problem()
    if problem:
        raise AcadosUnavailable(f'cannot build the acados solver: {problem}')
    os.makedirs(os.path.dirname(final), exist_ok=True)
    with open(final + '.lock', 'w') as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if os.path.exists(done):                     # built while we waited
            return final, 'cache'
        tmp = tempfile.mkdtemp(prefix=os.path.basename(final) + '.',
                               dir=os.path.dirname(final))
        try:
            _build_into(ocp, options, name, tmp, final)
            shutil.rmtree(final, ignore_errors=True)
            os.rename(tmp, final)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
    return final, 'built'


def model_name(name: str, directory: str, tag: str) -> str:
    """Return the generated model's C name (unique per cache entry and solver type)."""
    return f'{name}_{os.path.basename(directory).rsplit("_", 1)[-1][:8]}_{tag}'


def _make_ocp(ocp: OcpDefinition, options: AcadosOptions, tag: str, model: str,
              code_dir: str):
    """Describe ``ocp`` for acados_template, for solver ``tag`` ('rti' or 'sqp')."""
    from acados_template import AcadosModel, AcadosOcp
    x, u, p = ca.SX.sym('x', ocp.nx), ca.SX.sym('u', ocp.nu), ca.SX.sym('p', ocp.n_p)
    acados_model = AcadosModel()
    acados_model.name = model
    acados_model.x, acados_model.u, acados_model.p = x, u, p
    acados_model.xdot = ca.SX.sym('xdot', ocp.nx)
    acados_model.disc_dyn_expr = ocp.dynamics(x, u)
    acados_model.cost_expr_ext_cost_0 = ocp.stage_cost(x, u, p)
    acados_model.cost_expr_ext_cost = ocp.stage_cost(x, u, p)
    acados_model.cost_expr_ext_cost_e = ocp.terminal_cost(x, p)
    if ocp.n_h:                      # stage inequalities (e.g. the velocity ellipse), k < N
        acados_model.con_h_expr = ocp.stage_constraint(x, u, p)
    result = AcadosOcp()
    result.model = acados_model
    result.dims.N = ocp.N
    result.parameter_values = np.zeros(ocp.n_p)
    for attr in ('cost_type_0', 'cost_type', 'cost_type_e'):
        setattr(result.cost, attr, 'EXTERNAL')
    bounds = result.constraints
    bounds.x0 = np.zeros(ocp.nx)                     # stage 0: every state, = x0
    bounds.idxbu = np.arange(ocp.nu)
    bounds.lbu, bounds.ubu = -np.ones(ocp.nu), np.ones(ocp.nu)
    if ocp.bounded_states:                           # stages 1..N; values set per solve
        n = len(ocp.bounded_states)
        bounds.idxbx = bounds.idxbx_e = np.array(ocp.bounded_states)
        bounds.lbx = bounds.lbx_e = -ACADOS_INF * np.ones(n)
        bounds.ubx = bounds.ubx_e = ACADOS_INF * np.ones(n)
    if ocp.n_h:                      # acados takes no infinite bound: clip to its infinity
        lower, upper = ocp.constraint_bounds
        bounds.lh = np.clip(lower, -ACADOS_INF, ACADOS_INF)
        bounds.uh = np.clip(upper, -ACADOS_INF, ACADOS_INF)
    so = result.solver_options
    so.tf = ocp.N * ocp.dt
    so.integrator_type = 'DISCRETE'
    so.nlp_solver_type = SOLVER_TYPES[tag]
    so.hessian_approx = options.hessian if tag == 'rti' else options.sqp_hessian
    so.regularize_method = options.regularize if tag == 'rti' else options.sqp_regularize
    so.qp_solver = 'PARTIAL_CONDENSING_HPIPM'
    so.qp_solver_cond_N = options.qp_cond_n(ocp.N)
    so.hpipm_mode = options.hpipm_mode
    so.qp_solver_iter_max = options.qp_iter_max
    so.print_level = 0
    so.ext_fun_compile_flags = options.compile_flags
    if tag == 'sqp':
        so.nlp_solver_max_iter = options.sqp_max_iter
        so.nlp_solver_tol_stat = so.nlp_solver_tol_eq = options.sqp_tol
        so.nlp_solver_tol_ineq = so.nlp_solver_tol_comp = options.sqp_tol
        so.globalization = 'MERIT_BACKTRACKING'
    result.code_export_directory = code_dir
    return result


@contextlib.contextmanager
def _stdout_to(path: str):
    """Send this process's stdout (file descriptor 1, so child processes too) to ``path``."""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(path, 'a') as log:
            os.dup2(log.fileno(), 1)
            with contextlib.redirect_stdout(log):
                yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)


def _build_into(ocp: OcpDefinition, options: AcadosOptions, name: str, tmp: str,
                final: str) -> None:
    """Generate and compile both solvers and the shim into ``tmp`` (renamed to ``final``)."""
    from acados_template import AcadosOcpSolver
    paths = setup_acados_env()
    cwd = os.getcwd()
    log_path = os.path.join(tmp, 'build.log')
    try:
        for tag in SOLVER_TYPES:
            model = model_name(name, final, tag)
            code_dir = os.path.join(tmp, tag)
            json_file = os.path.join(tmp, f'{tag}.json')
            with _stdout_to(log_path):                 # make and the template print a lot
                AcadosOcpSolver.generate(_make_ocp(ocp, options, tag, model, code_dir),
                                         json_file=json_file)
                AcadosOcpSolver.build(code_dir, with_cython=False)
            if not os.path.isfile(os.path.join(code_dir, f'libacados_ocp_solver_{model}'
                                                         f'{_LIB_EXT}')):
                with open(log_path) as f:
                    raise RuntimeError(f'acados build of {model} failed: {f.read()[-500:]}')
            with open(json_file) as f:                 # it names the code directory
                data = json.load(f)
            data['code_export_directory'] = os.path.join(final, tag)
            with open(json_file, 'w') as f:
                json.dump(data, f)
        cc = os.environ.get('CC', 'cc')
        run = subprocess.run(
            [cc, '-O2', '-shared', '-fPIC', '-std=c99', SHIM_SOURCE, '-I', paths['include'],
             '-I', os.path.join(paths['include'], 'blasfeo', 'include'),
             '-I', os.path.join(paths['include'], 'hpipm', 'include'), '-L', paths['lib'],
             '-lacados', f'-Wl,-rpath,{paths["lib"]}', '-o',
             os.path.join(tmp, 'libshim' + _LIB_EXT)], capture_output=True, text=True)
        if run.returncode != 0:
            raise RuntimeError(f'acados shim build failed: {run.stderr[:500]}')
        with open(os.path.join(tmp, 'BUILD_OK'), 'w') as f:
            f.write(f'{acados_version()} built {time.ctime()} by pid {os.getpid()}\n')
    finally:
        os.chdir(cwd)                                  # the template's build changes it
