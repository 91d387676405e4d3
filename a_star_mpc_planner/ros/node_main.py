"""
The ``main()`` of every node: start, spin until SIGINT or SIGTERM, stop cleanly, exit 0.

rclpy's own signal handlers shut the context down from inside the signal (a second SIGINT
then raises ``KeyboardInterrupt`` wherever the main thread is, ``destroy_node`` included:
the traceback and exit code -2 that ``ros2 launch`` reported as "process has died"). Here
both signals only set a flag, installed before the node is built, so one SIGINT, two
SIGINTs 50 ms apart (a terminal's Ctrl-C under ``ros2 launch`` reaches each node twice:
once from the terminal, once from launch) and SIGTERM all end the same way: the spin loop
returns, the node's ``stop()`` runs (mpc_node's zero command), the node is destroyed and
the context shut down with ``try_shutdown``. A signal also arms a watchdog (once the node
is built): a node still not gone ``TEARDOWN_S`` later prints every thread's stack and
exits 1, rather than hang until ``ros2 launch`` kills it without a word.
"""

import faulthandler
import signal
import sys
import threading

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.publisher import Publisher
from rclpy.service import Service
from rclpy.signals import SignalHandlerOptions
from rclpy.subscription import Subscription
from rclpy.timer import Timer

from .parameter_registry import ParameterError

SPIN_STEP_S = 0.05      # how often the spin loop looks at the stop flag [s]
TEARDOWN_S = 10.0       # from the first signal to the process's end, at most [s]


def run_node(name: str, make_node, args=None, expected_errors=()) -> None:
    """
    Build ``make_node()`` and spin it until a signal, then stop it and exit 0.

    ``expected_errors``: exception types that mean a bad configuration (a parameter out of
    range, an unreadable map): printed in one line, exit 1. Any other start-up error is
    printed as its repr, exit 1. The node's optional ``stop()`` runs before it is destroyed.
    """
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = threading.Event()
    node = None

    def on_signal(*_):
        if node is not None and not stop.is_set():    # armed once, at the first signal
            faulthandler.dump_traceback_later(TEARDOWN_S, exit=True)
        stop.set()                # a signal during the build ends the run once it is built

    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, on_signal)
    try:
        node = make_node()
    except Exception as exc:                         # bad parameters, a solver build error
        known = isinstance(exc, (ParameterError,) + tuple(expected_errors))
        print(f'{name}: failed to start: {exc if known else repr(exc)}', file=sys.stderr)
        rclpy.try_shutdown()
        _ignore_signals()
        sys.exit(1)
    if stop.is_set():
        faulthandler.dump_traceback_later(TEARDOWN_S, exit=True)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        while not stop.is_set() and rclpy.ok():
            executor.spin_once(timeout_sec=SPIN_STEP_S)
    except ExternalShutdownException:
        pass
    finally:
        stop_node = getattr(node, 'stop', None)
        if stop_node is not None and rclpy.ok():
            stop_node()
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        rclpy.try_shutdown()
        _ignore_signals()


def _ignore_signals() -> None:
    """
    Ignore SIGINT and SIGTERM from here on, while the interpreter exits.

    Python's finalization puts the default handlers back for signals with a Python
    handler: a second Ctrl-C arriving then would kill the process (exit code -2). An
    ignored signal is left ignored.
    """
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, signal.SIG_IGN)


def destroy_entities(node, entities) -> None:
    """Destroy ``node``'s publishers, subscriptions, services and timers in ``entities``."""
    destroy = {Publisher: node.destroy_publisher, Subscription: node.destroy_subscription,
               Service: node.destroy_service, Timer: node.destroy_timer}
    for entity in entities:
        for kind, method in destroy.items():
            if isinstance(entity, kind):
                method(entity)
                break
