"""The package's QoS (ros/qos.py) and its Fast DDS profile for two machines, over real DDS."""

import os
import shutil

from a_star_mpc_planner.ros.messages import array_to_path, path_to_array
from a_star_mpc_planner.ros.qos import LATCHED_QOS, PATH_QOS
from nav_msgs.msg import OccupancyGrid, Path
import numpy as np
import pytest
import rclpy
from ros_test_utils import node_process, PACKAGE_DIR, ros_context, spin_for, spin_until
from std_msgs.msg import Header

pytestmark = pytest.mark.ros      # rclpy / DDS: deselect with -m 'not ros'

PROFILE = os.path.join(PACKAGE_DIR, 'config', 'fastdds_two_machines.xml')
PROFILE_ERROR = 'XMLPARSER'      # how Fast DDS starts every line about a profile it refused


def _path(k):
    return array_to_path(np.column_stack([np.linspace(0.0, 1.0 + k, 50), np.zeros(50),
                                          np.zeros(50)]), Header(frame_id='map'))


def test_a_busy_path_reader_gets_the_newest_path_not_a_queue_of_old_ones():
    # mpc_node's reader takes a path only when its executor is free; with the depth-10
    # queue it had, paths that waited (behind a repair on a lossy link, or a busy node)
    # came as a burst of old paths, each taken as fresh. Keep-last 1: only the newest.
    with ros_context() as (context, executor):
        node = rclpy.create_node('path_qos_test', context=context)
        executor.add_node(node)
        received = []
        node.create_subscription(Path, 'a_star/path', received.append, PATH_QOS)
        pub = node.create_publisher(Path, 'a_star/path', PATH_QOS)
        assert spin_until(executor, lambda: pub.get_subscription_count() == 1, 10.0)
        for k in range(5):                 # published while the reader is not spinning
            pub.publish(_path(k))
        assert pub.wait_for_all_acked(rclpy.duration.Duration(seconds=10))
        spin_for(executor, 0.5)
        assert [path_to_array(m)[0][-1, 0] for m in received] == [5.0]


def _latched_map_received_from_sim_node(env):
    """Start sim_node with ``env``; return (the map arrived, sim_node's output)."""
    with ros_context() as (context, executor), node_process('sim_node', env=env) as proc:
        node = rclpy.create_node('profile_test', context=context)
        executor.add_node(node)
        maps = []
        node.create_subscription(OccupancyGrid, 'map', maps.append, LATCHED_QOS)
        # the 38 kB latched map: 28 DDS fragments of 1400 bytes with the profile's transport
        arrived = spin_until(executor, lambda: maps, 30.0)
        assert proc.poll() is None
        return arrived, proc.read_output()


def test_the_two_machine_profile_loads_without_errors_and_the_node_communicates():
    arrived, output = _latched_map_received_from_sim_node(
        {'FASTRTPS_DEFAULT_PROFILES_FILE': PROFILE})
    assert arrived, output
    assert PROFILE_ERROR not in output, output


def test_a_broken_profile_is_reported_by_fast_dds(tmp_path):
    # What the test above would see if the profile were wrong: Fast DDS says so, and goes on
    # with its defaults.
    broken = tmp_path / 'broken.xml'
    shutil.copy(PROFILE, broken)
    broken.write_text(broken.read_text().replace('<maxMessageSize>1400',
                                                 '<maxMessageSize>many'))
    arrived, output = _latched_map_received_from_sim_node(
        {'FASTRTPS_DEFAULT_PROFILES_FILE': str(broken)})
    assert PROFILE_ERROR in output, output
    assert arrived
