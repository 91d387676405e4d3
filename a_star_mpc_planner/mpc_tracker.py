"""
Tracking MPC: follow a reference that moves along the path at ``v_ref``.

Plain Python (numpy + casadi). State x = [px, py, yaw, vx, vy, wz] (NX = 6), control
u = [vx_cmd, vy_cmd, wz_cmd] (NU = 3). Same lag model, path fit and obstacle barrier as
the MPCC (:mod:`a_star_mpc_planner.mpc_model`); the reference r_k = p(s_k) with
s_k = min(v_ref k dt, s_max) is sampled from the fitted path each solve.
"""

from dataclasses import dataclass, field
import math
from typing import Tuple

import casadi as ca
import numpy as np

from .config_fields import param
from .mpc_model import (build_stagewise_nlp, cold_guess_states, lag_gains, lag_step,
                        obstacle_cost, ParamLayout, SolveInputs, stop_short_distance,
                        TrackerBase, TrackerConfig)

NX, NU = 6, 3
_NXA = NX + NU                # stage state incl. the previous control


@dataclass
class MPCConfig(TrackerConfig):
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


@dataclass
class MPCResult:
    """One tracking-MPC solve. On failure: success False, zero controls, held state."""

    success: bool
    x_pred: np.ndarray        # (N+1, 6) [px, py, yaw, vx, vy, wz]
    u_opt: np.ndarray         # (N, 3) [vx_cmd, vy_cmd, wz_cmd]
    cost: float
    solve_time_ms: float
    iterations: int
    status: str
    progress_m: float = 0.0   # arc length of the path point nearest the predicted end
    contour_error_m: float = 0.0  # max |lateral error| to the reference over the horizon
    lag_error_m: float = 0.0  # max |along-path error| to the reference over the horizon
    obstacles_used: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    ref_point: np.ndarray = field(default_factory=lambda: np.zeros(2))  # r_1
    path_status: str = ''


class MPCTracker(TrackerBase):
    """Reference-tracking MPC with the shared lag model and obstacle barrier."""

    CONFIG_CLS = MPCConfig
    RESULT_CLS = MPCResult
    NX, NU, RESULT_NX = _NXA, NU, NX

    def _reach_m(self) -> float:
        return self.config.v_ref * self.config.N * self.config.dt

    def _fit_settings(self) -> Tuple[int, float, float, float]:
        return 3, self._reach_m() + 0.5, 1.5, 0.8

    @staticmethod
    def _build(config: MPCConfig):
        N, dt, M = config.N, config.dt, config.max_obs_constraints
        lag_v, lag_w = lag_gains(dt, config.tau_v, config.tau_w)
        layout = ParamLayout()
        for name, size in (('x0', _NXA), ('Q_pos', 1), ('Q_pos_T', 1), ('Q_yaw', 1),
                           ('R', NU), ('R_jerk', 1), ('W_obs', 1), ('alpha', 1), ('r', 1),
                           ('yaw_goal', 1), ('w_goal', 1), ('goal_blend', 1)):
            layout.add(name, size)
        layout.add('ref', N + 1, 4)                        # x_r, y_r, cos(phi), sin(phi)
        layout.add('obs', M, 2)
        p, P = layout.build()                   # P: named views of the NLP parameter p
        # One stage written once as casadi Functions, then applied per stage.
        x, u, r = ca.SX.sym('x', _NXA), ca.SX.sym('u', NU), ca.SX.sym('ref', 4)
        barrier_sum = obstacle_cost(x[0], x[1], P['obs'], P['W_obs'], P['alpha'], P['r'])
        distance_sq = (x[0] - r[0]) ** 2 + (x[1] - r[1]) ** 2    # to r_k = p(s_k)
        cos_yaw_err = ca.cos(x[2]) * r[2] + ca.sin(x[2]) * r[3]  # cos(yaw - phi_k)
        beta = P['goal_blend']                                   # 0 in transit
        stage = ca.Function('stage', [x, u, r, p], [
            P['Q_pos'] * distance_sq
            + P['Q_yaw'] * ((1 - beta) * (1 - cos_yaw_err)
                            + beta * (1 - ca.cos(x[2] - P['yaw_goal'])))
            + ca.dot(P['R'], u ** 2)
            + barrier_sum])
        jerk = ca.Function('jerk', [x, u, p], [P['R_jerk'] * ca.sumsqr(u - x[NX:])])
        terminal = ca.Function('terminal', [x, r, p], [
            P['Q_pos_T'] * distance_sq
            + P['w_goal'] * (1 - ca.cos(x[2] - P['yaw_goal']))
            + barrier_sum])
        dynamics = ca.Function('f', [x, u], [ca.vertcat(*lag_step(x, u, lag_v, lag_w, dt),
                                                        u)])

        def horizon(sym, p_graph, views):
            """Build the whole horizon from the stage functions (SX expanded, MX jit)."""
            X = [sym.sym(f'x{k}', _NXA) for k in range(N + 1)]
            U = [sym.sym(f'u{k}', NU) for k in range(N)]
            ref = views['ref']
            cost = terminal(X[N], ref[N, :].T, p_graph)
            gaps = [X[0] - views['x0']]
            for k in range(N):
                cost += stage(X[k], U[k], ref[k, :].T, p_graph)
                if k >= 1:
                    cost += jerk(X[k], U[k], p_graph)
                gaps.append(X[k + 1] - dynamics(X[k], U[k]))
            return X, U, cost, gaps
        return build_stagewise_nlp(config, _NXA, NU, layout, horizon, 'mpc'), layout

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

    def _initial_state(self, inputs: SolveInputs) -> np.ndarray:
        return np.concatenate([inputs.state, np.zeros(NU)])

    def _param_values(self, inputs: SolveInputs) -> dict:
        cfg, fit = self.config, inputs.fit
        s = self._reference_arclength(inputs)
        ref = np.hstack([fit.point(s), fit.tangent(s)])
        if fit.s_max <= 0.0:                                   # hold: face the robot's way
            ref[:, 2:] = [math.cos(inputs.state[2]), math.sin(inputs.state[2])]
        blend = (0.0 if cfg.Q_goal_yaw <= 0.0
                 else float(min(1.0, inputs.goal_yaw_weight / cfg.Q_goal_yaw)))
        return {'x0': self._initial_state(inputs), 'Q_pos': cfg.Q_pos,
                'Q_pos_T': cfg.Q_pos_terminal, 'Q_yaw': cfg.Q_yaw,
                'R': [cfg.R_vx, cfg.R_vy, cfg.R_omega], 'R_jerk': cfg.R_jerk,
                'W_obs': cfg.W_obs_sigmoid, 'alpha': cfg.obs_alpha, 'r': cfg.obs_r,
                'yaw_goal': inputs.goal_yaw, 'w_goal': inputs.goal_yaw_weight,
                'goal_blend': blend, 'ref': ref, 'obs': inputs.obstacles}

    def _bounds(self, inputs: SolveInputs):
        lim, n = self._limits, self.config.N
        x_lo = np.full(_NXA, -np.inf)
        x_hi = np.full(_NXA, np.inf)
        u_lo = np.array([0.0, -lim['vy_max'], -lim['omega_max']])
        u_hi = np.array([lim['vx_max'], lim['vy_max'], lim['omega_max']])
        lbw = self._nlp.pack(np.tile(x_lo, (n + 1, 1)), np.tile(u_lo, (n, 1)))
        ubw = self._nlp.pack(np.tile(x_hi, (n + 1, 1)), np.tile(u_hi, (n, 1)))
        return lbw, ubw

    def _cold_guess(self, inputs: SolveInputs):
        """Follow the reference (which stops short of obstacles on the path)."""
        cfg = self.config
        s = self._reference_arclength(inputs)
        phys, u = cold_guess_states(inputs, s, cfg.dt, self._limits['vx_max'])
        x = np.zeros((cfg.N + 1, _NXA))
        x[:, :NX] = phys
        x[1:, NX:] = u
        return x, u

    def _result(self, inputs, x, u, sol, solve_ms) -> MPCResult:
        fit = inputs.fit
        s = self._reference_arclength(inputs)
        ref, tan = fit.point(s), fit.tangent(s)
        ex, ey = x[:, 0] - ref[:, 0], x[:, 1] - ref[:, 1]
        e_c = tan[:, 1] * ex - tan[:, 0] * ey
        e_l = tan[:, 0] * ex + tan[:, 1] * ey
        grid = np.linspace(0.0, max(fit.s_max, 1e-9), 100)
        progress = grid[np.argmin(np.linalg.norm(fit.point(grid) - x[-1, :2], axis=1))]
        return MPCResult(True, x[:, :NX].copy(), u.copy(), sol.cost, solve_ms,
                         sol.iterations, sol.status, float(progress),
                         float(np.max(np.abs(e_c))), float(np.max(np.abs(e_l))),
                         inputs.obstacles[:inputs.n_obstacles].copy(), ref[min(1, len(ref) - 1)],
                         fit.status)
