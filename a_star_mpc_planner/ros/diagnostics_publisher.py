"""
A node's diagnostics: on its own topic as they happen, and on ``/diagnostics`` at ~1 Hz.

The node's topic (``mpc/diagnostics`` at the control rate, ``a_star/diagnostics`` per plan)
gets every status. ``/diagnostics``, the absolute topic diagnostic_aggregator and
rqt_robot_monitor read, gets the latest status every ``diagnostics_aggregator_period_s``
(as diagnostic_updater does). The status name starts with the node's fully qualified name
(``/robot1/mpc_node: controller``), so the statuses of two robots never collide.
"""

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from std_msgs.msg import Header

AGGREGATOR_TOPIC = '/diagnostics'


class NodeDiagnostics:
    """One DiagnosticStatus of a node, published on its topic and on ``/diagnostics``."""

    def __init__(self, node, topic: str, component: str, aggregator_period_s: float):
        self._node = node
        self.name = f'{node.get_fully_qualified_name()}: {component}'
        self._latest = None
        self._pub = node.create_publisher(DiagnosticArray, topic, 10)
        self._aggregator_pub = None
        self.entities = [self._pub]             # what it made on the node (for a cleanup)
        if aggregator_period_s > 0.0:
            self._aggregator_pub = node.create_publisher(DiagnosticArray, AGGREGATOR_TOPIC, 10)
            self.entities += [self._aggregator_pub,
                              node.create_timer(aggregator_period_s, self._publish_to_aggregator)]

    def publish(self, level, message: str, values: dict) -> None:
        """Publish a status (level 0/1/2 or DiagnosticStatus bytes) with key/values."""
        level = level if isinstance(level, bytes) else bytes([int(level)])
        self._latest = DiagnosticStatus(
            level=level, name=self.name, message=message,
            hardware_id=self._node.get_fully_qualified_name(),
            values=[KeyValue(key=str(k), value=str(v)) for k, v in values.items()])
        self._pub.publish(self._array(self._latest))

    def _publish_to_aggregator(self) -> None:
        latest = self._latest               # one read: the control thread may replace it
        if latest is not None:
            self._aggregator_pub.publish(self._array(latest))

    def _array(self, status: DiagnosticStatus) -> DiagnosticArray:
        return DiagnosticArray(header=Header(stamp=self._node.get_clock().now().to_msg()),
                               status=[status])
