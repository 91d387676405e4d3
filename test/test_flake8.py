# Copyright 2026 a_star_mpc_planner maintainers
#
# Licensed under the Apache License, Version 2.0 (the "License").
import configparser
import os

import ament_flake8
from ament_flake8.main import main_with_errors
import pytest
from ros_test_utils import LINTED_PATHS


def _serial_ament_config(tmp_path):
    """
    Return ament's flake8 config with ``jobs = 1``.

    flake8 forks worker processes by default; forking a pytest process that has
    already run DDS and numba threads can crash the child, so check serially.
    """
    config = configparser.ConfigParser()
    config.read(os.path.join(os.path.dirname(ament_flake8.__file__),
                             'configuration', 'ament_flake8.ini'))
    config['flake8']['jobs'] = '1'
    path = tmp_path / 'flake8.ini'
    with open(path, 'w') as f:
        config.write(f)
    return str(path)


@pytest.mark.flake8
@pytest.mark.linter
def test_flake8(tmp_path):
    argv = ['--config', _serial_ament_config(tmp_path), *LINTED_PATHS]
    rc, errors = main_with_errors(argv=argv)
    assert rc == 0, \
        'Found %d code style errors / warnings:\n' % len(errors) + \
        '\n'.join(errors)
