"""
The one module that knows every controller: mode -> (config class, controller class, ROS prefix).

Shared fields (:class:`~.base.ControllerConfig`) carry the ``mpc_`` prefix in every mode
and are the same ParamSpec objects in every group.
"""

from typing import Callable, Dict, NamedTuple

from ...common.param_fields import param_specs
from .base import ControllerConfig
from .mpcc import MPCCConfig, MPCCTracker
from .tracking import MPCConfig, MPCTracker

SHARED_PREFIX = 'mpc_'


class ControllerEntry(NamedTuple):
    """A mode's config class, controller class and the ROS prefix of its own fields."""

    config_cls: type
    controller_cls: type
    prefix: str


CONTROLLERS: Dict[str, ControllerEntry] = {
    'contouring': ControllerEntry(MPCCConfig, MPCCTracker, 'mpcc_'),
    'tracking': ControllerEntry(MPCConfig, MPCTracker, 'mpc_'),
}
MODES = tuple(CONTROLLERS)


def controller_param_specs() -> Dict[str, tuple]:
    """Return each mode's ParamSpecs: its own fields with its prefix, then the shared ones."""
    shared = param_specs(ControllerConfig, SHARED_PREFIX)
    return {mode: param_specs(entry.config_cls, entry.prefix, exclude=ControllerConfig) + shared
            for mode, entry in CONTROLLERS.items()}


def parameter_groups() -> Dict[str, tuple]:
    """Return ``{mode: (default config, specs)}`` for a node's ParameterRegistry."""
    specs = controller_param_specs()
    return {mode: (entry.config_cls(), specs[mode]) for mode, entry in CONTROLLERS.items()}


def controller_factories() -> Dict[str, Callable]:
    """Map each mode to the controller class, built from its config."""
    return {mode: entry.controller_cls for mode, entry in CONTROLLERS.items()}


def make_controller(mode: str, config=None):
    """Build the controller of ``mode`` (its default config when ``config`` is None)."""
    return CONTROLLERS[mode].controller_cls(config)
