#!/usr/bin/env python3
"""
A lossy link between two network namespaces: a userspace relay between two TUN devices.

These kernels have no netem, so :class:`NamespaceLink` makes the link itself (root only):

- two network namespaces (``<prefix>r`` and ``<prefix>b``, "robot" and "base"), each with
  ``lo`` and a TUN device ``tun22`` (10.22.0.1/24 and 10.22.0.2/24, multicast routed on
  it, so ``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET`` discovery crosses it);
- one relay thread that reads each IP packet from one TUN and writes it to the other
  after a delay of ``delay_ms`` ± ``jitter_ms`` (uniform, drawn per packet, so packets can
  be reordered as with netem), or drops it with probability ``loss`` (each IP packet, so
  a fragmented UDP datagram is lost when any of its fragments is), and drops every packet
  during an outage (:meth:`outage`).

It counts packets, bytes and IP fragments per direction. :meth:`close` (also on exit,
SIGINT or SIGTERM through :func:`cleanup_on_signals`) deletes both namespaces, and with
them the TUN devices.

    with NamespaceLink('a22', LinkSpec(50, 20, 0.02)) as link:
        subprocess.run(link.exec_in('robot', 'ip', 'addr'))
"""

import ctypes
from dataclasses import dataclass
import fcntl
import heapq
import os
import random
import select
import signal
import struct
import subprocess
import threading
import time
from typing import Dict, List, Optional

_CLONE_NEWNET = 0x40000000
_TUNSETIFF = 0x400454ca
_IFF_TUN, _IFF_NO_PI = 0x0001, 0x1000
_TUN = 'tun22'
ADDRESSES = {'robot': '10.22.0.1', 'base': '10.22.0.2'}
_libc = ctypes.CDLL('libc.so.6', use_errno=True)


@dataclass(frozen=True)
class LinkSpec:
    """One direction's impairment (the link applies it to both directions)."""

    delay_ms: float = 0.0
    jitter_ms: float = 0.0
    loss: float = 0.0

    def text(self) -> str:
        """Describe it as the docs' table does."""
        if not (self.delay_ms or self.jitter_ms or self.loss):
            return 'none'
        return f'{self.delay_ms:g} ± {self.jitter_ms:g} ms, {self.loss * 100:g} % loss'


def _setns(fd: int) -> None:
    if _libc.setns(fd, _CLONE_NEWNET) != 0:
        errno = ctypes.get_errno()
        raise OSError(errno, f'setns: {os.strerror(errno)}')


class NamespaceLink:
    """Two namespaces joined by an impaired relay (see the module docstring)."""

    def __init__(self, prefix: str, spec: LinkSpec, seed: int = 22):
        self.names = {'robot': prefix + 'r', 'base': prefix + 'b'}
        self.spec = spec
        self._rng = random.Random(seed)
        self._outages: List[tuple] = []          # (start, end) on time.monotonic()
        self._fds: Dict[str, int] = {}
        self._stop = threading.Event()
        self._thread: Optional[threading.Thread] = None
        self.stats = {side: {'packets': 0, 'bytes': 0, 'dropped': 0, 'fragments': 0}
                      for side in ADDRESSES}     # by the side that sent them
        self._closed = False

    # ------------------------------------------------------------------ set-up
    def __enter__(self):
        self.open()
        return self

    def __exit__(self, *exc):
        self.close()

    def open(self) -> None:
        """Create the namespaces and TUN devices, and start the relay."""
        for name in self.names.values():
            subprocess.run(['ip', 'netns', 'del', name], capture_output=True)   # a leftover
            subprocess.run(['ip', 'netns', 'add', name], check=True)
        home = os.open('/proc/self/ns/net', os.O_RDONLY)
        try:
            for side, name in self.names.items():
                ns = os.open(f'/run/netns/{name}', os.O_RDONLY)
                try:
                    _setns(ns)               # the TUN device is made in this namespace
                    fd = os.open('/dev/net/tun', os.O_RDWR)
                    fcntl.ioctl(fd, _TUNSETIFF,
                                struct.pack('16sH', _TUN.encode(), _IFF_TUN | _IFF_NO_PI))
                    self._fds[side] = fd
                finally:
                    _setns(home)
                    os.close(ns)
        finally:
            os.close(home)
        for side, name in self.names.items():
            for cmd in (['link', 'set', 'lo', 'up'],
                        ['addr', 'add', ADDRESSES[side] + '/24', 'dev', _TUN],
                        ['link', 'set', _TUN, 'up', 'mtu', '1500'],
                        ['route', 'add', '224.0.0.0/4', 'dev', _TUN]):
                subprocess.run(['ip', '-n', name] + cmd, check=True)
        self._thread = threading.Thread(target=self._relay, name='link_relay', daemon=True)
        self._thread.start()

    def close(self) -> None:
        """Stop the relay and delete both namespaces (idempotent)."""
        if self._closed:
            return
        self._closed = True
        self._stop.set()
        if self._thread is not None:
            self._thread.join(2.0)
        for fd in self._fds.values():
            os.close(fd)
        for name in self.names.values():
            subprocess.run(['ip', 'netns', 'del', name], capture_output=True)

    def exec_in(self, side: str, *cmd) -> List[str]:
        """Return the command line that runs ``cmd`` in namespace ``side``."""
        return ['ip', 'netns', 'exec', self.names[side], *cmd]

    def enter(self, side: str) -> None:
        """Move the calling thread (and the threads it starts later) into ``side``."""
        ns = os.open(f'/run/netns/{self.names[side]}', os.O_RDONLY)
        try:
            _setns(ns)
        finally:
            os.close(ns)

    # ------------------------------------------------------------------ impairment
    def outage(self, start: float, duration_s: float) -> None:
        """Drop every packet, both ways, from ``start`` (time.monotonic()) for duration_s."""
        self._outages.append((start, start + duration_s))

    def _delay_s(self) -> Optional[float]:
        """Return this packet's delay [s], or None when it is lost."""
        now = time.monotonic()
        if any(start <= now < end for start, end in self._outages):
            return None
        spec = self.spec
        if spec.loss and self._rng.random() < spec.loss:
            return None
        delay = spec.delay_ms + self._rng.uniform(-spec.jitter_ms, spec.jitter_ms)
        return max(0.0, delay) * 1e-3

    def _relay(self) -> None:
        queue = []          # (due, sequence, destination fd, packet)
        other = {self._fds['robot']: ('robot', self._fds['base']),
                 self._fds['base']: ('base', self._fds['robot'])}
        sequence = 0
        while not self._stop.is_set():
            timeout = 0.05 if not queue else max(0.0, min(0.05, queue[0][0] - time.monotonic()))
            readable, _, _ = select.select(list(other), [], [], timeout)
            for fd in readable:
                try:
                    packet = os.read(fd, 65536)
                except OSError:
                    continue
                side, destination = other[fd]
                stats = self.stats[side]
                stats['packets'] += 1
                stats['bytes'] += len(packet)
                if len(packet) >= 8 and packet[0] >> 4 == 4:
                    flags_offset = struct.unpack('!H', packet[6:8])[0]
                    stats['fragments'] += bool(flags_offset & 0x3fff)   # MF or an offset
                delay = self._delay_s()
                if delay is None:
                    stats['dropped'] += 1
                    continue
                sequence += 1
                heapq.heappush(queue, (time.monotonic() + delay, sequence, destination, packet))
            now = time.monotonic()
            while queue and queue[0][0] <= now:
                _, _, destination, packet = heapq.heappop(queue)
                try:
                    os.write(destination, packet)
                except OSError:
                    pass        # a device going down at exit


def cleanup_on_signals(close) -> None:
    """Run ``close`` on SIGINT and SIGTERM too, then exit (namespaces never left behind)."""
    def handler(signum, frame):
        close()
        raise SystemExit(128 + signum)
    signal.signal(signal.SIGINT, handler)
    signal.signal(signal.SIGTERM, handler)
