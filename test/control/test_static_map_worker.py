"""
The static map is processed off the control path (static_map_worker.py).

A map callback returns before its mask is built, the cycle runs while the build is held,
the newest grid wins, a margin change rebuilds it, and a failed build is reported.
"""

from dataclasses import replace
import threading

import numpy as np
import pytest

from a_star_mpc_planner.control import static_map_worker
from a_star_mpc_planner.control.static_map_worker import StaticMapWorker
from a_star_mpc_planner.perception.moving_obstacles import MovingObstacleConfig
from a_star_mpc_planner.perception.static_mask import StaticMapMask

from test_navigator import feed, make_navigator     # noqa: F401 (the controller double)


class HeldMask(StaticMapMask):
    """A mask whose build waits for :attr:`release` (a slow distance transform)."""

    release = threading.Event()
    started = threading.Event()

    def __init__(self, *args, **kwargs):
        HeldMask.started.set()
        assert HeldMask.release.wait(30.0), 'never released'
        super().__init__(*args, **kwargs)


@pytest.fixture
def held(monkeypatch):
    HeldMask.release.clear()
    HeldMask.started.clear()
    monkeypatch.setattr(static_map_worker, 'StaticMapMask', HeldMask)
    yield HeldMask
    HeldMask.release.set()


def wall_grid():
    grid = np.zeros((40, 40), dtype=bool)
    grid[20, :] = True                                     # a wall at y = 1.0 (0.05 m cells)
    return grid


def test_the_map_callback_returns_and_the_cycle_runs_while_the_mask_is_built(held):
    nav, built = make_navigator()
    nav.on_static_map(wall_grid(), (0.0, 0.0), 0.05)       # returns: the build is held
    assert held.started.wait(30.0)
    for k in range(3):                                     # the cycle needs the lock
        feed(nav, 0.1 * k)
        out = nav.cycle(0.1 * k)
        assert out.state.value == 'NAVIGATING' and out.diagnostics['static_map'] == 'building'
    assert nav._people.static_map is None                  # not in use before it is built
    held.release.set()
    assert nav.wait_static_map(30.0)
    assert nav._people._mask(np.array([[1.0, 1.02]]))[0]
    feed(nav, 0.5)
    assert nav.cycle(0.5).diagnostics['static_map'] == 'ready 40x40'


def test_the_newest_grid_wins_and_a_malformed_one_is_refused(held):
    installed = []
    worker = StaticMapWorker(lambda mask, request: installed.append(request) or request[3])
    worker.submit(np.zeros((4, 4), bool), (0.0, 0.0), 0.1, 0.15)
    assert held.started.wait(30.0)                         # the first is being built
    worker.submit(np.zeros((5, 5), bool), (0.0, 0.0), 0.1, 0.15)   # waits ...
    worker.submit(np.zeros((6, 6), bool), (0.0, 0.0), 0.1, 0.15)   # ... and is replaced
    held.release.set()
    assert worker.wait(30.0)
    assert [r[0].shape for r in installed] == [(4, 4), (6, 6)]
    assert worker.status == 'ready 6x6'
    with pytest.raises(ValueError):
        worker.submit(np.zeros(5, bool), (0.0, 0.0), 0.1, 0.15)
    with pytest.raises(ValueError):
        worker.submit(np.zeros((5, 5), bool), (0.0, 0.0), float('nan'), 0.15)


def test_a_failed_build_is_reported_and_the_worker_goes_on():
    calls = []

    def install(mask, request):
        calls.append(request)
        if len(calls) == 1:
            raise RuntimeError('disk full')
        return request[3]
    worker = StaticMapWorker(install)
    worker.submit(np.zeros((4, 4), bool), (0.0, 0.0), 0.1, 0.15)
    assert worker.wait(30.0) and worker.status == 'failed: RuntimeError: disk full'
    worker.submit(np.zeros((4, 4), bool), (0.0, 0.0), 0.1, 0.15)
    assert worker.wait(30.0) and worker.status == 'ready 4x4'


def test_a_new_static_margin_rebuilds_the_mask_off_the_caller_thread():
    nav = make_navigator()[0]
    nav.on_static_map(wall_grid(), (0.0, 0.0), 0.05)
    assert nav.wait_static_map(30.0)
    assert not nav._people._mask(np.array([[1.0, 1.25]]))[0]
    nav.set_node_config(replace(nav.config, moving=MovingObstacleConfig(static_margin_m=0.3)))
    assert nav.wait_static_map(30.0)
    assert nav._people._mask(np.array([[1.0, 1.25]]))[0]
