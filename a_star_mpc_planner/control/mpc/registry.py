"""
The one module that knows every tracker: mode -> (config class, tracker class, ROS prefix).

Shared fields (:class:`~.base.TrackerConfig`) carry the ``mpc_`` prefix in every mode
and are the same ParamSpec objects in every group.
"""

from typing import Callable, Dict, NamedTuple

from ...common.param_fields import param_specs
from .base import TrackerConfig
from .mpcc import MPCCConfig, MPCCTracker
from .tracking import MPCConfig, MPCTracker

SHARED_PREFIX = 'mpc_'


class TrackerEntry(NamedTuple):
    """A mode's config class, tracker class and the ROS prefix of its own fields."""

    config_cls: type
    tracker_cls: type
    prefix: str


TRACKERS: Dict[str, TrackerEntry] = {
    'contouring': TrackerEntry(MPCCConfig, MPCCTracker, 'mpcc_'),
    'tracking': TrackerEntry(MPCConfig, MPCTracker, 'mpc_'),
}
MODES = tuple(TRACKERS)


def tracker_param_specs() -> Dict[str, tuple]:
    """Return each mode's ParamSpecs: its own fields with its prefix, then the shared ones."""
    shared = param_specs(TrackerConfig, SHARED_PREFIX)
    return {mode: param_specs(entry.config_cls, entry.prefix, exclude=TrackerConfig) + shared
            for mode, entry in TRACKERS.items()}


def parameter_groups() -> Dict[str, tuple]:
    """Return ``{mode: (default config, specs)}`` for a node's ParameterRegistry."""
    specs = tracker_param_specs()
    return {mode: (entry.config_cls(), specs[mode]) for mode, entry in TRACKERS.items()}


def tracker_factories() -> Dict[str, Callable]:
    """Map each mode to the tracker class, built from its config."""
    return {mode: entry.tracker_cls for mode, entry in TRACKERS.items()}


def make_tracker(mode: str, config=None):
    """Build the tracker of ``mode`` (its default config when ``config`` is None)."""
    return TRACKERS[mode].tracker_cls(config)
