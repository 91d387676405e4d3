"""
The modules, names and files the docs cite exist, so that a stale path cannot stay.

Checked in docs/*.md and README.md (scripts/, launch/ and config/ for full module names):

- ``a_star_mpc_planner.x.y`` anywhere, and ```x.y.Name``` in backquotes when ``x`` is a
  subpackage: the longest prefix is a module of the package, the rest a name defined in it
  (a top-level class, function, assignment or import; ``Class.method`` too);
- ```file.py:name```: a file of that path defines that name;
- a backquoted path ``dir/file.py`` (or .yaml, .md, ...) is a file of the repository or
  the package, a bare ```file.py``` the name of one of its Python files.

Read with ``ast``, nothing is imported. CHANGELOG.rst is not checked: history names what was.
"""

import ast
import glob
import os
import re

import pytest
from repo_paths import REPO_ROOT

PACKAGE = 'a_star_mpc_planner'
DOCS = sorted(glob.glob(os.path.join(REPO_ROOT, 'docs', '*.md'))) + [
    os.path.join(REPO_ROOT, 'README.md')]
OTHER = sorted(p for folder in ('scripts', 'launch', 'config')
               for p in glob.glob(os.path.join(REPO_ROOT, folder, '*')) if os.path.isfile(p))
FILE_SUFFIXES = ('py', 'yaml', 'md', 'sh', 'xml', 'txt', 'rviz', 'pgm', 'rst', 'cfg')
SKIPPED_DIRS = {'__pycache__', 'build', 'install', 'log', 'demo_output'}


def _repository_files():
    """Return every file's path relative to the repository root (hidden folders skipped)."""
    found = []
    for folder, dirs, files in os.walk(REPO_ROOT):
        dirs[:] = [d for d in dirs if not d.startswith('.') and d not in SKIPPED_DIRS]
        rel = os.path.relpath(folder, REPO_ROOT)
        found += [os.path.normpath(os.path.join(rel, name)) for name in files]
    return found


FILES = _repository_files()
SUBPACKAGES = sorted(name for name in os.listdir(os.path.join(REPO_ROOT, PACKAGE))
                     if os.path.isfile(os.path.join(REPO_ROOT, PACKAGE, name, '__init__.py')))


def _module_file(parts):
    """Return the file of module ``parts`` (a list of names), or None."""
    base = os.path.join(REPO_ROOT, *parts)
    for path in (base + '.py', os.path.join(base, '__init__.py')):
        if os.path.isfile(path):
            return path
    return None


def _binds(node, name):
    """Tell whether a top-level statement ``node`` binds ``name``."""
    if isinstance(node, (ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
        return node.name == name
    if isinstance(node, (ast.Import, ast.ImportFrom)):
        return any((a.asname or a.name.split('.')[0]) == name for a in node.names)
    targets = (node.targets if isinstance(node, ast.Assign)
               else [node.target] if isinstance(node, ast.AnnAssign) else [])
    return any(isinstance(t, ast.Name) and t.id == name for t in targets)


def _defines(path, names):
    """Tell whether the module at ``path`` defines ``names`` (``['Class', 'method']``)."""
    with open(path) as f:
        body = ast.parse(f.read()).body
    for name in names:
        node = next((n for n in body if _binds(n, name)), None)
        if node is None:
            return False
        body = getattr(node, 'body', [])
    return True


def _dotted_problem(dotted):
    """Return why ``a_star_mpc_planner.x.y`` does not resolve, or None."""
    parts = dotted.split('.')
    known = next((k for k in range(len(parts), 1, -1) if _module_file(parts[:k])), None)
    if known is None:
        return 'no such module'
    path = _module_file(parts[:known])
    if parts[known:] and not _defines(path, parts[known:]):
        return (f'{".".join(parts[known:])} is not defined in '
                f'{os.path.relpath(path, REPO_ROOT)}')
    return None


def _backquoted(text):
    return re.findall(r'`([^`\n]+)`', text)


def cited_dotted_names(text, docs=True):
    """Yield the full dotted names of the package that ``text`` cites."""
    for match in re.finditer(r'(?<![\w/.-])%s(?:\.[A-Za-z_]\w*)+' % PACKAGE, text):
        if match.group(0).rsplit('.', 1)[1] not in FILE_SUFFIXES:   # a_star_mpc_planner.rviz
            yield match.group(0)
    if docs:
        pattern = r'(?<![\w/.])((?:%s)(?:\.[A-Za-z_]\w*)+)' % '|'.join(SUBPACKAGES)
        for token in _backquoted(text):
            for match in re.finditer(pattern, token):
                yield f'{PACKAGE}.{match.group(1)}'


def file_problems(text):
    """Yield (citation, why) for each cited file, or file and name, that does not exist."""
    suffixes = '|'.join(FILE_SUFFIXES)
    for token in _backquoted(text):
        for match in re.finditer(r'(?<![\w/.])([\w/]+\.py):([A-Za-z_]\w*(?:\.\w+)*)', token):
            files = [os.path.join(REPO_ROOT, p) for p in FILES
                     if ('/' + p).endswith('/' + match.group(1))]
            if not any(_defines(p, match.group(2).split('.')) for p in files):
                yield match.group(0), 'no such file defining that name'
        for match in re.finditer(r'(?<![\w/.~$<-])(\w[\w.-]*(?:/[\w.-]+)+\.(?:%s))\b' % suffixes,
                                 token):
            if not any(('/' + p).endswith('/' + match.group(1)) for p in FILES):
                yield match.group(1), 'no such file'
        for match in re.finditer(r'(?<![\w/.~$<-])(\w[\w.-]*\.py)\b(?!:)', token):
            if not any(os.path.basename(p) == match.group(1) for p in FILES):
                yield match.group(1), 'no Python file of that name'


def _problems(path, docs=True):
    with open(path) as f:
        text = f.read()
    found = [(name, why) for name in sorted(set(cited_dotted_names(text, docs)))
             for why in [_dotted_problem(name)] if why]
    return found + (sorted(set(file_problems(text))) if docs else [])


@pytest.mark.parametrize('path', DOCS, ids=os.path.basename)
def test_every_module_name_and_file_the_docs_cite_exists(path):
    assert _problems(path) == []


@pytest.mark.parametrize('path', OTHER, ids=os.path.basename)
def test_every_module_the_scripts_launch_and_config_files_name_exists(path):
    assert _problems(path, docs=False) == []


def test_the_check_catches_a_stale_module_a_missing_name_and_a_missing_file():
    text = ('`python -m a_star_mpc_planner.controllers.precompile`, '
            '`control.mpc.precompile.no_such_function`, `people.PeopleMonitor` '
            '(`perception.yielding.PeopleMonitor`, `perception.people.PeopleTracks`), '
            '`stagewise_nlp.py:shift_stagewise`, '
            '`casadi_nlp.py:shift_stagewise`, `simulation/no_such_module.py`, '
            '`control/mpc/precompile.py`, `stagewise_nlp.py`')
    names = sorted(set(cited_dotted_names(text)))
    assert {n: _dotted_problem(n) for n in names} == {
        'a_star_mpc_planner.controllers.precompile': 'no such module',
        'a_star_mpc_planner.control.mpc.precompile.no_such_function':
            'no_such_function is not defined in a_star_mpc_planner/control/mpc/precompile.py',
        'a_star_mpc_planner.perception.people.PeopleTracks': None,
        'a_star_mpc_planner.perception.yielding.PeopleMonitor':
            'yielding.PeopleMonitor is not defined in a_star_mpc_planner/perception/__init__.py'}
    assert sorted(set(file_problems(text))) == [
        ('simulation/no_such_module.py', 'no such file'),
        ('stagewise_nlp.py', 'no Python file of that name'),
        ('stagewise_nlp.py:shift_stagewise', 'no such file defining that name')]
