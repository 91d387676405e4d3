"""
The ``main()`` of every node: start, spin until SIGINT or SIGTERM, stop cleanly, exit 0.

rclpy's own signal handlers shut the context down from inside the signal (a second SIGINT
then raises ``KeyboardInterrupt`` wherever the main thread is). Here SIGINT and SIGTERM
only record that they came, so one SIGINT, a burst of them (a terminal's Ctrl-C under
``ros2 launch`` reaches each node twice, microseconds apart) and SIGTERM all end the same
way: the spin loop returns, the node's ``stop()`` runs (mpc_node's zero command), the node
is destroyed and the context shut down with ``try_shutdown``.

Python runs a signal handler on the main thread between any two bytecodes, also inside
another run of the same handler or inside a lock the main thread holds. So the handler
takes no lock and calls nothing that may block: it stores the signal in a plain attribute
(:class:`ShutdownRequest`). The C-level handler also writes the signal to a wake-up fd
(``signal.set_wakeup_fd``); the teardown watchdog thread (:class:`TeardownWatchdog`)
blocks on that fd, so it is armed at the first signal even while the main thread is stuck.
A node not gone ``TEARDOWN_S`` after it logs an ERROR, runs the node's
``emergency_stop()`` (mpc_node: one zero command, even past its own locks), prints every
thread's stack and exits 1, rather than hang until ``ros2 launch`` kills it without a word.
"""

import faulthandler
import os
import select
import signal
import socket
import sys
import threading
from typing import Optional

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
import rclpy.logging
from rclpy.publisher import Publisher
from rclpy.service import Service
from rclpy.signals import SignalHandlerOptions
from rclpy.subscription import Subscription
from rclpy.timer import Timer

from .parameter_registry import ParameterError

SPIN_STEP_S = 0.05      # how often the spin loop looks at the shutdown request [s]
TEARDOWN_S = 10.0       # from the first signal to the process's end, at most [s]
SHUTDOWN_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class ShutdownRequest:
    """
    The first shutdown signal, recorded by a handler that takes no lock.

    :meth:`on_signal` only assigns an attribute, so it can run inside itself (a second
    signal between two of its bytecodes) or inside any lock of the main thread's.
    """

    def __init__(self):
        self.signum: Optional[int] = None

    def on_signal(self, signum, _frame=None) -> None:
        """Record ``signum`` if it is the first (the signal handler)."""
        if self.signum is None:
            self.signum = signum

    @property
    def requested(self) -> bool:
        """Return whether a shutdown signal came."""
        return self.signum is not None


class TeardownWatchdog:
    """
    Ends a process whose teardown hangs: ``TEARDOWN_S`` after the first signal at most.

    A daemon thread blocks on the read end of the wake-up fd that the C signal handler
    writes to, so it needs nothing from the main thread. :meth:`arm` gives it the node
    (its logger and ``emergency_stop``); :meth:`finished` tells it the teardown is done.
    """

    def __init__(self, name: str, timeout_s: float = TEARDOWN_S):
        self._name, self._timeout_s = name, timeout_s
        self._node = None
        self._armed = threading.Event()      # these two are set by the main thread, never
        self._done = threading.Event()       # from a signal handler
        self._read, write = socket.socketpair()
        write.setblocking(False)
        self._write = write
        self._previous_fd = signal.set_wakeup_fd(write.fileno(), warn_on_full_buffer=False)
        self._thread = threading.Thread(target=self._watch, daemon=True,
                                        name=f'{name}_teardown_watchdog')
        self._thread.start()

    def arm(self, node) -> None:
        """From now on a hung teardown stops ``node`` (its ``emergency_stop``) and exits 1."""
        self._node = node
        self._armed.set()

    def finished(self) -> None:
        """Stand the watchdog down: the teardown is done."""
        self._done.set()
        self._armed.set()
        signal.set_wakeup_fd(self._previous_fd)

    def _watch(self) -> None:
        select.select([self._read], [], [])          # the first signal
        self._armed.wait()                  # a signal during the build counts from its end
        if self._done.wait(self._timeout_s) or self._node is None:
            return
        node = self._node
        log = node.get_logger()
        log.error(f'{self._name} did not stop within {self._timeout_s:g} s of the signal: '
                  'zero command, then every thread\'s stack, exit 1')
        emergency_stop = getattr(node, 'emergency_stop', None)
        if emergency_stop is not None:
            try:
                emergency_stop()
            except Exception as exc:       # a context already shut down: nothing to send on
                log.error(f'emergency stop failed: {type(exc).__name__}: {exc}')
        faulthandler.dump_traceback(file=sys.stderr, all_threads=True)
        sys.stderr.flush()
        os._exit(1)


def run_node(name: str, make_node, args=None, expected_errors=()) -> None:
    """
    Build ``make_node()`` and spin it until a signal, then stop it and exit 0.

    ``expected_errors``: exception types that mean a bad configuration (a parameter out of
    range, an unreadable map): logged in one line, exit 1. Any other start-up error is
    logged as its repr, exit 1. The node's optional ``stop()`` runs before it is destroyed.
    """
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    request = ShutdownRequest()
    for signum in SHUTDOWN_SIGNALS:
        signal.signal(signum, request.on_signal)
    watchdog = TeardownWatchdog(name)
    try:
        node = make_node()
    except Exception as exc:                         # bad parameters, a solver build error
        known = isinstance(exc, (ParameterError,) + tuple(expected_errors))
        rclpy.logging.get_logger(name).error(
            f'failed to start: {exc if known else repr(exc)}')
        watchdog.finished()
        rclpy.try_shutdown()
        _ignore_signals()
        sys.exit(1)
    watchdog.arm(node)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        while not request.requested and rclpy.ok():
            executor.spin_once(timeout_sec=SPIN_STEP_S)
    except ExternalShutdownException:
        pass
    finally:
        _stop_node(node)
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        rclpy.try_shutdown()
        watchdog.finished()
        _ignore_signals()


def _stop_node(node) -> None:
    """Run the node's ``stop()`` (mpc_node: the zero command) while the context is up."""
    stop_node = getattr(node, 'stop', None)
    if stop_node is None or not rclpy.ok():
        return
    try:
        stop_node()
    except Exception as exc:              # still destroy the node and shut down
        node.get_logger().error(f'stop failed: {type(exc).__name__}: {exc}')


def _ignore_signals() -> None:
    """
    Ignore SIGINT and SIGTERM from here on, while the interpreter exits.

    Python's finalization puts the default handlers back for signals with a Python
    handler: a second Ctrl-C arriving then would kill the process (exit code -2). An
    ignored signal is left ignored.
    """
    for signum in SHUTDOWN_SIGNALS:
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
