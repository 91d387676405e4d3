"""
The command safety filters of mpc_node.

:func:`command_of` turns a plan into its command; :func:`clamp_command` is the final
clamp every command passes; :class:`SoftHold`
bridges a few failed solves; :class:`AdaptiveVxLimit` lowers vx_max while solves
fail often. The timing monitors (solve times, the cycle watchdog) are in :mod:`.monitors`.
"""

from collections import deque
from typing import Optional, Sequence, Tuple

import numpy as np

from .mpc.lag_model import clamp_planar_velocity

# How a plan becomes the published command (MPCNodeConfig.command_rule; docs/MPCC.md).
COMMAND_RULES = ('post_lag', 'u0')


def command_of(result, rule: str = 'u0') -> np.ndarray:
    """
    Return the command of a successful solve's plan under ``rule`` (:data:`COMMAND_RULES`).

    ``post_lag``: ``x_pred[1, 3:6]``, the predicted velocity after one lag step;
    ``u0``: ``u_opt[0, :3]``, the command the model gives the lagged base at stage 0.
    """
    if rule == 'u0':
        return np.asarray(result.u_opt, dtype=float)[0, :3].copy()
    return np.asarray(result.x_pred, dtype=float)[1, 3:6].copy()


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
