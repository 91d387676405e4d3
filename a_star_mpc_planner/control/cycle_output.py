"""
What one control cycle of the navigator decides: the state, the level and the command.

The ROS node publishes a :class:`CycleOutput` (the command, ``navigation/state`` and the
diagnostics); the levels are those of ``diagnostic_msgs/DiagnosticStatus``.
"""

from dataclasses import dataclass, field
import enum
from typing import Dict, Optional

import numpy as np

# Diagnostic levels (same values as diagnostic_msgs/DiagnosticStatus).
OK, WARN, ERROR = 0, 1, 2


class NavState(str, enum.Enum):
    """The navigation state published on ``navigation/state``."""

    IDLE = 'IDLE'
    NAVIGATING = 'NAVIGATING'
    ALIGNING = 'ALIGNING'
    GOAL_REACHED = 'GOAL_REACHED'
    STOPPED = 'STOPPED'
    NO_PROGRESS = 'NO_PROGRESS'
    YIELDING = 'YIELDING'


@dataclass
class CycleOutput:
    """What one control cycle decided; the node publishes it."""

    command: np.ndarray                       # (vx, vy, wz) body frame, safe to publish
    state: NavState
    reason: str = ''                          # why STOPPED (or what went wrong)
    level: int = OK
    result: object = None                     # tracker result when a solve ran
    prediction: Optional[np.ndarray] = None   # its x_pred, when the solve succeeded
    diagnostics: Dict[str, str] = field(default_factory=dict)
    generation: int = 0                       # stop generation it was planned in
    moving_predictions: Optional[np.ndarray] = None   # (n, N+1, 3) discs given to the solve
