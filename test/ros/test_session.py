"""
A user's session, from start-up to Ctrl-C (issue 24), with the nodes as processes over DDS.

- Clean exits: every node exits 0 with no traceback on one SIGINT, two SIGINTs 50 ms apart
  (a terminal's Ctrl-C under ``ros2 launch``), SIGTERM, and a burst of both 0-2 ms apart;
  mpc_node's zero command goes out. The signal handler runs inside itself at every one of
  its bytecodes without blocking (issue 31: it took a lock a second signal then waited on).
  A node whose teardown hangs prints its stacks and exits 1 after ``TEARDOWN_S``; mpc_node
  sends its zero command first.
- One goal owner: a goal sent while a_star_node is still starting (held in its kernels'
  compile) is acted on; a_star_node killed and restarted mid-run, the stack goes on to the goal.
"""

import os
import random
import signal
import subprocess
import sys
import threading
import time

from geometry_msgs.msg import PoseStamped, Twist
from machine_speed import scaled
from nav_msgs.msg import Odometry, Path
import pytest
import rclpy
from rclpy.qos import DurabilityPolicy, qos_profile_sensor_data, QoSProfile, ReliabilityPolicy
from ros_test_utils import DEFAULT_PARAMS, node_process, ros_context, spin_until
from std_msgs.msg import Header, String

from a_star_mpc_planner.ros.a_star_node import AStarNode
from a_star_mpc_planner.ros.messages import quaternion_from_yaw
from a_star_mpc_planner.ros.node_main import TEARDOWN_S

pytestmark = pytest.mark.ros      # rclpy / DDS: deselect with -m 'not ros'

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
START_S = 60.0            # a node's start-up (mpc_node builds both controllers) and discovery
WORLD = 'open_room'       # start (1, 1), goal (7, 5): a short run
GOAL = (7.0, 5.0)

SIGNALS = {
    'sigint': [signal.SIGINT],
    'two_sigints_50ms_apart': [signal.SIGINT, signal.SIGINT],
    'sigterm': [signal.SIGTERM],
    'burst': [signal.SIGINT, signal.SIGTERM] * 10,
}
BURST_GAP_S = 0.002         # the burst's signals come 0 to this apart


class _Observer:
    """The test's side: sends goals, records commands, states and the accepted goal."""

    def __init__(self, context, executor):
        self.node = rclpy.create_node('session_observer', context=context)
        executor.add_node(self.node)
        self.executor = executor
        self.cmds, self.nav_states, self.planner_states = [], [], []
        self.accepted, self.paths, self.odom = [], [], []
        n = self.node
        self.goal_pub = n.create_publisher(PoseStamped, 'goal_pose', 10)   # as `topic pub`
        n.create_subscription(Twist, 'mpc/cmd_vel',
                              lambda m: self.cmds.append((time.monotonic(), m)), 10)
        n.create_subscription(String, 'navigation/state',
                              lambda m: self.nav_states.append(m.data), 10)
        n.create_subscription(String, 'a_star/state',
                              lambda m: self.planner_states.append(m.data), 10)
        n.create_subscription(PoseStamped, 'a_star/goal', self.accepted.append, LATCHED)
        n.create_subscription(Path, 'a_star/path', self.paths.append, 10)
        n.create_subscription(Odometry, 'odom', self.odom.append, qos_profile_sensor_data)

    def until(self, predicate, timeout_s):
        return spin_until(self.executor, predicate, timeout_s)

    def send_goal(self, x, y):
        goal = PoseStamped(header=Header(frame_id='map',
                                         stamp=self.node.get_clock().now().to_msg()))
        goal.pose.position.x, goal.pose.position.y = float(x), float(y)
        goal.pose.orientation = quaternion_from_yaw(0.0)
        self.goal_pub.publish(goal)

    def cmds_since(self, t):
        return [m for s, m in self.cmds if s > t]


@pytest.fixture
def observer():
    with ros_context() as (context, executor):
        yield _Observer(context, executor)


def _ready(observer, module):
    """Wait until ``module``'s node acts: its output topic is flowing."""
    seen = {'mpc_node': lambda: observer.cmds, 'a_star_node': lambda: observer.planner_states,
            'sim_node': lambda: observer.odom}[module]
    return observer.until(seen, START_S)


def _send_burst(pid, signals, rng):
    """Send ``signals`` to ``pid`` 0 to ``BURST_GAP_S`` apart (a process gone ends it)."""
    for signum in signals:
        try:
            os.kill(pid, signum)
        except ProcessLookupError:
            return
        time.sleep(rng.uniform(0.0, BURST_GAP_S))


def _stop(proc, observer, case):
    signals = SIGNALS[case]
    if case == 'burst':
        rng = random.Random()
        time.sleep(rng.uniform(0.0, 0.2))             # at a random moment of the spin
        _send_burst(proc.pid, signals, rng)
    for i, signum in enumerate(signals if case != 'burst' else ()):
        if i:
            time.sleep(0.05)       # the second Ctrl-C of ros2 launch, 50 ms after the first
        proc.send_signal(signum)
    return observer.until(lambda: proc.poll() is not None, 20.0)


@pytest.mark.parametrize('module', ['mpc_node', 'a_star_node', 'sim_node'])
@pytest.mark.parametrize('case', sorted(SIGNALS))
def test_every_node_exits_zero_without_a_traceback(observer, module, case):
    args = ('-p', f'world:={WORLD}') if module == 'sim_node' else ()
    # a fatal signal makes Python print every thread's stack (faulthandler): a node that
    # hangs on its way out says where
    with node_process(module, *args, env={'PYTHONFAULTHANDLER': '1'}) as proc:
        assert _ready(observer, module), f'{module} never started: {proc.read_output()}'
        t0 = time.monotonic()
        if not _stop(proc, observer, case):
            proc.send_signal(signal.SIGABRT)
            observer.until(lambda: proc.poll() is not None, 10.0)
            pytest.fail(f'{module} did not exit on {case}; where it was:\n'
                        f'{proc.read_output()}')
    assert proc.returncode == 0, proc.output
    assert 'Traceback' not in proc.output, proc.output
    if module == 'mpc_node':          # the final zero, received after the signal
        assert observer.until(lambda: observer.cmds_since(t0), 5.0), proc.output
        last = observer.cmds_since(t0)[-1]
        assert (last.linear.x, last.linear.y, last.angular.z) == (0.0, 0.0, 0.0)
        assert 'shut down: zero command sent' in proc.output


STUCK_NODE = """
import time
from rclpy.node import Node
from a_star_mpc_planner.ros.node_main import run_node

class Stuck(Node):
    def __init__(self):
        super().__init__('stuck')
        print('built', flush=True)

    def destroy_node(self):
        time.sleep(3600)           # a teardown that never ends

run_node('stuck', Stuck)
"""


def test_a_node_whose_teardown_hangs_says_where_and_exits(tmp_path):
    log = tmp_path / 'stuck.log'
    with open(log, 'w') as out:
        proc = subprocess.Popen([sys.executable, '-c', STUCK_NODE], stdout=out,
                                stderr=subprocess.STDOUT)
    try:
        deadline = time.monotonic() + scaled(START_S)
        while 'built' not in log.read_text() and time.monotonic() < deadline:
            time.sleep(0.05)
        assert 'built' in log.read_text(), log.read_text()
        started = time.monotonic()
        proc.send_signal(signal.SIGINT)
        time.sleep(0.8 * TEARDOWN_S)      # a later signal (launch's SIGTERM) does not re-arm it
        proc.send_signal(signal.SIGTERM)
        returncode = proc.wait(scaled(TEARDOWN_S + 10.0))
    finally:
        proc.kill()
        proc.wait()
    took = time.monotonic() - started
    assert TEARDOWN_S <= took < 1.7 * TEARDOWN_S, took     # re-armed: 1.8 x TEARDOWN_S
    assert returncode == 1
    assert 'in destroy_node' in log.read_text(), log.read_text()    # the stuck thread's stack


REENTRANT_PROBE = """
import signal
import sys
from rclpy.node import Node
from a_star_mpc_planner.ros.node_main import run_node


class Probe(Node):
    # A node whose first timer callback runs the installed SIGINT handler, nested.

    def __init__(self):
        super().__init__('reentrant_probe')
        self.timer = self.create_timer(0.01, self.fire)

    def fire(self):
        # On the main thread, inside the spin, as a real signal's handler runs. While the
        # handler runs, a second handler call at each of its bytecodes (and of what it
        # calls): exactly where Python can run a signal that arrives then.
        self.timer.cancel()
        handler, nested = signal.getsignal(signal.SIGINT), []

        def tracer(frame, event, arg):
            frame.f_trace_opcodes = True
            if event == 'opcode':
                nested.append(frame.f_code.co_name)
                handler(signal.SIGTERM, frame)
            return tracer
        sys.settrace(tracer)
        try:
            handler(signal.SIGINT, None)
        finally:
            sys.settrace(None)
        print(f'handler re-entered at {len(nested)} bytecodes', flush=True)

    def stop(self):
        print('stop ran', flush=True)


run_node('reentrant_probe', Probe)
"""

BUSY_PROBE = """
from rclpy.node import Node
from a_star_mpc_planner.ros.node_main import run_node


class Busy(Node):
    # Keeps the main thread in Python bytecode (a 1 kHz timer), where signals land.

    def __init__(self):
        super().__init__('busy_probe')
        self.ticks = 0
        self.create_timer(0.001, self.tick)

    def tick(self):
        self.ticks += 1
        if self.ticks == 50:
            print('spinning', flush=True)
        sum(range(200))

    def stop(self):
        print('stop ran', flush=True)


run_node('busy_probe', Busy)
"""


def _start_script(source, log, *argv):
    with open(log, 'w') as out:
        return subprocess.Popen([sys.executable, '-c', source, *argv], stdout=out,
                                stderr=subprocess.STDOUT)


def _exit_code(proc, timeout_s):
    """Wait up to ``timeout_s`` (scaled) for ``proc``; its exit code, None if it hung (killed)."""
    try:
        return proc.wait(scaled(timeout_s))
    except subprocess.TimeoutExpired:
        return None
    finally:
        proc.kill()
        proc.wait()


def _wait_for_text(log, text, timeout_s):
    deadline = time.monotonic() + scaled(timeout_s)
    while text not in log.read_text() and time.monotonic() < deadline:
        time.sleep(0.02)
    return text in log.read_text()


def test_the_signal_handler_runs_inside_itself_at_every_bytecode_without_blocking(tmp_path):
    # the deadlock of issue 31: the handler took threading.Event's lock; a second signal
    # between two of its bytecodes ran the handler again on the same thread, which waited
    # for that lock forever (no zero command; the teardown watchdog's exit 1, 10 s later)
    log = tmp_path / 'reentrant.log'
    returncode = _exit_code(_start_script(REENTRANT_PROBE, log), START_S)
    output = log.read_text()
    assert 'handler re-entered at' in output, output
    assert int(output.split('handler re-entered at ')[1].split()[0]) > 0, output
    assert returncode == 0, output
    assert 'stop ran' in output, output


def test_bursts_of_signals_at_random_moments_end_every_run_cleanly(tmp_path):
    rng = random.Random()
    for run in range(20):
        log = tmp_path / f'burst_{run}.log'
        proc = _start_script(BUSY_PROBE, log)
        if not _wait_for_text(log, 'spinning', START_S):
            _exit_code(proc, 0.0)
            pytest.fail(f'run {run}: the probe never spun\n{log.read_text()}')
        time.sleep(rng.uniform(0.0, 0.05))
        started = time.monotonic()
        _send_burst(proc.pid, SIGNALS['burst'], rng)
        returncode = _exit_code(proc, TEARDOWN_S + 5.0)
        output = log.read_text()
        assert returncode == 0, f'run {run}: exit {returncode}\n{output}'
        assert 'stop ran' in output and 'Traceback' not in output, f'run {run}\n{output}'
        assert time.monotonic() - started < scaled(TEARDOWN_S), f'run {run}\n{output}'


HUNG_MPC_NODE = """
import threading
from a_star_mpc_planner.ros.mpc_node import MPCNode
from a_star_mpc_planner.ros.node_main import run_node


class Hung(MPCNode):
    # mpc_node whose stop finds its publish lock held for good (a stuck thread)

    def stop(self):
        held = threading.Event()
        threading.Thread(target=self._hold, args=(held,), daemon=True).start()
        held.wait()
        print('publish lock held', flush=True)
        super().stop()

    def _hold(self, held):
        self._publish_lock.acquire()
        held.set()


run_node('mpc_node', Hung)
"""


def test_mpc_node_whose_teardown_hangs_still_sends_its_zero(observer, tmp_path):
    log = tmp_path / 'hung_mpc.log'
    proc = _start_script(HUNG_MPC_NODE, log, '--ros-args', '--params-file', DEFAULT_PARAMS)
    try:
        assert observer.until(lambda: observer.cmds, START_S), log.read_text()
        proc.send_signal(signal.SIGINT)
        assert observer.until(lambda: 'publish lock held' in log.read_text(), 20.0)
        held_at = time.monotonic()       # no cycle can publish its output from here on
        assert observer.until(lambda: proc.poll() is not None, TEARDOWN_S + 10.0), \
            log.read_text()
    finally:
        proc.kill()
        proc.wait()
    output = log.read_text()
    assert proc.returncode == 1, output
    assert 'emergency stop: zero command sent' in output, output
    assert observer.until(lambda: observer.cmds_since(held_at), 5.0), output
    last = observer.cmds_since(held_at)[-1]
    assert (last.linear.x, last.linear.y, last.angular.z) == (0.0, 0.0, 0.0)


class _HeldAStarNode(AStarNode):
    """a_star_node whose start-up (the kernels' compile) waits until the test releases it."""

    def __init__(self, release: threading.Event, **kwargs):
        self._release = release
        super().__init__(**kwargs)

    def configure_node(self):
        self._release.wait(scaled(START_S))
        super().configure_node()


def test_a_goal_sent_while_a_star_node_starts_is_acted_on(observer):
    # a_star_node is held in its start-up, where a cold numba cache keeps it for seconds,
    # until the goal is out: no race between its compile and the test's discovery of it
    release, built = threading.Event(), []
    start = threading.Thread(target=lambda: built.append(_HeldAStarNode(
        release, context=observer.node.context,
        cli_args=['--ros-args', '--params-file', DEFAULT_PARAMS])))
    with node_process('sim_node', '-p', f'world:={WORLD}') as sim:
        start.start()
        try:
            assert observer.until(lambda: observer.goal_pub.get_subscription_count() > 0,
                                  START_S), 'a_star_node never subscribed to goal_pose'
            observer.send_goal(*GOAL)         # once, reliable and volatile: `topic pub --once`
            assert start.is_alive() and not built, 'a_star_node ready before the goal'
        finally:
            release.set()
            start.join(scaled(START_S))
        assert built, 'a_star_node failed to start (or took over its start-up bound)'
        observer.executor.add_node(built[0])  # it spins from here on: "ready"
        assert observer.until(lambda: observer.odom, START_S), sim.read_output()
        assert observer.until(lambda: observer.accepted and observer.paths
                              and len(observer.paths[-1].poses) > 1, START_S)
        end = observer.paths[-1].poses[-1].pose.position
        assert abs(end.x - GOAL[0]) < 0.35 and abs(end.y - GOAL[1]) < 0.35
        accepted = observer.accepted[-1]
        assert accepted.header.frame_id == 'map'
        assert (accepted.pose.position.x, accepted.pose.position.y) == GOAL


def test_a_star_node_killed_and_restarted_mid_run_the_stack_goes_on(observer):
    with node_process('sim_node', '-p', f'world:={WORLD}'), node_process('mpc_node') as mpc:
        with node_process('a_star_node') as planner:
            assert _ready(observer, 'a_star_node'), planner.read_output()
            assert _ready(observer, 'mpc_node'), mpc.read_output()
            observer.send_goal(*GOAL)
            assert observer.until(lambda: 'NAVIGATING' in observer.nav_states, START_S), \
                (observer.nav_states[-3:], mpc.read_output())
            planner.kill()                    # SIGKILL: no clean-up of any kind
            planner.wait()
        observer.nav_states.clear()
        with node_process('a_star_node') as planner:
            assert observer.until(lambda: 'GOAL_REACHED' in observer.nav_states, START_S), \
                (observer.nav_states[-3:], planner.read_output(), mpc.read_output())
            assert 'goal restored from' in planner.read_output()
            assert planner.poll() is None
    assert 'Traceback' not in mpc.output


def test_mpc_node_restarted_mid_run_takes_the_latched_goal(observer):
    with node_process('sim_node', '-p', f'world:={WORLD}'), \
            node_process('a_star_node') as planner:
        with node_process('mpc_node') as mpc:
            assert _ready(observer, 'a_star_node'), planner.read_output()
            assert _ready(observer, 'mpc_node'), mpc.read_output()
            observer.send_goal(*GOAL)
            assert observer.until(lambda: 'NAVIGATING' in observer.nav_states, START_S), \
                (observer.nav_states[-3:], mpc.read_output())
            mpc.send_signal(signal.SIGTERM)
            assert observer.until(lambda: mpc.poll() is not None, 20.0)
        observer.nav_states.clear()
        with node_process('mpc_node') as mpc:
            assert observer.until(lambda: 'GOAL_REACHED' in observer.nav_states, START_S), \
                (observer.nav_states[-3:], mpc.read_output(), planner.read_output())
    assert 'Traceback' not in mpc.output
