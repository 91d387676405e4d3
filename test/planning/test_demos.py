"""The planning modules' main() demos run (non-interactive plots, small maps)."""

import matplotlib
import pytest

matplotlib.use('Agg')

from a_star_mpc_planner.planning import a_star, costmap  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402


@pytest.mark.parametrize('module', [costmap, a_star], ids=['costmap', 'a_star'])
def test_main_demo_runs_and_draws(module, capsys):
    plt.close('all')
    module.main()
    assert plt.get_fignums(), 'main() drew nothing'
    plt.close('all')
    if module is a_star:
        assert 'success=True' in capsys.readouterr().out
