"""The reference-tracking MPC: the public names (see :mod:`.trackers.tracking`)."""

from .trackers.tracking import MPCConfig, MPCResult, MPCTracker

__all__ = ['MPCConfig', 'MPCResult', 'MPCTracker']
