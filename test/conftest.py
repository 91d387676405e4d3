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

from a_star_mpc_planner.ros.domains import claim_domain, LOCK_DIR
from machine_speed import measure_speed_factor, SPEED_FACTOR_ENV
import pytest

# Before anything imports rclpy: keep DDS traffic on this machine.
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'

# Fast DDS allows domains 0-232 on one host at most (ports); stay in 1-101 as ROS
# recommends, never 0 (the default domain of robots and of `ros2` on this machine).
_DOMAINS = list(range(1, 102))
random.Random(os.getpid()).shuffle(_DOMAINS)


def _claim_domain():
    """Return (domain, lock file) for a domain no other live run holds (ros/domains.py)."""
    claimed = claim_domain(_DOMAINS)
    if claimed is None:
        raise RuntimeError(f'every ROS domain in 1-101 is held by another run ({LOCK_DIR})')
    _DOMAINS.remove(claimed[0])
    return claimed


def pytest_configure(config):
    """Measure the speed factor once per session (unless set): child processes inherit it."""
    if not os.environ.get(SPEED_FACTOR_ENV):
        os.environ[SPEED_FACTOR_ENV] = f'{measure_speed_factor():.2f}'


def pytest_report_header(config):
    """Show the speed factor in the session header."""
    return (f'machine speed factor {os.environ[SPEED_FACTOR_ENV]} (time bounds of the ROS '
            f'tests are scaled by it; set {SPEED_FACTOR_ENV} to choose it)')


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
    domain, lock = _claim_domain()
    previous = os.environ.get('ROS_DOMAIN_ID')
    os.environ['ROS_DOMAIN_ID'] = str(domain)
    yield domain
    if previous is None:
        del os.environ['ROS_DOMAIN_ID']
    else:
        os.environ['ROS_DOMAIN_ID'] = previous
    lock.close()
    left = _children(os.getpid())
    assert not left, f'{request.module.__name__} left child processes running: {left}'
