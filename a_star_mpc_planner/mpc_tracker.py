"""The reference-tracking MPC: the public names (see :mod:`.control.mpc.tracking`)."""

from .control.mpc.tracking import MPCConfig, MPCResult, MPCTracker

__all__ = ['MPCConfig', 'MPCResult', 'MPCTracker']
