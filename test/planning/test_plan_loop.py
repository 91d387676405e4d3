"""PlanLoop: the replanner on its own thread, fed the newest inputs."""

import threading

from a_star_mpc_planner.planning.costmap import Costmap
from a_star_mpc_planner.planning.plan_loop import PlanLoop
from a_star_mpc_planner.planning.replanner import Replanner
import numpy as np
import pytest

WAIT_S = 60.0      # a bound for a hung thread only; the events make the test deterministic


class _BlockingReplanner:
    """Records its inputs; the first replan blocks until released, as a long plan would."""

    poll_period_s = 0.05
    status = {'state': 'IDLE', 'skipped_replans': 0}

    def __init__(self):
        self.entered, self.release = threading.Event(), threading.Event()
        self.seen = []
        self.applied = threading.Event()
        self.pending = None

    def on_pose(self, xy):
        self.seen.append(('pose', tuple(xy)))

    def on_obstacles(self, now, points):
        self.seen.append(('obstacles', now, points.copy()))
        self.applied.set()

    def request(self, trigger):
        self.pending = trigger

    def update(self, now):
        if self.pending is None:
            return None
        self.pending = None
        self.entered.set()
        assert self.release.wait(WAIT_S)
        return 'outcome'


def test_inputs_never_wait_for_a_plan_and_the_newest_scan_is_used():
    replanner, outcomes = _BlockingReplanner(), []
    loop = PlanLoop(replanner, outcomes.append)
    loop.start()
    try:
        loop.request('new goal')
        assert replanner.entered.wait(WAIT_S)        # the worker is inside a long plan
        for k in range(50):                          # scans and odometry keep coming
            loop.post('obstacles', (float(k), np.full((3, 2), float(k))))
            loop.post('pose', (float(k), 0.0))
        assert replanner.seen == []                  # nothing applied mid-plan
        replanner.release.set()
        assert replanner.applied.wait(WAIT_S)
    finally:
        loop.stop()
    assert outcomes == ['outcome']
    assert [entry[0] for entry in replanner.seen] == ['pose', 'obstacles']
    assert replanner.seen[0][1] == (49.0, 0.0)
    assert replanner.seen[1][1] == 49.0 and (replanner.seen[1][2] == 49.0).all()


def test_a_step_builds_the_map_on_the_worker_and_reports_the_costmap_first():
    data = np.zeros((60, 100), np.int8)
    events = []
    loop = PlanLoop(Replanner(), lambda outcome: events.append(('outcome', outcome.state)),
                    lambda costmap: events.append(('costmap', costmap.shape)),
                    clock=lambda: 0.0)
    loop.post('map', lambda: Costmap.from_occupancy(data, 0.05, (0.0, 0.0)))
    loop.post('pose', (0.5, 1.5))
    loop.post('goal', (4.5, 1.5))
    assert loop.step().state == 'PLANNED'
    assert events == [('costmap', (60, 100)), ('outcome', 'PLANNED')]
    assert loop.status['plans'] == 1
    loop.post('map', lambda: None)                   # a map that failed to build: ignored
    assert loop.step() is None and loop.status['plans'] == 1
    with pytest.raises(ValueError):
        loop.post('scan', None)


def test_the_costmap_gate_sends_changed_cells_only_and_live_updates_at_most_every_period():
    from a_star_mpc_planner.planning.plan_loop import CostmapSendGate
    gate = CostmapSendGate(min_period_s=5.0)
    cells = np.zeros((4, 4), np.int8)
    assert gate.offer(cells, 0.0, new_map=True)
    assert not gate.offer(cells.copy(), 100.0, new_map=False)     # the same cells: never
    assert not gate.offer(cells.copy(), 100.0, new_map=True)
    live = cells.copy()
    live[1, 1] = 100
    assert gate.offer(live, 100.0, new_map=False)                # changed, period up
    moved = cells.copy()
    moved[2, 2] = 100
    assert not gate.offer(moved, 101.0, new_map=False)           # within the period: held
    assert not gate.pending_due(104.9)
    assert gate.pending_due(105.0)
    assert gate.offer(moved, 105.0, new_map=False)
    assert not gate.pending_due(200.0)                           # sent: nothing held
    other_map = np.full((4, 4), 50, np.int8)
    assert gate.offer(other_map, 105.5, new_map=True)            # a new map: at once
    assert not gate.offer(moved, 106.0, new_map=False)
    assert not gate.offer(other_map, 106.0, new_map=False)       # back to the sent cells:
    assert not gate.pending_due(500.0)                           # nothing held any more
