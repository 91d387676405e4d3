"""The package metadata agrees with the code: dependencies, entry points, installed files."""

import ast
import importlib
import os
import re
import xml.etree.ElementTree as ET

from ros_test_utils import PACKAGE_DIR

SOURCE_DIR = os.path.join(PACKAGE_DIR, 'a_star_mpc_planner')


def _setup_py():
    with open(os.path.join(PACKAGE_DIR, 'setup.py')) as f:
        return f.read()


def _imported_top_level_modules():
    found = set()
    for name in os.listdir(SOURCE_DIR):
        if name.endswith('.py'):
            with open(os.path.join(SOURCE_DIR, name)) as f:
                tree = ast.parse(f.read())
            for node in ast.walk(tree):
                if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                    found.add(node.module.split('.')[0])
                elif isinstance(node, ast.Import):
                    found.update(alias.name.split('.')[0] for alias in node.names)
    return found


def test_every_ros_interface_package_imported_is_a_package_xml_dependency():
    root = ET.parse(os.path.join(PACKAGE_DIR, 'package.xml')).getroot()
    assert root.get('format') == '3'
    depends = {e.text for tag in ('depend', 'exec_depend') for e in root.iter(tag)}
    ros_imports = {m for m in _imported_top_level_modules()
                   if m == 'rclpy' or m.endswith('_msgs') or m == 'rcl_interfaces'}
    assert 'rclpy' in ros_imports
    assert ros_imports <= depends, f'missing from package.xml: {ros_imports - depends}'


def test_console_scripts_resolve_to_a_main_function():
    scripts = re.findall(r"'(\w+) = (a_star_mpc_planner\.\w+):(\w+)'", _setup_py())
    assert {name for name, _, _ in scripts} >= {'mpc_node'}
    for name, module, func in scripts:
        if not os.path.exists(os.path.join(PACKAGE_DIR, *module.split('.')) + '.py'):
            raise AssertionError(f'console script {name}: module {module} does not exist')
        assert callable(getattr(importlib.import_module(module), func)), name


def test_setup_py_uses_extras_require_not_tests_require():
    # setuptools >= 72 drops tests_require, and colcon then silently runs 0 tests.
    text = _setup_py()
    assert 'tests_require' not in text and 'extras_require' in text
