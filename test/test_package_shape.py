"""The package's shape: no import cycle (function-level imports too), no module over 600 lines."""

import ast
import os

import a_star_mpc_planner
import pytest

PACKAGE_DIR = os.path.dirname(os.path.abspath(a_star_mpc_planner.__file__))
MAX_LINES = 600


def module_name(path):
    """Dotted module name of a file in the package."""
    rel = os.path.relpath(path, os.path.dirname(PACKAGE_DIR))[:-len('.py')].split(os.sep)
    return '.'.join(rel[:-1] if rel[-1] == '__init__' else rel)


def package_modules():
    """Return {module name: file path} of every module in a_star_mpc_planner."""
    out = {}
    for folder, _, files in os.walk(PACKAGE_DIR):
        for name in files:
            if name.endswith('.py'):
                path = os.path.join(folder, name)
                out[module_name(path)] = path
    return out


def imported_modules(path, name, known):
    """Package modules that ``path`` imports anywhere (module or function level)."""
    is_package = path.endswith('__init__.py')
    base = name.split('.') if is_package else name.split('.')[:-1]
    found = set()
    for node in ast.walk(ast.parse(open(path).read())):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            parent = base[:len(base) - node.level + 1] if node.level else []
            stem = '.'.join(parent + ([node.module] if node.module else []))
            targets = [stem] + [f'{stem}.{alias.name}' for alias in node.names]
        else:
            continue
        found.update(t for t in targets if t in known and t != name)
    return found


def find_cycle(graph):
    """One import cycle of ``graph`` ({module: imported modules}) as a list, or None."""
    state = {}

    def visit(node, trail):
        state[node] = 'open'
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 'open':
                return trail[trail.index(nxt):] + [nxt]
            if nxt not in state:
                cycle = visit(nxt, trail + [nxt])
                if cycle:
                    return cycle
        state[node] = 'done'
        return None
    for start in sorted(graph):
        if start not in state:
            cycle = visit(start, [start])
            if cycle:
                return cycle
    return None


def import_graph():
    modules = package_modules()
    return {name: imported_modules(path, name, modules) for name, path in modules.items()}


def test_no_import_cycle_in_the_package():
    graph = import_graph()
    assert 'a_star_mpc_planner.control.mpc.base' in graph['a_star_mpc_planner.control.mpc.mpcc']
    assert find_cycle(graph) is None, ' -> '.join(find_cycle(graph))


def test_cycle_finder_sees_a_function_level_import(tmp_path):
    a, b = tmp_path / 'a.py', tmp_path / 'b.py'
    a.write_text('from . import b\n')
    b.write_text('def f():\n    from .a import x\n    return x\n')
    known = {'p.a', 'p.b'}
    graph = {'p.a': imported_modules(str(a), 'p.a', known),
             'p.b': imported_modules(str(b), 'p.b', known)}
    assert graph == {'p.a': {'p.b'}, 'p.b': {'p.a'}}
    assert find_cycle(graph) == ['p.a', 'p.b', 'p.a']


def test_only_the_registry_knows_both_trackers():
    graph = import_graph()
    both = {'a_star_mpc_planner.control.mpc.mpcc', 'a_star_mpc_planner.control.mpc.tracking'}
    knowing = {name for name, deps in graph.items()
               if name.startswith('a_star_mpc_planner.control.mpc') and both <= deps}
    assert knowing == {'a_star_mpc_planner.control.mpc.registry'}


@pytest.mark.parametrize('name', sorted(package_modules()))
def test_modules_stay_small(name):
    with open(package_modules()[name]) as f:
        lines = sum(1 for _ in f)
    assert lines <= MAX_LINES, f'{name}: {lines} lines (max {MAX_LINES})'
