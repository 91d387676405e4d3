"""
MPCC: model predictive contouring control, the time-optimal controller (docs/MPCC.md).

State x = [px, py, yaw, vx, vy, wz, theta] (7), control u = [vx_cmd, vy_cmd, wz_cmd,
v_theta] (4); see docs/MPCC.md section 1. The shared parts (lag model, bounds, yaw,
effort, jerk, barrier, goal heading) are in :mod:`.base`; here are theta, the path
polynomial's parameters and the contouring, lag and progress terms.
"""

from dataclasses import dataclass
from typing import List, Tuple

import numpy as np

from ...common.param_fields import param
from .base import (SHARED_STRUCTURAL_FIELDS, SolveInputs, ControllerBase, ControllerConfig,
                   ControllerResult)
from .obstacles import stop_short_distance
from .path_fit import poly_path_reference

THETA = 6                     # index of theta in the state


@dataclass
class MPCCConfig(ControllerConfig):
    """MPCC tuning (ROS names: ``mpcc_`` + field; shared fields: ``mpc_`` + field)."""

    vtheta_max: float = param(0.55, 'max progress speed v_theta [m/s]', min=0.0, max=5.0)
    w_contour: float = param(300.0, 'contouring (lateral) error weight w_c', min=0.0,
                             max=1e6)
    w_lag: float = param(60.0, 'lag (longitudinal) error weight w_l', min=0.0, max=1e6)
    q_progress: float = param(2.0, 'stage progress-speed reward q (x v_theta x dt)', min=0.0,
                              max=1e5)
    q_progress_terminal: float = param(60.0, 'terminal progress reward q_T (x theta_N)',
                                       min=0.0, max=1e5)
    q_progress_stage: float = param(
        20.0, 'extension: reward on every stage theta_k (x dt), rewards arriving sooner',
        min=0.0, max=1e5)
    Q_yaw_align: float = param(40.0, 'face-the-path-tangent weight Q_psi (spec value; walk '
                               'facing where you go)', min=0.0, max=1e5)
    Q_goal_yaw: float = param(40.0, 'max terminal goal-heading weight (node ramps it in)',
                              min=0.0, max=1e5)
    R_vtheta: float = param(0.1, 'effort weight on v_theta', min=0.0, max=1e4)
    poly_degree: int = param(3, 'local path polynomial degree d', min=1, max=7)
    fit_window_m: float = param(3.0, 'extension: arc length of path fitted each solve [m]',
                                min=0.2, max=50.0)
    fit_near_weight_m: float = param(
        1.5, 'extension: fit weight decay length exp(-s/this) [m]; 0 = uniform', min=0.0,
        max=50.0)
    fit_corner_window_m: float = param(
        0.8, 'extension: end the fit window this far past a turn > 45 deg [m]; 0 = off',
        min=0.0, max=50.0)

    def validate(self) -> List[str]:
        """Cross-field problems (an empty list when the config is usable)."""
        problems = super().validate()
        if self.fit_window_m < self.vtheta_max * self.N * self.dt * 0.5:
            problems.append('mpcc fit_window_m should cover at least half the horizon reach '
                            f'({self.vtheta_max * self.N * self.dt * 0.5:.2f} m)')
        return problems


class MPCCResult(ControllerResult):
    """
    One MPCC solve: x_pred (N+1, 7) [px, py, yaw, vx, vy, wz, theta], u_opt (N, 4).

    progress_m = theta_N - theta_0; ref_point = p(theta_0); e_c / e_l from p(theta_k).
    """


class MPCCTracker(ControllerBase):
    """Contouring MPC: minimum-time progress along the fitted path, with obstacle barrier."""

    CONFIG_CLS = MPCCConfig
    RESULT_CLS = MPCCResult
    NAME = 'mpcc'
    STRUCTURAL_FIELDS = SHARED_STRUCTURAL_FIELDS + ('poly_degree',)
    EXTRA_STATES = ('theta',)
    EXTRA_CONTROLS = ('v_theta',)
    YAW_WEIGHT_FIELD = 'Q_yaw_align'
    EXTRA_EFFORT_FIELDS = ('R_vtheta',)

    def _fit_settings(self) -> Tuple[int, float, float, float]:
        cfg = self.config
        return cfg.poly_degree, cfg.fit_window_m, cfg.fit_near_weight_m, cfg.fit_corner_window_m

    def _reach_m(self) -> float:
        return self.config.vtheta_max * self.config.N * self.config.dt

    @classmethod
    def _add_params(cls, layout, config) -> None:
        d = config.poly_degree
        for name, size in (('cx', d + 1), ('cy', d + 1), ('L', 1), ('w_c', 1), ('w_l', 1),
                           ('q', 1), ('q_T', 1), ('q_stage', 1)):
            layout.add(name, size)

    @staticmethod
    def _reference(x, P) -> tuple:
        return poly_path_reference(P['cx'], P['cy'], P['L'], x[THETA])   # p(theta)

    @staticmethod
    def _stage_terms(x, u, P, ref, dt):
        return {'contour': P['w_c'] * ref.e_c ** 2,                # stay on the path
                'lag': P['w_l'] * ref.e_l ** 2,                    # theta stays honest
                'progress': -P['q'] * u[3] * dt                    # reward progress speed
                - P['q_stage'] * x[THETA] * dt}                    # extension: theta_k

    @staticmethod
    def _terminal_terms(x, P, ref, dt):
        return {'contour': 2 * P['w_c'] * ref.e_c ** 2, 'lag': P['w_l'] * ref.e_l ** 2,
                'progress': -P['q_T'] * x[THETA]                   # pull theta_N to s_max
                - P['q_stage'] * x[THETA] * dt}

    @staticmethod
    def _extra_dynamics(x, u, dt):
        return [x[THETA] + u[3] * dt]                              # theta+ = theta + v_th dt

    def _controller_param_values(self, inputs: SolveInputs) -> dict:
        cfg, fit = self.config, inputs.fit
        return {'cx': fit.cx, 'cy': fit.cy, 'L': fit.length, 'w_c': cfg.w_contour,
                'w_l': cfg.w_lag, 'q': cfg.q_progress, 'q_T': cfg.q_progress_terminal,
                'q_stage': cfg.q_progress_stage}

    def _extra_bounds(self, inputs: SolveInputs):
        """0 <= theta <= s_max (a per-solve value), 0 <= v_theta <= v_theta_max."""
        return (0.0,), (inputs.fit.s_max,), (0.0,), (self.config.vtheta_max,)

    def _guess_arclength(self, inputs: SolveInputs) -> np.ndarray:
        """Theta advances at v_theta_max, but stops short of obstacles on the path."""
        cfg, fit = self.config, inputs.fit
        stop = stop_short_distance(fit, inputs.obstacles, inputs.n_obstacles,
                                   cfg.obs_r + 0.1)
        return np.minimum(np.arange(cfg.N + 1) * cfg.dt * cfg.vtheta_max,
                          min(stop, fit.s_max))

    def _extra_guess(self, s: np.ndarray):
        return s[:, None], (np.diff(s) / self.config.dt)[:, None]

    def _rebase(self, x, u, inputs: SolveInputs):
        """Shifted guess: theta is measured from the new closest point, so re-zero it."""
        x = x.copy()
        x[:, THETA] = np.minimum(np.maximum(x[:, THETA] - x[0, THETA], 0.0), inputs.fit.s_max)
        return x, u

    def _reference_points(self, inputs: SolveInputs, x):
        theta = x[:, THETA]
        return inputs.fit.point(theta), inputs.fit.tangent(theta)

    def _progress_m(self, inputs: SolveInputs, x) -> float:
        return float(x[-1, THETA] - x[0, THETA])
