"""
Which publisher sent an e-stop message: the ids mpc_node gives the stop latch.

A plain ``std_msgs/Bool`` does not say who sent it. rclpy names the sender in the message
info (``publisher_gid``) from Kilted on; Jazzy's rclpy (7.1) does not, so the sender is
told by the ROS graph: it is one of the publishers on the topic when the message is taken,
exactly known while one publishes there. Several are passed on as they are: the latch
(:mod:`..control.stops`) never lets such a message release anything.
An id is the publisher's gid as ``ros2 topic info -v`` prints it (``01.0f.…``).
"""

from typing import Mapping, Tuple

GID_BYTES = 16          # a DDS GUID; rmw pads its gid storage beyond it with zeros


def gid_text(data) -> str:
    """Return a gid (bytes or a list of ints) as dotted hex: ``01.0f.3a.…``."""
    return '.'.join(f'{b:02x}' for b in bytes(data)[:GID_BYTES])


def graph_publishers(node, topic: str) -> Tuple[str, ...]:
    """Return the ids of the publishers on ``topic`` (fully qualified) now, as ``node`` sees."""
    return tuple(sorted(gid_text(e.endpoint_gid)
                        for e in node.get_publishers_info_by_topic(topic)))


def message_publishers(node, topic: str, info: Mapping) -> Tuple[str, ...]:
    """Return the ids of the publishers a message on ``topic`` with ``info`` may come from."""
    gid = info.get('publisher_gid') if isinstance(info, Mapping) else None
    data = gid.get('data') if isinstance(gid, Mapping) else gid
    if data is not None and any(bytes(data)):          # rclpy named the sender
        return (gid_text(data),)
    return graph_publishers(node, topic)
