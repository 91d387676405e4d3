"""MPCC, the time-optimal contouring MPC: the public names (see :mod:`.control.mpc.mpcc`)."""

from .control.mpc.mpcc import MPCCConfig, MPCCResult, MPCCTracker

__all__ = ['MPCCConfig', 'MPCCResult', 'MPCCTracker']
