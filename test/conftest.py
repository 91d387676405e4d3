"""
Shared test set-up: every test module that starts ROS participants gets its own DDS domain.

A participant that outlives its test (a latched publisher, a node process) would feed
every later subscriber in the same domain: the cause of a stale map that once reached
the end-to-end demo. So each test module runs in a fresh ``ROS_DOMAIN_ID`` (set before
its nodes and processes start; they inherit it), and at the end of the module every
child process it started must be gone.
"""

import os
import random

import pytest

# Before anything imports rclpy: keep DDS traffic on this machine.
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'

# Fast DDS allows domains 0-232 on one host at most (ports); stay in 1-101 as ROS
# recommends, never 0 (the default domain of robots and of `ros2` on this machine).
_DOMAINS = list(range(1, 102))
random.Random(os.getpid()).shuffle(_DOMAINS)


def _children(pid: int):
    """Return the PIDs of the live child processes of ``pid`` (from /proc)."""
    kids = []
    for entry in os.listdir('/proc'):
        if not entry.isdigit():
            continue
        try:
            with open(f'/proc/{entry}/stat') as f:
                fields = f.read().rsplit(')', 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid and fields[0] != 'Z':
            kids.append(int(entry))
    return kids


@pytest.fixture(autouse=True, scope='module')
def own_ros_domain(request):
    """Run the module in a ROS domain no other module of this session uses."""
    domain = _DOMAINS.pop()
    previous = os.environ.get('ROS_DOMAIN_ID')
    os.environ['ROS_DOMAIN_ID'] = str(domain)
    yield domain
    if previous is None:
        del os.environ['ROS_DOMAIN_ID']
    else:
        os.environ['ROS_DOMAIN_ID'] = previous
    left = _children(os.getpid())
    assert not left, f'{request.module.__name__} left child processes running: {left}'
