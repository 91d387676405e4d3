"""
The QoS profiles of the package's topics, chosen in one place.

Sensor-like inputs (``odom``, ``obstacles``, ``scan``) use rclpy's
``qos_profile_sensor_data``; every other topic is reliable, depth 10, unless named here.
"""

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

# Latched topics (map, costmap, e-stop): a late subscriber still gets the last message.
LATCHED_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
# The e-stop is subscribed twice, so that every reliable publisher reaches the node.
# Reliable + volatile matches volatile publishers (`ros2 topic pub`, rclpy's and rclcpp's
# defaults) and latched ones alike, but gets no history. Reliable + transient-local (the
# latched profile) matches latched publishers only and gets the e-stop set before this
# node started. (A best-effort publisher matches neither: an e-stop must be reliable.)
ESTOP_VOLATILE_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                                durability=DurabilityPolicy.VOLATILE)
# The cancel topic is best effort + volatile: every publisher matches it (the service is the
# reliable way to cancel).
CANCEL_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT,
                        durability=DurabilityPolicy.VOLATILE)
