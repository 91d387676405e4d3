"""
Odometry delay compensation for mpc_node, in plain Python (no rclpy).

Odometry arrives late (20-50 ms on a real robot) and the command takes effect only after
the solve. :class:`DelayCompensator` keeps the commands sent recently and predicts the
measured state forward, through the spec's lag model (:func:`~.mpc.lag_model.
lag_rollout`), from the time it was measured to the time the next command takes effect:
the odometry's age plus the expected solve time (the recent median).
"""

from collections import deque
from dataclasses import dataclass
import math
from typing import Optional

import numpy as np

from ..common.param_fields import param
from .mpc.lag_model import lag_rollout

HISTORY_S = 1.0               # commands kept for the rollout [s]


@dataclass
class DelayConfig:
    """Odometry delay compensation (mpc_node parameters)."""

    compensate_odom_delay: bool = param(
        True, 'predict the odometry state forward (lag model, the commands sent) by its age '
        'plus the solve time before each solve')
    delay_includes_solve_time: bool = param(
        True, 'add the median solve time to the compensated delay (off when the plant waits '
        'for the solve, as in the in-process benchmark)')
    max_compensated_delay_s: float = param(
        0.3, 'cap on the compensated delay; older odometry is used as it is [s]',
        min=0.0, max=5.0)


class DelayCompensator:
    """Record the commands sent; predict a measured state to when the next command acts."""

    def __init__(self, config: Optional[DelayConfig] = None):
        self.config = config or DelayConfig()
        self._commands = deque()
        self.last_delay_s = 0.0

    def record(self, now: float, command) -> None:
        """Note that ``command`` (vx, vy, wz) was sent at ``now``."""
        self._commands.append((float(now), np.asarray(command, dtype=float).copy()))
        while self._commands and self._commands[0][0] < now - HISTORY_S:
            self._commands.popleft()

    def reset(self) -> None:
        """Forget the commands (after a stop the robot is at rest)."""
        self._commands.clear()

    def predict(self, state, measured_at: float, now: float, solve_s: float, tau_v: float,
                tau_w: float) -> np.ndarray:
        """
        Return ``state`` measured at ``measured_at`` predicted to ``now`` (+ the solve time).

        Off, without a command history, or with a delay that is not finite or beyond
        ``max_compensated_delay_s``, the state is returned unchanged.
        """
        cfg = self.config
        state = np.asarray(state, dtype=float)
        solve = solve_s if cfg.delay_includes_solve_time and math.isfinite(solve_s) else 0.0
        delay = now - measured_at + max(solve, 0.0)
        self.last_delay_s = 0.0
        if (not cfg.compensate_odom_delay or not self._commands or not math.isfinite(delay)
                or delay <= 0.0 or delay > cfg.max_compensated_delay_s):
            return state
        self.last_delay_s = delay
        times = [t for t, _ in self._commands]
        commands = [c for _, c in self._commands]
        return np.array(lag_rollout(state, times, commands, measured_at, measured_at + delay,
                                    tau_v, tau_w))
