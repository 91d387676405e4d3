"""Shared test set-up: an isolated DDS domain per test session, and ROS helpers."""

import os
import random

# Before anything imports rclpy: keep DDS traffic on this machine and off the
# domain of any other run (developers, CI, the demo) that may be going on.
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('ROS_DOMAIN_ID', str(random.Random(os.getpid()).randint(1, 100)))
