"""
The navigator's threading model (control/navigator.py; docs/DEVELOPING.md draws it).

What may wait on what: the e-stop and the watchdog's stop must never wait on perception
(an obstacle scan being taken in, under the input lock), on a solve or on a controller
rebuild; the inputs never wait on a solve or a rebuild.
"""

from dataclasses import replace
import threading

from machine_speed import scaled
import numpy as np

from a_star_mpc_planner.perception.people import PeopleTracks
from test_navigator import feed, make_navigator, ScriptedTracker

PROMPT_S = 2.0          # a call that does not wait returns well within this (scaled)


def _returns_promptly(call):
    """Run ``call`` on its own thread; return (whether it returned in time, its result)."""
    result = []
    thread = threading.Thread(target=lambda: result.append(call()), daemon=True)
    thread.start()
    thread.join(scaled(PROMPT_S))
    return not thread.is_alive(), (result[0] if result else None)


class _Held:
    """A gate a stage waits at, as a slow one would, until the test opens it."""

    def __init__(self):
        self.entered, self.release = threading.Event(), threading.Event()

    def wait(self):
        self.entered.set()
        assert self.release.wait(scaled(30.0)), 'the test never released the stage'


def test_the_estop_and_the_watchdog_never_wait_on_perception(monkeypatch):
    nav, _ = make_navigator()
    feed(nav, 0.0)
    gate = _Held()
    taken_in = PeopleTracks.on_points

    def slow_on_points(self, *args, **kwargs):        # a dense cloud's clustering
        gate.wait()
        return taken_in(self, *args, **kwargs)
    monkeypatch.setattr(PeopleTracks, 'on_points', slow_on_points)
    scan = threading.Thread(target=nav.on_obstacles,
                            args=(0.05, np.array([[2.0, 1.0]]), 'map'), daemon=True)
    scan.start()
    try:
        assert gate.entered.wait(scaled(PROMPT_S)), 'the scan never reached the tracks'
        done, generation = _returns_promptly(lambda: nav.generation)
        assert done, 'reading the stop generation waited on perception'
        done, changed = _returns_promptly(lambda: nav.on_estop(True))
        assert done and changed, 'the e-stop waited on perception'
        assert _returns_promptly(lambda: nav.check_stops(0.05))[0], \
            'the heartbeat check waited on perception'
        done, out = _returns_promptly(lambda: nav.stall_output('watchdog: late'))
        assert done and not out.command.any(), 'the watchdog waited on perception'
        assert _returns_promptly(lambda: nav.generation)[1] > generation
    finally:
        gate.release.set()
        scan.join(scaled(PROMPT_S))
    out = nav.cycle(0.1)
    assert out.reason == 'e-stop active: mpc/estop' and not out.command.any()


class _SlowTracker(ScriptedTracker):
    """A controller whose solve, and whose rebuild, wait at gates."""

    solve_gate = rebuild_gate = None

    def solve(self, *args, **kwargs):
        if self.solve_gate is not None:
            self.solve_gate.wait()
        return super().solve(*args, **kwargs)

    def update_config(self, config):
        if config.N != self.config.N and self.rebuild_gate is not None:
            self.rebuild_gate.wait()
        return super().update_config(config)


def test_inputs_the_estop_and_the_watchdog_never_wait_on_a_solve():
    nav, built = make_navigator(tracker=_SlowTracker)
    feed(nav, 0.0)
    nav.controller()                          # built before its solve is held
    gate = built['contouring'].solve_gate = _Held()
    cycle = threading.Thread(target=nav.cycle, args=(0.0,), daemon=True)
    cycle.start()
    try:
        assert gate.entered.wait(scaled(PROMPT_S)), 'the cycle never reached the solve'
        for name, call in (('odometry', lambda: feed(nav, 0.05)),
                           ('obstacles', lambda: nav.on_obstacles(0.05, np.zeros((0, 2)),
                                                                  'map')),
                           ('e-stop', lambda: nav.on_estop(True)),
                           ('heartbeat check', lambda: nav.check_stops(0.05)),
                           ('watchdog', lambda: nav.stall_output('watchdog: late')),
                           ('cancel', nav.cancel_goal)):
            assert _returns_promptly(call)[0], f'{name} waited on the solve'
    finally:
        gate.release.set()
        cycle.join(scaled(PROMPT_S))


def test_the_watchdog_never_waits_on_a_rebuild_and_names_it():
    nav, built = make_navigator(tracker=_SlowTracker)
    feed(nav, 0.0)
    nav.cycle(0.0)
    config = nav.controller().config
    gate = built['contouring'].rebuild_gate = _Held()
    nav.set_controller_config('contouring', replace(config, N=config.N + 5))
    assert nav.cycle(0.1).reason.startswith('rebuilding the controller NLP')   # announced
    cycle = threading.Thread(target=nav.cycle, args=(0.2,), daemon=True)
    cycle.start()
    try:
        assert gate.entered.wait(scaled(PROMPT_S)), 'the cycle never started the rebuild'
        done, out = _returns_promptly(lambda: nav.stall_output('watchdog: late'))
        assert done, 'the watchdog waited on the rebuild'
        assert out.reason == 'watchdog: late (rebuilding the controller NLP)'
        assert _returns_promptly(lambda: nav.on_estop(True))[0], 'the e-stop waited on it'
        assert _returns_promptly(lambda: feed(nav, 0.25))[0], 'an input waited on it'
    finally:
        gate.release.set()
        cycle.join(scaled(PROMPT_S))


def test_with_the_perception_thread_nothing_waits_on_a_scan(monkeypatch):
    gate = _Held()
    taken_in = PeopleTracks.on_points

    def slow_on_points(self, *args, **kwargs):        # a dense cloud's clustering
        gate.wait()
        return taken_in(self, *args, **kwargs)
    monkeypatch.setattr(PeopleTracks, 'on_points', slow_on_points)
    nav, _ = make_navigator(perception_thread=True)
    feed(nav, 0.0)
    try:
        done, warning = _returns_promptly(
            lambda: nav.on_obstacles(0.05, np.array([[2.0, 1.0]]), 'map'))
        assert done and warning is None, 'the scan was taken in on the caller\'s thread'
        assert gate.entered.wait(scaled(PROMPT_S)), 'the perception thread never took it'
        for name, call in (('odometry', lambda: feed(nav, 0.1)),
                           ('cycle', lambda: nav.cycle(0.1)),
                           ('ages', lambda: nav.input_ages(0.1, 0.0, 0.0)),
                           ('another scan', lambda: nav.on_obstacles(
                               0.15, np.array([[2.0, 1.1]]), 'map')),
                           ('a third scan', lambda: nav.on_obstacles(
                               0.2, np.array([[2.0, 1.2]]), 'map')),
                           ('e-stop', lambda: nav.on_estop(True)),
                           ('watchdog', lambda: nav.stall_output('watchdog: late'))):
            assert _returns_promptly(call)[0], f'{name} waited on the scan being tracked'
    finally:
        gate.release.set()
    assert nav.wait_perception(scaled(PROMPT_S))
    diagnostics = nav.cycle(0.3).diagnostics
    assert diagnostics['perception_replaced'] == '1'     # the second scan never waited in vain
    assert diagnostics['perception_waiting'] == '0'
