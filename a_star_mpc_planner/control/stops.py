"""
The stop state that the e-stop sources and the watchdog change.

:class:`StopLatch` holds the e-stop (each source's latches and heartbeat), the stop
generation and the rebuild flag. It has its own lock, held only for a few assignments, so
that an e-stop, a cancel and the watchdog's stop never wait on the navigator's input lock
(which perception holds while it takes a scan in) nor on a solve or a controller rebuild.

E-stop sources (as twist_mux's locks): ``estop_topic`` and the ``estop_sources``
(:func:`parse_stop_sources`), each a ``std_msgs/Bool`` topic. The e-stop holds while any
source holds it:

- each publisher of a source latches on its own: its ``true`` sets its latch, its
  ``false`` clears that latch only. A message names the publishers it may come from (the
  node tells them: one when it knows the sender, several when it cannot tell them apart);
  a ``false`` that cannot be told to one publisher clears nothing;
- a source with a timeout is a heartbeat (a dead man's switch): never heard, or silent for
  longer than its timeout, it holds the e-stop; its next message counts as usual;
- :meth:`StopLatch.reset` (the operator's ``mpc/estop_reset``) clears the latches that no
  message can clear any more: of publishers gone from their topic, and of publishers not
  told apart. A publisher still there keeps its latch until it releases it itself.

Times are seconds on the caller's clock, given as arguments.
"""

from dataclasses import dataclass
import math
import re
import threading
from typing import Collection, Dict, FrozenSet, Iterable, List, Mapping, Optional, Tuple

LONE_PUBLISHER = ''           # a source's one publisher, when no publisher is named
NAME_RE = re.compile(r'[A-Za-z][A-Za-z0-9_]*$')
TOPIC_RE = re.compile(r'(~/|/)?[A-Za-z_][A-Za-z0-9_]*(/[A-Za-z_][A-Za-z0-9_]*)*$')
TIMEOUT_RANGE_S = (0.01, 3600.0)


@dataclass(frozen=True)
class StopSource:
    """An e-stop source: a Bool topic; with ``timeout_s``, a heartbeat too."""

    name: str
    topic: str
    timeout_s: Optional[float] = None     # silent longer than this (or never heard): a stop


def parse_stop_sources(spec: str, estop_topic: str) -> Tuple[StopSource, ...]:
    """
    Return the e-stop sources: ``estop_topic`` (named by its topic) and those of ``spec``.

    ``spec`` is ``estop_sources``: comma-separated ``name:topic`` or
    ``name:topic:timeout_s`` entries. Raise ValueError naming what is wrong.
    """
    sources = [StopSource(estop_topic, estop_topic)]
    for entry in filter(None, (e.strip() for e in spec.split(','))):
        parts = [p.strip() for p in entry.split(':')]
        if len(parts) not in (2, 3):
            raise ValueError(f'estop_sources entry {entry!r} is not name:topic[:timeout_s]')
        name, topic = parts[:2]
        if not NAME_RE.match(name):
            raise ValueError(f'estop_sources: name {name!r} must be a letter, then letters, '
                             'digits or _')
        if not TOPIC_RE.match(topic):
            raise ValueError(f'estop_sources: {name}: {topic!r} is not a topic name')
        timeout = None
        if len(parts) == 3:
            try:
                timeout = float(parts[2])
            except ValueError:
                timeout = math.nan
            low, high = TIMEOUT_RANGE_S
            if not low <= timeout <= high:
                raise ValueError(f'estop_sources: {name}: timeout {parts[2]!r} must be a '
                                 f'number of seconds in [{low:g}, {high:g}]')
        if name in {s.name for s in sources}:
            raise ValueError(f'estop_sources: the name {name!r} is used twice')
        if topic in {s.topic for s in sources}:
            raise ValueError(f'estop_sources: {name}: topic {topic!r} is already an e-stop '
                             'input')
        sources.append(StopSource(name, topic, timeout))
    return tuple(sources)


def stop_source_problems(config) -> List[str]:
    """Return what is wrong with a config's ``estop_sources`` (empty list when fine)."""
    problems = [] if config.estop_reset_topic else ['estop_reset_topic must not be empty']
    try:
        parse_stop_sources(config.estop_sources, config.estop_topic)
    except ValueError as exc:
        problems.append(str(exc))
    return problems


def publishers_text(source: str, publishers: FrozenSet[str]) -> str:
    """Name a latch: its source and the publisher(s) it may be from."""
    if publishers == {LONE_PUBLISHER}:
        return source
    if not publishers:
        return f'{source} publisher unknown'
    if len(publishers) == 1:
        return f'{source} publisher {next(iter(publishers))}'
    return f'{source} publisher {" or ".join(sorted(publishers))} (not told apart)'


class _SourceState:
    """One source's latches (each the set of publishers it may be from) and last message."""

    __slots__ = ('source', 'latches', 'heard')

    def __init__(self, source: StopSource):
        self.source = source
        self.latches = set()          # of frozensets of publisher ids
        self.heard = None             # when its last message came (None: never)


class StopLatch:
    """
    The e-stop sources, the stop generation and whether a controller rebuild is under way.

    The generation goes up with every stop (an asserting message, a heartbeat's silence, a
    cancel, a watchdog stop): a cycle planned in an older generation is void, so nothing
    planned before a stop is published after it. A release voids nothing.
    """

    def __init__(self, sources: Iterable[StopSource]):
        """Hold the e-stop of ``sources`` (:func:`parse_stop_sources`: estop_topic's first)."""
        self._lock = threading.Lock()
        self._sources: Dict[str, _SourceState] = {s.name: _SourceState(s) for s in sources}
        self._heartbeats = tuple(s for s in self._sources.values()
                                 if s.source.timeout_s is not None)
        self._silent = {s.source.name for s in self._heartbeats}    # never heard: a stop
        self._estop = bool(self._silent)
        self._generation = 0
        self._rebuilding = False

    @property
    def sources(self) -> Tuple[StopSource, ...]:
        """Return the e-stop sources, ``estop_topic``'s first."""
        return tuple(s.source for s in self._sources.values())

    @property
    def estop(self) -> bool:
        """Return whether the e-stop holds (as of the last message or :meth:`check`)."""
        with self._lock:
            return self._estop

    @property
    def generation(self) -> int:
        """Return the stop generation."""
        with self._lock:
            return self._generation

    @property
    def rebuilding(self) -> bool:
        """Return whether the cycle thread is rebuilding a controller now."""
        with self._lock:
            return self._rebuilding

    def on_message(self, source: str, active: bool, now: Optional[float] = None,
                   publishers: Collection[str] = (LONE_PUBLISHER,)) -> bool:
        """
        Take a message of ``source`` that came at ``now`` from one of ``publishers``.

        True latches (and starts a new generation); False clears the latch of its
        publisher when ``publishers`` names exactly one. Return whether the e-stop changed.
        """
        senders = frozenset(publishers)
        with self._lock:
            state = self._sources[source]
            if now is not None:
                state.heard = now
                self._silent.discard(source)
            if active:
                state.latches.add(senders)
                self._generation += 1
            elif len(senders) == 1:
                state.latches.discard(senders)
            return self._update()

    def check(self, now: float) -> bool:
        """Check the heartbeats; return True when a silence stops the robot (a new generation)."""
        with self._lock:
            for state in self._heartbeats:
                if state.heard is not None and now - state.heard > state.source.timeout_s:
                    self._silent.add(state.source.name)
            if self._update() and self._estop:
                self._generation += 1
                return True
            return False

    def holders(self, now: float) -> List[str]:
        """Name what holds the e-stop: each latch, each silent heartbeat (how long)."""
        with self._lock:
            held = [(s.source.name, tuple(s.latches), s.heard, s.source.name in self._silent)
                    for s in self._sources.values() if s.latches or s.source.name in self._silent]
        names = []
        for name, latches, heard, silent in held:
            if silent:
                names.append(f'{name} (never heard)' if heard is None
                             else f'{name} (silent {now - heard:.1f} s)')
            names += sorted(publishers_text(name, p) for p in latches)
        return names

    def reset(self, present: Mapping[str, Collection[str]]) -> List[str]:
        """
        Clear the latches no message can clear; return their names.

        ``present`` maps a source to the publishers on its topic now: a latch of one of
        them stays (it releases it itself); a latch of a publisher gone, or of several not
        told apart, is cleared. Heartbeats are not reset: their next message is.
        """
        cleared = []
        with self._lock:
            for name, state in self._sources.items():
                here = set(present.get(name, ()))
                for senders in list(state.latches):
                    if len(senders) == 1 and senders <= here:
                        continue
                    state.latches.discard(senders)
                    cleared.append(publishers_text(name, senders))
            self._update()
        return sorted(cleared)

    def new_generation(self) -> int:
        """Start a new stop generation (a cancel, the watchdog); return it."""
        with self._lock:
            self._generation += 1
            return self._generation

    def set_rebuilding(self, rebuilding: bool) -> None:
        """Say that a controller rebuild starts (True) or ended (False)."""
        with self._lock:
            self._rebuilding = rebuilding

    def _update(self) -> bool:
        """Recompute the e-stop from the latches and heartbeats (lock held); return if changed."""
        held = bool(self._silent) or any(s.latches for s in self._sources.values())
        changed, self._estop = held != self._estop, held
        return changed
