"""
The command filters of the control cycle, in their declared order (:data:`FILTER_ORDER`).

A source's proposal (:mod:`.command_sources`) passes every filter in turn; each one can
only make the command safer (smaller, or zero) and says what it did (:attr:`Filter.last`,
the ``filter_<name>`` diagnostics, ``pass`` when it left the command as it was):

1. :class:`SoftHoldFilter`: a failed solve is bridged by the decayed last good command
   for ``soft_hold_cycles`` cycles, then zero;
2. :class:`LimitFilter`: the clamp to the velocity limits, with ``vx_max`` lowered while
   solves fail often (:class:`AdaptiveVxLimit`); non-finite commands become zero;
3. :class:`MonitorFilter`: the collision monitor (:mod:`.collision_monitor`), the
   independent check of every command that moves the robot;
4. :class:`EStopFilter`: zero while the e-stop is active, read at the end of the cycle.
"""

from collections import deque
from dataclasses import dataclass
from typing import List, Optional, Sequence, Tuple

import numpy as np

from ..common.param_fields import param
from .collision_monitor import CollisionMonitor, CollisionMonitorConfig, people_discs
from .command_sources import MPC, Proposal
from .cycle_output import NavState, WARN
from .mpc.lag_model import clamp_planar_velocity

FILTER_ORDER = ('soft_hold', 'limits', 'collision_monitor', 'estop')
PASS = 'pass'
# The states in which the collision monitor checks the command (the robot may move).
MONITORED_STATES = (NavState.NAVIGATING, NavState.ALIGNING, NavState.YIELDING)


@dataclass
class SoftHoldConfig:
    """The soft-hold of failed solves (mpc_node parameters ``soft_hold_*``)."""

    decay: float = param(0.6, 'failed solve: last good command times this per cycle',
                         min=0.0, max=1.0)
    cycles: int = param(3, 'failed solves bridged by the decayed command before zero',
                        min=0, max=100)


@dataclass
class AdaptiveLimitConfig:
    """The adaptive vx_max (mpc_node parameters ``adaptive_*``)."""

    window: int = param(20, 'solves in the failure-rate window for adaptive vx_max',
                        min=1, max=1000)
    fail_rate_high: float = param(0.30, 'failure rate above which vx_max shrinks',
                                  min=0.0, max=1.0)
    fail_rate_low: float = param(0.05, 'failure rate below which vx_max recovers',
                                 min=0.0, max=1.0)
    vx_shrink: float = param(0.9, 'vx_max factor per cycle at a high failure rate',
                             min=0.1, max=1.0)
    vx_grow: float = param(1.05, 'vx_max factor per cycle at a low failure rate, up '
                           'to the configured mpc_vx_max', min=1.0, max=2.0)
    vx_floor_ratio: float = param(0.3, 'adaptive vx_max never drops below this fraction '
                                  'of the configured mpc_vx_max', min=0.01, max=1.0)

    def validate(self) -> List[str]:
        """Cross-field problems (empty list when consistent)."""
        if self.fail_rate_low >= self.fail_rate_high:
            return ['adaptive_fail_rate_low must be < adaptive_fail_rate_high']
        return []


def clamp_command(command: Sequence[float], vx_max: float, vy_max: float, omega_max: float,
                  vx_min: float = 0.0, shape: str = 'box') -> Tuple[np.ndarray, bool]:
    """
    Clip ``(vx, vy, wz)`` to the limits; zero it if anything is non-finite.

    ``shape`` 'ellipse' also scales (vx, vy) onto (vx/vx_max)^2 + (vy/vy_max)^2 <= 1.
    Returns the safe command and whether it differs from the input.
    """
    cmd = np.asarray(command, dtype=float).reshape(3)
    if not np.isfinite(cmd).all():
        return np.zeros(3), True
    vx, vy = clamp_planar_velocity(cmd[0], cmd[1], vx_max, vy_max, shape, vx_min)
    safe = np.array([vx, vy, min(max(cmd[2], -omega_max), omega_max)])
    return safe, bool(np.any(safe != cmd))


class SoftHold:
    """Bridge a few failed solves with the decayed last good command, then zero."""

    def __init__(self, decay: float, max_cycles: int):
        self.decay, self.max_cycles = decay, max_cycles
        self._last_good: Optional[np.ndarray] = None
        self._held = 0

    @property
    def held(self) -> int:
        """Return how many failed solves in a row the last good command has bridged."""
        return self._held

    def good(self, command: np.ndarray) -> np.ndarray:
        """Record a successful command and return it."""
        self._last_good, self._held = np.array(command, dtype=float), 0
        return self._last_good.copy()

    def failed(self) -> np.ndarray:
        """Return the command for a failed solve: last good x decay^k, zero after max_cycles."""
        if self._last_good is None or self._held >= self.max_cycles:
            self._last_good = None
            return np.zeros(3)
        self._held += 1
        return self._last_good * self.decay ** self._held

    def clear(self) -> None:
        """Forget the last good command (after a stop)."""
        self._last_good, self._held = None, 0


class AdaptiveVxLimit:
    """
    Scale vx_max from the recent solve failure rate.

    Over the last ``window`` solves (once that many exist): a failure rate above
    ``high`` multiplies the effective limit by ``shrink`` (not below
    ``floor_ratio * ceiling``); a rate below ``low`` multiplies it by ``grow``
    (not above ``ceiling``, the configured mpc_vx_max).
    """

    def __init__(self, ceiling: float, window: int, high: float, low: float,
                 shrink: float, grow: float, floor_ratio: float):
        self.high, self.low, self.shrink, self.grow = high, low, shrink, grow
        self.floor_ratio = floor_ratio
        self._outcomes = deque(maxlen=window)
        self.ceiling = self.value = float(ceiling)

    @property
    def window(self) -> int:
        """Return the number of solves the failure rate is taken over."""
        return self._outcomes.maxlen

    @property
    def failure_rate(self) -> float:
        """Failure fraction in the window (0 when empty)."""
        return (1.0 - sum(self._outcomes) / len(self._outcomes)) if self._outcomes else 0.0

    def record(self, success: bool) -> bool:
        """Record one solve outcome; return True when the effective limit changed."""
        self._outcomes.append(bool(success))
        if len(self._outcomes) < self._outcomes.maxlen:
            return False
        old = self.value
        rate = self.failure_rate
        if rate > self.high:
            self.value = max(self.floor_ratio * self.ceiling, self.value * self.shrink)
        elif rate < self.low:
            self.value = min(self.ceiling, self.value * self.grow)
        return self.value != old


class Filter:
    """One stage after the command source: :meth:`apply` returns a command no less safe."""

    name = ''

    def __init__(self):
        self.last = PASS                 # what it did in the last cycle

    def apply(self, command: np.ndarray, proposal: Proposal, plan, limits) -> np.ndarray:
        """Return the filtered ``command`` (``proposal`` is the source's, unfiltered)."""
        raise NotImplementedError


class SoftHoldFilter(Filter):
    """Bridge a failed solve with the decayed last good command; forget it after a stop."""

    name = 'soft_hold'

    def __init__(self, cfg: SoftHoldConfig):
        super().__init__()
        self.hold = SoftHold(cfg.decay, cfg.cycles)

    def configure(self, cfg: SoftHoldConfig) -> None:
        """Take a new config (the command held so far is kept)."""
        self.hold.decay, self.hold.max_cycles = cfg.decay, cfg.cycles

    def apply(self, command, proposal, plan, limits):
        """Record a good solve's command; bridge a failed one; clear on any other source."""
        self.last = PASS
        if proposal.source != MPC:
            self.hold.clear()
            return command
        if proposal.failed:
            command = self.hold.failed()
            self.last = f'held ({self.hold.held} of {self.hold.max_cycles})' \
                if np.any(command) else 'zero'
        elif proposal.solved:
            command = self.hold.good(command)
        return command


class LimitFilter(Filter):
    """The clamp to the velocity limits, with the adaptive ``vx_max``."""

    name = 'limits'

    def __init__(self, cfg: AdaptiveLimitConfig, limits, yield_reverse_mps: float, counters):
        super().__init__()
        self._counters = counters
        self.adaptive = self._new_adaptive(cfg, limits)
        self._yield_reverse_mps = yield_reverse_mps

    @staticmethod
    def _new_adaptive(cfg: AdaptiveLimitConfig, limits) -> AdaptiveVxLimit:
        return AdaptiveVxLimit(limits.vx_max, cfg.window, cfg.fail_rate_high, cfg.fail_rate_low,
                               cfg.vx_shrink, cfg.vx_grow, cfg.vx_floor_ratio)

    def configure(self, cfg: AdaptiveLimitConfig, limits, yield_reverse_mps: float,
                  mode_changed: bool) -> None:
        """Take the adaptive limit's config, the active controller's limits (a new one resets)."""
        self._yield_reverse_mps = yield_reverse_mps
        a = self.adaptive
        if (mode_changed or limits.vx_max != a.ceiling or cfg.window != a.window
                or (a.high, a.low, a.shrink, a.grow, a.floor_ratio) != (
                    cfg.fail_rate_high, cfg.fail_rate_low, cfg.vx_shrink, cfg.vx_grow,
                    cfg.vx_floor_ratio)):
            self.adaptive = self._new_adaptive(cfg, limits)

    @property
    def vx_max(self) -> float:
        """Return the effective limit on vx (the adaptive one)."""
        return self.adaptive.value

    def clamp(self, command, state: NavState, limits):
        """Return ``command`` within the limits (YIELDING may step back), and whether clamped."""
        reverse = self._yield_reverse_mps if state is NavState.YIELDING else 0.0
        return clamp_command(command, self.adaptive.value, limits.vy_max, limits.omega_max,
                             vx_min=-reverse, shape=getattr(limits, 'velocity_limits', 'box'))

    def apply(self, command, proposal, plan, limits):
        """Learn from this cycle's solve, then clamp (YIELDING may step back)."""
        if proposal.solved is not None:
            self.adaptive.record(proposal.solved)
        safe, clamped = self.clamp(command, plan.state, limits)
        self.last = 'clamped' if clamped else PASS
        if clamped:
            self._counters['clamped_commands'] += 1
        return safe


class MonitorFilter(Filter):
    """The collision monitor on every command of a state in which the robot may move."""

    name = 'collision_monitor'

    def __init__(self, cfg: CollisionMonitorConfig, robot_radius: float, rate_hz: float,
                 counters):
        super().__init__()
        self.monitor = CollisionMonitor(cfg, robot_radius, rate_hz)
        self._counters = counters

    def configure(self, cfg: CollisionMonitorConfig, robot_radius: float,
                  rate_hz: float) -> None:
        """Take the monitor's config, the robot's radius and the control rate."""
        m = self.monitor
        m.config, m.robot_radius, m.rate_hz = cfg, robot_radius, rate_hz

    def verdict(self, command, plan, limits):
        """Return the monitor's verdict on ``command`` with this cycle's inputs (no record)."""
        discs = people_discs(plan.people_points, plan.moving, limits.N, limits.dt)
        return self.monitor.check(command, plan.odom.state, plan.obstacles, discs,
                                  limits.dt, plan.obstacle_age, limits.tau_v, limits.tau_w)

    def apply(self, command, proposal, plan, limits):
        """Return the monitor's command; its verdict goes on ``plan.monitor``."""
        self.last = PASS
        if plan.odom is None or plan.state not in MONITORED_STATES:
            return command
        verdict = self.verdict(command, plan, limits)
        plan.monitor = verdict
        if verdict.action not in ('ok', 'off'):
            self.last = verdict.action
            self._counters['monitor_interventions'] += 1
            plan.reason = f'{plan.reason}; {verdict.reason}' if plan.reason else verdict.reason
            plan.level = max(plan.level, WARN)
        return verdict.command


class EStopFilter(Filter):
    """Zero while the e-stop is active: the last word, read as the cycle ends."""

    name = 'estop'

    def __init__(self, stops):
        super().__init__()
        self._stops = stops

    def apply(self, command, proposal, plan, limits):
        """Return zero while the e-stop (:class:`.stops.StopLatch`) is active."""
        self.last = PASS
        if self._stops.estop:
            self.last = 'active'
            return np.zeros(3)
        return command
