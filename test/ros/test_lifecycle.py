"""
The managed nodes (mpc_lifecycle_node, a_star_lifecycle_node), over DDS.

They are driven as ``ros2 lifecycle`` drives them: through the ``lifecycle_msgs`` services
``<node>/change_state`` and ``<node>/get_state``.
"""

import signal
import time

from geometry_msgs.msg import PoseStamped, Twist
from lifecycle_msgs.msg import State, Transition
from lifecycle_msgs.srv import ChangeState, GetState
from nav_msgs.msg import Path
import pytest
import rclpy
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from machine_speed import scaled
from ros_test_utils import node_process, ros_context, spin_for, spin_until
from std_msgs.msg import Header, String

pytestmark = pytest.mark.ros      # rclpy / DDS: deselect with -m 'not ros'

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
START_S = 60.0            # start-up, a transition that builds the solvers, and discovery


ATTEMPT_S = 5.0           # one service call's wait before it is taken as lost
# The state each transition ends in, when it succeeds.
TARGET = {Transition.TRANSITION_CONFIGURE: State.PRIMARY_STATE_INACTIVE,
          Transition.TRANSITION_ACTIVATE: State.PRIMARY_STATE_ACTIVE,
          Transition.TRANSITION_DEACTIVATE: State.PRIMARY_STATE_INACTIVE,
          Transition.TRANSITION_CLEANUP: State.PRIMARY_STATE_UNCONFIGURED,
          Transition.TRANSITION_ACTIVE_SHUTDOWN: State.PRIMARY_STATE_FINALIZED}


class _Manager:
    """
    A lifecycle manager for one node: get_state and change_state, as ros2 lifecycle.

    A new client's first reply can be lost while DDS still matches its reply path (the
    request arrives, the answer is dropped): a call unanswered after ``ATTEMPT_S`` is sent
    again, and for a transition the node's state first tells whether it already ran.
    """

    def __init__(self, node, executor, name):
        self.executor = executor
        self._get = node.create_client(GetState, f'{name}/get_state')
        self._change = node.create_client(ChangeState, f'{name}/change_state')

    def _call(self, client, request, answered_by=None):
        assert spin_until(self.executor, client.service_is_ready, START_S), client.srv_name
        deadline = time.monotonic() + scaled(START_S)
        while time.monotonic() < deadline:
            future = client.call_async(request)
            if spin_until(self.executor, future.done, ATTEMPT_S):
                return future.result()
            client.remove_pending_request(future)
            if answered_by is not None and answered_by():
                return None
        raise AssertionError(f'{client.srv_name} timed out')

    def state(self) -> int:
        return self._call(self._get, GetState.Request()).current_state.id

    def change(self, transition: int) -> bool:
        result = self._call(self._change, ChangeState.Request(
            transition=Transition(id=transition)),
            answered_by=lambda: self.state() == TARGET[transition])
        return True if result is None else result.success


@pytest.fixture
def ros():
    with ros_context() as (context, executor):
        node = rclpy.create_node('lifecycle_test', context=context)
        executor.add_node(node)
        yield node, executor


def test_mpc_node_configure_activate_deactivate_cleanup_shutdown(ros):
    node, executor = ros
    cmds = []
    node.create_subscription(Twist, 'mpc/cmd_vel',
                             lambda m: cmds.append((time.monotonic(), m)), 10)
    with node_process('mpc_lifecycle_node') as proc:
        manager = _Manager(node, executor, 'mpc_node')
        assert manager.state() == State.PRIMARY_STATE_UNCONFIGURED, proc.read_output()
        assert manager.change(Transition.TRANSITION_CONFIGURE), proc.read_output()
        assert manager.state() == State.PRIMARY_STATE_INACTIVE
        assert 'controller built in' in proc.read_output()
        spin_for(executor, 0.5)
        assert not cmds, 'an inactive mpc_node published commands'
        assert 'ready' not in proc.read_output()
        assert manager.change(Transition.TRANSITION_ACTIVATE)
        assert manager.state() == State.PRIMARY_STATE_ACTIVE
        assert 'mpc_node ready' in proc.read_output()
        assert spin_until(executor, lambda: len(cmds) > 3, 10.0), proc.read_output()   # IDLE
        t0 = time.monotonic()
        assert manager.change(Transition.TRANSITION_DEACTIVATE)
        assert manager.state() == State.PRIMARY_STATE_INACTIVE
        assert spin_until(executor, lambda: any(s > t0 for s, _ in cmds), 5.0)
        last = [m for s, m in cmds if s > t0][-1]
        assert (last.linear.x, last.linear.y, last.angular.z) == (0.0, 0.0, 0.0)
        t1 = time.monotonic()
        spin_for(executor, 0.5)
        assert not [s for s, _ in cmds if s > t1 + 0.2], 'commands after deactivate'
        assert manager.change(Transition.TRANSITION_CLEANUP)
        assert manager.state() == State.PRIMARY_STATE_UNCONFIGURED
        assert manager.change(Transition.TRANSITION_CONFIGURE)     # again, after a cleanup
        assert manager.change(Transition.TRANSITION_ACTIVATE)
        t2 = time.monotonic()
        assert spin_until(executor, lambda: any(s > t2 for s, _ in cmds), 10.0)
        assert manager.change(Transition.TRANSITION_ACTIVE_SHUTDOWN)
        assert manager.state() == State.PRIMARY_STATE_FINALIZED
        proc.send_signal(signal.SIGINT)
        assert spin_until(executor, lambda: proc.poll() is not None, 20.0)
    assert proc.returncode == 0, proc.output
    assert 'Traceback' not in proc.output, proc.output


def test_a_star_node_takes_a_goal_unconfigured_and_plans_once_active(ros):
    node, executor = ros
    accepted, paths, states = [], [], []
    node.create_subscription(PoseStamped, 'a_star/goal', accepted.append, LATCHED)
    node.create_subscription(Path, 'a_star/path', paths.append, 10)
    node.create_subscription(String, 'a_star/state', states.append, 10)
    goal_pub = node.create_publisher(PoseStamped, 'goal_pose', 10)
    with node_process('sim_node', '-p', 'world:=open_room'), \
            node_process('a_star_lifecycle_node') as proc:
        manager = _Manager(node, executor, 'a_star_node')
        assert manager.state() == State.PRIMARY_STATE_UNCONFIGURED, proc.read_output()
        assert spin_until(executor, lambda: goal_pub.get_subscription_count() > 0, START_S)
        goal = PoseStamped(header=Header(frame_id='map',
                                         stamp=node.get_clock().now().to_msg()))
        goal.pose.position.x, goal.pose.position.y, goal.pose.orientation.w = 7.0, 5.0, 1.0
        goal_pub.publish(goal)                     # kept while unconfigured
        assert spin_until(executor, lambda: 'goal accepted' in proc.read_output(), 10.0)
        spin_for(executor, 0.5)
        assert not accepted and not paths and not states, 'an inactive a_star_node published'
        assert manager.change(Transition.TRANSITION_CONFIGURE)
        assert 'A* kernels loaded' in proc.read_output()
        assert manager.change(Transition.TRANSITION_ACTIVATE)
        assert 'a_star_node ready' in proc.read_output()
        assert spin_until(executor, lambda: accepted and paths and len(paths[-1].poses) > 1,
                          20.0), proc.read_output()
        assert manager.change(Transition.TRANSITION_DEACTIVATE)
        assert manager.state() == State.PRIMARY_STATE_INACTIVE
        assert manager.change(Transition.TRANSITION_CLEANUP)
        assert manager.state() == State.PRIMARY_STATE_UNCONFIGURED
        proc.send_signal(signal.SIGTERM)
        assert spin_until(executor, lambda: proc.poll() is not None, 20.0)
    assert proc.returncode == 0, proc.output
    assert 'Traceback' not in proc.output, proc.output
