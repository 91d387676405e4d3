# Copyright 2026 a_star_mpc_planner maintainers
#
# Licensed under the Apache License, Version 2.0 (the "License").
from ament_pep257.main import main
import pytest
from ros_test_utils import LINTED_PATHS


@pytest.mark.linter
@pytest.mark.pep257
def test_pep257():
    rc = main(argv=LINTED_PATHS)
    assert rc == 0, 'Found code style errors / warnings'
