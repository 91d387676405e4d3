"""
Helpers for tests that run real rclpy nodes over real DDS.

Nodes under test run either in-process (in their own executor) or as
subprocesses. Tests wait on conditions with :func:`spin_until`, never on
blind sleeps, because DDS discovery between processes can take seconds. Every
bound on a wait is stretched by the machine's speed factor (:mod:`machine_speed`).
"""

import os
import time
from contextlib import contextmanager

from a_star_mpc_planner.ros.node_process import node_process as package_node_process
from machine_speed import scaled
import rclpy
from rclpy.executors import SingleThreadedExecutor

PACKAGE_DIR = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DEFAULT_PARAMS = os.path.join(PACKAGE_DIR, 'config', 'planner_params_default.yaml')
# What the linters check: the package's Python, never .venv/ or colcon's .colcon/.
LINTED_PATHS = [os.path.join(PACKAGE_DIR, p) for p in (
    'a_star_mpc_planner', 'test', 'benchmarks', 'launch', 'worlds', 'setup.py')]


@contextmanager
def ros_context():
    """
    Yield an initialised rclpy context and its executor; on exit destroy it all.

    Add every node made in the context to the executor: on exit each one is destroyed
    (rclpy's shutdown alone leaves nodes, and their latched publishers, alive in this
    process for later tests to receive), then the context.
    """
    context = rclpy.Context()
    rclpy.init(context=context)
    executor = SingleThreadedExecutor(context=context)
    try:
        yield context, executor
    finally:
        nodes = executor.get_nodes()
        executor.shutdown()
        for node in nodes:
            node.destroy_node()
        rclpy.shutdown(context=context)
        context.destroy()


def spin_until(executor, predicate, timeout_s, step_s=0.02):
    """
    Spin ``executor`` until ``predicate()`` is true; return whether it became true.

    It gives up after ``timeout_s`` on the reference machine, stretched for this one.
    """
    deadline = time.monotonic() + scaled(timeout_s)
    while time.monotonic() < deadline:
        executor.spin_once(timeout_sec=step_s)
        if predicate():
            return True
    return bool(predicate())


def spin_for(executor, duration_s, step_s=0.02):
    """Spin ``executor`` for ``duration_s`` (for collecting messages over a window)."""
    deadline = time.monotonic() + duration_s
    while time.monotonic() < deadline:
        executor.spin_once(timeout_sec=step_s)


def node_process(module, *ros_args, params_file=DEFAULT_PARAMS, namespace=None, env=None):
    """
    Run ``python -m a_star_mpc_planner.ros.<module>`` with ``--ros-args``; stop it on exit.

    The package's :func:`~a_star_mpc_planner.ros.node_process.node_process`, with the
    repository's params file, the stop wait stretched for this machine, and the output kept
    in the test log folder.
    """
    return package_node_process(module, *ros_args, params_file=params_file,
                                namespace=namespace, env=env, stop_timeout_s=scaled(10),
                                log_dir=_log_dir())


def _log_dir():
    path = os.path.join(os.environ.get('TMPDIR', '/tmp'), 'a_star_mpc_planner_test_logs')
    os.makedirs(path, exist_ok=True)
    return path
