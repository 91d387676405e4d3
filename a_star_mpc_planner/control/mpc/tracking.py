"""
Tracking MPC: follow a reference that moves along the path at ``v_ref``.

State x = [px, py, yaw, vx, vy, wz] (6), control u = [vx_cmd, vy_cmd, wz_cmd] (3).
The shared parts (lag model, bounds, yaw, effort, jerk, barrier, goal heading) are in
:mod:`.base`; here are the reference r_k = p(s_k), s_k = min(v_ref k dt, s_max), sampled
from the fitted path each solve (a per-stage parameter), and the position term.
"""

from dataclasses import dataclass, replace
import math
from typing import Tuple

import numpy as np

from ...common.param_fields import param
from .base import SolveInputs, ControllerBase, ControllerConfig, ControllerResult
from .obstacles import stop_short_distance


@dataclass
class MPCConfig(ControllerConfig):
    """Tracking MPC tuning (ROS names: ``mpc_`` + field)."""

    v_ref: float = param(0.30, 'cruise speed of the reference along the path [m/s]',
                         min=0.0, max=5.0)
    Q_pos: float = param(20.0, 'stage weight on the distance to the reference point',
                         min=0.0, max=1e6)
    Q_pos_terminal: float = param(40.0, 'terminal weight on the distance to the reference',
                                  min=0.0, max=1e6)
    Q_yaw: float = param(2.0, 'weight on facing the path tangent at the reference',
                         min=0.0, max=1e5)
    Q_goal_yaw: float = param(40.0, 'max terminal goal-heading weight (node ramps it in)',
                              min=0.0, max=1e5)

    def cruise_speed(self) -> float:
        """Return the cruise speed in force: min(v_ref, vx_max)."""
        return min(self.v_ref, self.vx_max)

    def in_force(self) -> 'MPCConfig':
        """
        Return this config with its cruise speed capped at vx_max.

        So a lower mpc_vx_max is always accepted at run time; the diagnostics show the
        capped speed as ``v_ref_eff``.
        """
        if self.v_ref > self.vx_max:
            return replace(self, v_ref=self.cruise_speed())
        return self


class MPCResult(ControllerResult):
    """
    One tracking-MPC solve: x_pred (N+1, 6) [px, py, yaw, vx, vy, wz], u_opt (N, 3).

    progress_m = arc length of the path point nearest the predicted end; ref_point = r_1;
    e_c / e_l from r_k.
    """


class MPCTracker(ControllerBase):
    """Reference-tracking MPC with the shared lag model and obstacle barrier."""

    CONFIG_CLS = MPCConfig
    RESULT_CLS = MPCResult
    NAME = 'mpc'
    YAW_WEIGHT_FIELD = 'Q_yaw'
    REF_POINT_STAGE = 1

    def _reach_m(self) -> float:
        return self.config.v_ref * self.config.N * self.config.dt

    def _fit_settings(self) -> Tuple[int, float, float, float]:
        return 3, self._reach_m() + 0.5, 1.5, 0.8

    @classmethod
    def _add_params(cls, layout, config) -> None:
        layout.add('Q_pos', 1)
        layout.add('Q_pos_T', 1)
        layout.add('ref', 4, per_stage=True)           # x_r, y_r, cos(phi), sin(phi)

    @staticmethod
    def _reference(x, P) -> tuple:
        return tuple(P['ref'][i] for i in range(4))    # r_k = p(s_k) and its tangent

    @staticmethod
    def _stage_terms(x, u, P, ref, dt):
        return {'position': P['Q_pos'] * ((x[0] - ref.x) ** 2 + (x[1] - ref.y) ** 2)}

    @staticmethod
    def _terminal_terms(x, P, ref, dt):
        return {'position': P['Q_pos_T'] * ((x[0] - ref.x) ** 2 + (x[1] - ref.y) ** 2)}

    def _reference_arclength(self, inputs: SolveInputs) -> np.ndarray:
        """
        Return the reference s_k = min(v_ref k dt, s_max, s_stop), halting short of obstacles.

        Without s_stop a reference running through an obstacle on the path pulls the
        plan against the barrier, and the solver crawls (100+ iterations, see MPCC.md).
        """
        cfg = self.config
        s_stop = stop_short_distance(inputs.fit, inputs.obstacles, inputs.n_obstacles,
                                     cfg.obs_r + 0.1)
        return np.minimum(np.arange(cfg.N + 1) * cfg.dt * cfg.v_ref,
                          min(inputs.fit.s_max, s_stop))

    _guess_arclength = _reference_arclength            # the cold guess follows r_k

    def _controller_param_values(self, inputs: SolveInputs) -> dict:
        cfg, fit = self.config, inputs.fit
        s = self._reference_arclength(inputs)
        ref = np.hstack([fit.point(s), fit.tangent(s)])
        if fit.s_max <= 0.0:                                   # hold: face the robot's way
            ref[:, 2:] = [math.cos(inputs.state[2]), math.sin(inputs.state[2])]
        return {'Q_pos': cfg.Q_pos, 'Q_pos_T': cfg.Q_pos_terminal, 'ref': ref}

    def _reference_points(self, inputs: SolveInputs, x):
        s = self._reference_arclength(inputs)
        return inputs.fit.point(s), inputs.fit.tangent(s)

    def _progress_m(self, inputs: SolveInputs, x) -> float:
        fit = inputs.fit
        grid = np.linspace(0.0, max(fit.s_max, 1e-9), 100)
        return float(grid[np.argmin(np.linalg.norm(fit.point(grid) - x[-1, :2], axis=1))])
