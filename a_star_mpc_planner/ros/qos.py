"""
The QoS profiles of the package's topics, chosen in one place.

Sensor-like inputs (``odom``, ``obstacles``, ``scan``, ``planner/odom``) use rclpy's
``qos_profile_sensor_data``; every other topic is reliable, depth 10, unless named here.
The choices hold on a lossy link too (the planner on a base station, the controller on the
robot: docs/A_STAR_MPC_PLANNER.md, "Planner on another machine").
"""

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

# Latched topics (map, costmap, goals, e-stop): a late subscriber still gets the last
# message. Only a reliable + transient-local publisher matches such a subscription: a
# volatile one (`ros2 topic pub`) is refused as incompatible, so the user-facing inputs
# (`goal_pose`, the e-stop's second subscription) are volatile. The big latched messages
# (`map`, `a_star/costmap`, about 38 kB for the office world) are published only when
# they change: a_star_node sends its costmap only when its cells changed, at most every
# `costmap_publish_period_s` for live obstacle updates.
LATCHED_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
# The path (publisher and mpc_node's subscription): reliable, keep last 1, volatile. The
# planner republishes it at replan_rate_hz, so only the newest one matters: with keep-last
# 1 on both ends, a newer path replaces an older one not yet delivered (the writer drops it
# from its history and the reader never waits for its repair longer than one writer
# heartbeat), and a late reader gets no queue of old paths (a burst of paths seconds old,
# which a depth-10 queue delivered after a repair). Reliable, not best effort: a path is
# about 11 kB (8 UDP fragments of 1400 bytes), so at 10 % loss best effort would lose
# more than half of them whole, where the reliable writer resends the lost fragments.
# Reliable readers (RViz, `ros2 topic echo`) match it, and best-effort ones too.
PATH_QOS = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)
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
