"""
MPCC: model predictive contouring control, the time-optimal tracker (docs/MPCC.md).

Plain Python (numpy + casadi). State x = [px, py, yaw, vx, vy, wz, theta] (NX = 7),
control u = [vx_cmd, vy_cmd, wz_cmd, v_theta] (NU = 4); see MPCC_spec sections 2-7.
Internally each stage also carries the previous control (so the jerk term is
stage-wise, as Fatrop needs); results expose only the spec's 7 states and 4 controls.
"""

from dataclasses import dataclass, field
from typing import List, Tuple

import casadi as ca
import numpy as np

from .config_fields import param
from .mpc_model import (build_stagewise_nlp, cold_guess_states, lag_gains, lag_step,
                        obstacle_cost, ParamLayout, poly_expr, SHARED_STRUCTURAL_FIELDS,
                        SolveInputs, stop_short_distance, TrackerBase, TrackerConfig)

NX, NU = 7, 4                 # spec state / control sizes
_NXA = NX + NU                # stage state incl. the previous control


@dataclass
class MPCCConfig(TrackerConfig):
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
    Q_yaw_align: float = param(5.0, 'face-the-path-tangent weight Q_psi', min=0.0, max=1e5)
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


@dataclass
class MPCCResult:
    """One MPCC solve. On failure: success False, zero controls, held state."""

    success: bool
    x_pred: np.ndarray        # (N+1, 7) [px, py, yaw, vx, vy, wz, theta]
    u_opt: np.ndarray         # (N, 4) [vx_cmd, vy_cmd, wz_cmd, v_theta]
    cost: float
    solve_time_ms: float
    iterations: int
    status: str
    progress_m: float = 0.0   # theta_N - theta_0
    contour_error_m: float = 0.0  # max |e_c| over the horizon
    lag_error_m: float = 0.0  # max |e_l| over the horizon
    obstacles_used: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    ref_point: np.ndarray = field(default_factory=lambda: np.zeros(2))  # p(theta_0)
    path_status: str = ''     # how the path fit read the path ('ok' or the degenerate case)


def _path_errors(px, py, cx, cy, length, theta):
    """Contouring and lag errors (spec section 4) and the path's unit tangent at theta."""
    xr, dxr = poly_expr(cx, theta, length)
    yr, dyr = poly_expr(cy, theta, length)
    norm = ca.sqrt(dxr ** 2 + dyr ** 2 + 1e-9)
    cos_phi, sin_phi = dxr / norm, dyr / norm
    ex, ey = px - xr, py - yr
    e_c = sin_phi * ex - cos_phi * ey        # lateral, perpendicular to the path
    e_l = cos_phi * ex + sin_phi * ey        # longitudinal, along the path
    return e_c, e_l, cos_phi, sin_phi


class MPCCTracker(TrackerBase):
    """Contouring MPC: minimum-time progress along the fitted path, with obstacle barrier."""

    CONFIG_CLS = MPCCConfig
    RESULT_CLS = MPCCResult
    STRUCTURAL_FIELDS = SHARED_STRUCTURAL_FIELDS + ('poly_degree',)
    NX, NU, RESULT_NX = _NXA, NU, NX

    def _fit_settings(self) -> Tuple[int, float, float, float]:
        cfg = self.config
        return cfg.poly_degree, cfg.fit_window_m, cfg.fit_near_weight_m, cfg.fit_corner_window_m

    def _reach_m(self) -> float:
        return self.config.vtheta_max * self.config.N * self.config.dt

    @staticmethod
    def _build(config: MPCCConfig):
        N, dt, M, d = config.N, config.dt, config.max_obs_constraints, config.poly_degree
        lag_v, lag_w = lag_gains(dt, config.tau_v, config.tau_w)
        layout = ParamLayout()
        for name, size in (('x0', _NXA), ('cx', d + 1), ('cy', d + 1), ('L', 1),
                           ('w_c', 1), ('w_l', 1), ('Q_psi', 1), ('q', 1), ('q_T', 1),
                           ('q_stage', 1), ('R', NU), ('R_jerk', 1), ('W_obs', 1),
                           ('alpha', 1), ('r', 1), ('yaw_goal', 1), ('w_goal', 1),
                           ('goal_blend', 1)):
            layout.add(name, size)
        layout.add('obs', M, 2)
        p, P = layout.build()                   # P: named views of the NLP parameter p
        # One stage written once as casadi Functions of (x, u, p), then applied per stage.
        x, u = ca.SX.sym('x', _NXA), ca.SX.sym('u', NU)
        e_c, e_l, cos_phi, sin_phi = _path_errors(x[0], x[1], P['cx'], P['cy'], P['L'], x[6])
        barrier_sum = obstacle_cost(x[0], x[1], P['obs'], P['W_obs'], P['alpha'], P['r'])
        cos_yaw_err = ca.cos(x[2]) * cos_phi + ca.sin(x[2]) * sin_phi     # cos(yaw - phi)
        beta = P['goal_blend']                                   # extension, 0 in transit
        stage = ca.Function('stage', [x, u, p], [
            P['w_c'] * e_c ** 2                                  # stay on the path
            + P['w_l'] * e_l ** 2                                # theta stays honest
            + P['Q_psi'] * ((1 - beta) * (1 - cos_yaw_err)       # face the tangent
                            + beta * (1 - ca.cos(x[2] - P['yaw_goal'])))
            - P['q'] * u[3] * dt                                 # reward progress speed
            - P['q_stage'] * x[6] * dt                           # extension: reward theta_k
            + ca.dot(P['R'], u ** 2)                             # u' R u
            + barrier_sum])                                      # obstacle barrier
        jerk = ca.Function('jerk', [x, u, p], [P['R_jerk'] * ca.sumsqr(u - x[NX:])])
        terminal = ca.Function('terminal', [x, p], [
            2 * P['w_c'] * e_c ** 2 + P['w_l'] * e_l ** 2
            - P['q_T'] * x[6]                                    # pull theta_N to s_max
            - P['q_stage'] * x[6] * dt
            + P['w_goal'] * (1 - ca.cos(x[2] - P['yaw_goal']))   # face the goal heading
            + barrier_sum])
        dynamics = ca.Function('f', [x, u], [ca.vertcat(
            *lag_step(x, u, lag_v, lag_w, dt),                   # spec section 2
            x[6] + u[3] * dt,                                    # theta+ = theta + v_th dt
            u)])                                                 # previous control

        def horizon(sym, p_graph, views):
            """Build the whole horizon from the stage functions (SX expanded, MX jit)."""
            X = [sym.sym(f'x{k}', _NXA) for k in range(N + 1)]
            U = [sym.sym(f'u{k}', NU) for k in range(N)]
            cost = terminal(X[N], p_graph)
            gaps = [X[0] - views['x0']]                          # x_0 = [state, theta=0]
            for k in range(N):
                cost += stage(X[k], U[k], p_graph)
                if k >= 1:
                    cost += jerk(X[k], U[k], p_graph)            # ||u_k - u_{k-1}||^2
                gaps.append(X[k + 1] - dynamics(X[k], U[k]))
            return X, U, cost, gaps
        return build_stagewise_nlp(config, _NXA, NU, layout, horizon, 'mpcc'), layout

    def _initial_state(self, inputs: SolveInputs) -> np.ndarray:
        prev_u = np.zeros(NU)
        return np.concatenate([inputs.state, [0.0], prev_u])

    def _param_values(self, inputs: SolveInputs) -> dict:
        cfg, fit = self.config, inputs.fit
        return {'x0': self._initial_state(inputs), 'cx': fit.cx, 'cy': fit.cy,
                'L': fit.length, 'w_c': cfg.w_contour, 'w_l': cfg.w_lag,
                'Q_psi': cfg.Q_yaw_align, 'q': cfg.q_progress, 'q_T': cfg.q_progress_terminal,
                'q_stage': cfg.q_progress_stage,
                'R': [cfg.R_vx, cfg.R_vy, cfg.R_omega, cfg.R_vtheta], 'R_jerk': cfg.R_jerk,
                'W_obs': cfg.W_obs_sigmoid, 'alpha': cfg.obs_alpha, 'r': cfg.obs_r,
                'yaw_goal': inputs.goal_yaw, 'w_goal': inputs.goal_yaw_weight,
                'goal_blend': self._goal_blend(inputs), 'obs': inputs.obstacles}

    def _goal_blend(self, inputs: SolveInputs) -> float:
        """Extension: beta = w_goal / Q_goal_yaw moves the stage yaw target to the goal."""
        if self.config.Q_goal_yaw <= 0.0:
            return 0.0
        return float(min(1.0, inputs.goal_yaw_weight / self.config.Q_goal_yaw))

    def _bounds(self, inputs: SolveInputs):
        """Box constraints (spec section 5); limits and s_max are per-solve values."""
        lim, cfg = self._limits, self.config
        x_lo = np.full(_NXA, -np.inf)
        x_hi = np.full(_NXA, np.inf)
        x_lo[6], x_hi[6] = 0.0, inputs.fit.s_max                    # 0 <= theta <= s_max
        u_lo = np.array([0.0, -lim['vy_max'], -lim['omega_max'], 0.0])
        u_hi = np.array([lim['vx_max'], lim['vy_max'], lim['omega_max'], cfg.vtheta_max])
        n = cfg.N
        lbw = self._nlp.pack(np.tile(x_lo, (n + 1, 1)), np.tile(u_lo, (n, 1)))
        ubw = self._nlp.pack(np.tile(x_hi, (n + 1, 1)), np.tile(u_hi, (n, 1)))
        return lbw, ubw

    def _cold_guess(self, inputs: SolveInputs):
        """Theta advances at v_theta_max, but stops short of obstacles on the path."""
        cfg, fit = self.config, inputs.fit
        stop = stop_short_distance(fit, inputs.obstacles, inputs.n_obstacles,
                                   cfg.obs_r + 0.1)
        theta = np.minimum(np.arange(cfg.N + 1) * cfg.dt * cfg.vtheta_max,
                           min(stop, fit.s_max))
        phys, u3 = cold_guess_states(inputs, theta, cfg.dt, self._limits['vx_max'])
        x = np.zeros((cfg.N + 1, _NXA))
        x[:, :6], x[:, 6] = phys, theta
        u = np.column_stack([u3, np.diff(theta) / cfg.dt])
        x[1:, NX:] = u
        return x, u

    def _rebase(self, x, u, inputs: SolveInputs):
        """Shifted guess: theta is measured from the new closest point, so re-zero it."""
        x = x.copy()
        x[:, 6] = np.clip(x[:, 6] - x[0, 6], 0.0, inputs.fit.s_max)
        return x, u

    def _result(self, inputs, x, u, sol, solve_ms) -> MPCCResult:
        fit = inputs.fit
        theta = x[:, 6]
        pos, tan = fit.point(theta), fit.tangent(theta)
        ex, ey = x[:, 0] - pos[:, 0], x[:, 1] - pos[:, 1]
        e_c = tan[:, 1] * ex - tan[:, 0] * ey
        e_l = tan[:, 0] * ex + tan[:, 1] * ey
        return MPCCResult(True, x[:, :NX].copy(), u.copy(), sol.cost, solve_ms,
                          sol.iterations, sol.status, float(theta[-1] - theta[0]),
                          float(np.max(np.abs(e_c))), float(np.max(np.abs(e_l))),
                          inputs.obstacles[:inputs.n_obstacles].copy(), fit.point(theta[0]),
                          fit.status)
