"""
Fill the on-disk cache with the compiled (jit) solvers a node would use.

    python -m a_star_mpc_planner.control.mpc.precompile --params-file F [--node-name mpc_node]
"""

import argparse
from dataclasses import replace
import time
from typing import List

from ...common.param_fields import apply_params, load_node_params
from .backends.casadi_nlp import CACHE_DIR
from .registry import controller_param_specs, CONTROLLERS


def precompile(params_file: str = '', node_name: str = 'mpc_node') -> List[str]:
    """
    Build every controller's compiled solvers into the cache (Fatrop/IPOPT jit, or acados).

    The config is what a node reads from ``params_file`` (its section, over the
    dataclass defaults) with ``jit`` forced 'on', so that a node with ``mpc_jit: auto``
    (the default) then loads them in well under a second; acados solvers (``mpc_backend:
    acados``) are generated and compiled (~8 s each) whatever ``mpc_jit`` says. Run once per robot
    configuration: at set-up (scripts/env.sh build_ws) or deploy time. A no-op (a second
    or two) when cached; controllers whose ``mpc_jit`` is 'off' are skipped. Returns one
    summary per controller.
    """
    values = load_node_params(params_file, node_name) if params_file else {}
    specs = controller_param_specs()
    lines = []
    for mode, entry in CONTROLLERS.items():
        config = apply_params(entry.config_cls(), specs[mode], values)
        if config.jit == 'off' and config.backend != 'acados':
            lines.append(f'{mode}: mpc_jit off, nothing to compile')
            continue
        started = time.perf_counter()
        controller = entry.controller_cls(replace(config, jit='on'))
        lines.append(f'{mode} N={config.N} {controller.solver_summary} in '
                     f'{time.perf_counter() - started:.1f} s')
    return lines


def main() -> None:
    """Command line: compile, print one summary line."""
    parser = argparse.ArgumentParser(description='Compile the controller solvers into the '
                                     'on-disk jit cache (a no-op when cached).')
    parser.add_argument('--params-file', default='', help='ROS params file (optional)')
    parser.add_argument('--node-name', default='mpc_node')
    args = parser.parse_args()
    print(f'compiled solvers: {"; ".join(precompile(args.params_file, args.node_name))} '
          f'(cache {CACHE_DIR})')


if __name__ == '__main__':
    main()
