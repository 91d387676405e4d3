"""Controller-config doubles for navigator tests: the fields the navigator reads."""

from dataclasses import dataclass

from a_star_mpc_planner.control.mpc.config import ControllerConfig
from a_star_mpc_planner.control.mpc.tracking import MPCConfig


@dataclass
class LimitsConfig:
    """The controller-config fields the navigator reads."""

    vx_max: float = 0.5
    vy_max: float = 0.2
    omega_max: float = 1.0
    Q_goal_yaw: float = 40.0
    N: int = 10
    obs_r: float = 0.3
    dt: float = 0.1
    tau_v: float = 0.15
    tau_w: float = 0.1
    cruise_speed = ControllerConfig.cruise_speed     # the real configs' interface
    in_force = ControllerConfig.in_force


@dataclass
class TrackingLimitsConfig(LimitsConfig):
    """The tracking config adds the cruise speed."""

    v_ref: float = 0.3
    cruise_speed = MPCConfig.cruise_speed
    in_force = MPCConfig.in_force
