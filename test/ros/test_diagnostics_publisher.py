"""A node's status on its own topic at once, and its latest on /diagnostics by a timer."""

from a_star_mpc_planner.ros.diagnostics_publisher import AGGREGATOR_TOPIC, NodeDiagnostics
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
import pytest

pytestmark = pytest.mark.ros      # rclpy / DDS: deselect with -m 'not ros'


class Publisher:
    def __init__(self, msg_type, topic):
        self.msg_type, self.topic, self.sent = msg_type, topic, []

    def publish(self, msg):
        self.sent.append(msg)


class Node:
    """The parts of an rclpy node NodeDiagnostics uses (no DDS)."""

    def __init__(self):
        self.publishers, self.timers = {}, []

    def get_fully_qualified_name(self):
        return '/robot1/mpc_node'

    def create_publisher(self, msg_type, topic, depth):
        self.publishers[topic] = Publisher(msg_type, topic)
        return self.publishers[topic]

    def create_timer(self, period, callback):
        self.timers.append((period, callback))

    def get_clock(self):
        class Clock:
            def now(self):
                class Now:
                    def to_msg(self):
                        return Time(sec=7)
                return Now()
        return Clock()


def test_a_status_goes_to_the_node_topic_and_its_latest_to_the_aggregator():
    node = Node()
    diagnostics = NodeDiagnostics(node, 'mpc/diagnostics', 'controller', 1.0)
    own, aggregator = node.publishers['mpc/diagnostics'], node.publishers[AGGREGATOR_TOPIC]
    assert own.msg_type is DiagnosticArray and [p for p, _ in node.timers] == [1.0]
    node.timers[0][1]()
    assert aggregator.sent == []                         # nothing to repeat yet
    diagnostics.publish(1, 'odometry stale', {'solves': 3})
    diagnostics.publish(0, 'ok', {'solves': 4})
    assert len(own.sent) == 2 and own.sent[0].header.stamp.sec == 7
    status = own.sent[-1].status[0]
    assert status.name == '/robot1/mpc_node: controller' and status.level == b'\x00'
    assert status.hardware_id == '/robot1/mpc_node'
    assert [(v.key, v.value) for v in status.values] == [('solves', '4')]
    node.timers[0][1]()
    assert len(aggregator.sent) == 1 and aggregator.sent[0].status[0].message == 'ok'


def test_no_aggregator_publisher_when_its_period_is_zero():
    node = Node()
    NodeDiagnostics(node, 'a_star/diagnostics', 'planner', 0.0)
    assert set(node.publishers) == {'a_star/diagnostics'} and node.timers == []
