"""
The command sources of the control cycle: one per state that moves the robot.

Each source proposes this cycle's command (:class:`Proposal`); the filters
(:mod:`.filters`) then make it safe. NAVIGATING: :class:`MpcSource`, the active MPC
controller (contouring or tracking). YIELDING: :class:`YieldSource`, the YIELD
behaviour (:mod:`.yielding`). ALIGNING: :class:`AlignSource`, the in-place turn onto the
goal heading. Every other state proposes zero (:meth:`Proposal.hold`).
"""

from dataclasses import dataclass
import time
from typing import Callable, Dict, Optional

import numpy as np

from ..common.geometry import wrap_angle
from .cycle_output import ERROR, NavState, WARN
from .cycle_timing import SolveTimes
from .odom_delay import DelayCompensator
from .progress import goal_heading_weight
from .yielding import YieldBehaviour, YieldStep

# How a plan becomes the published command (MPCNodeConfig.command_rule; docs/MPCC.md).
COMMAND_RULES = ('post_lag', 'u0')

# The sources' names, as the proposals and the filters' diagnostics carry them.
MPC, YIELD, ALIGN, HOLD = 'mpc', 'yield', 'align', 'hold'


def command_of(result, rule: str = 'u0') -> np.ndarray:
    """
    Return the command of a successful solve's plan under ``rule`` (:data:`COMMAND_RULES`).

    ``post_lag``: ``x_pred[1, 3:6]``, the predicted velocity after one lag step;
    ``u0``: ``u_opt[0, :3]``, the command the model gives the lagged base at stage 0.
    """
    if rule == 'u0':
        return np.asarray(result.u_opt, dtype=float)[0, :3].copy()
    return np.asarray(result.x_pred, dtype=float)[1, 3:6].copy()


@dataclass
class Proposal:
    """
    One source's command for this cycle, before the filters.

    ``solved``: the outcome of this cycle's solve (None: no solve counted), which the
    adaptive limit learns from; ``failed``: the solve gave no usable command, so the
    soft-hold filter bridges it. An MPC proposal with neither (the controller could not
    be had) leaves the soft-hold as it is.
    """

    command: np.ndarray           # (vx, vy, wz) body frame
    source: str                   # MPC, YIELD, ALIGN or HOLD
    solved: Optional[bool] = None
    failed: bool = False

    @classmethod
    def hold(cls, solved: Optional[bool] = None) -> 'Proposal':
        """Return the zero command of a state that does not move the robot."""
        return cls(np.zeros(3), HOLD, solved)


class MpcSource:
    """
    NAVIGATING: the active controller's solve, from the delay-compensated state.

    It keeps the warm start while the robot drives and starts cold after any stop, a
    mode switch or a rebuild (:meth:`restart_cold`). It counts solves, failures,
    deadline misses and stale commands in the navigator's ``counters``, and what the
    solver's ladder reported (:meth:`_report`).
    """

    def __init__(self, bank, delay: DelayCompensator, solve_window: int,
                 counters: Dict[str, int],
                 on_solver_warning: Optional[Callable[[object, str], None]] = None):
        self._bank, self._delay, self._counters = bank, delay, counters
        self._on_solver_warning = on_solver_warning
        self.solve_times = SolveTimes(solve_window)
        self._was_driving = False

    def configure(self, cfg) -> None:
        """Take the node config (the delay compensation's and the solve-time window)."""
        self._delay.config = cfg.delay
        if cfg.diagnostics_window != self.solve_times.window:
            self.solve_times = SolveTimes(cfg.diagnostics_window)

    def restart_cold(self) -> None:
        """Drop the warm start at the next solve (the robot stopped, or the NLP changed)."""
        self._was_driving = False

    def propose(self, plan, cfg, mode: str, vx_max: float, period_s: Optional[float],
                now: float) -> Proposal:
        """Solve with ``plan``'s inputs; the plan gets the result, its prediction and why."""
        goal_yaw, goal_yaw_weight = None, 0.0
        if cfg.require_goal_heading:
            goal_yaw = float(plan.goal[2])
            goal_yaw_weight = goal_heading_weight(
                plan.distance_to_goal, cfg.goal_align_start_dist,
                float(self._bank.config(mode).Q_goal_yaw))   # both controllers declare it
        counters = self._counters
        try:
            controller = self._bank.get(mode)
        except Exception as exc:            # e.g. a config the controller refuses
            plan.reason, plan.level = f'{mode} controller unavailable: {exc}', ERROR
            counters['solve_failures'] += 1
            return Proposal(np.zeros(3), MPC)
        plan.reason, result, ok = '', None, False
        budget_s = cfg.solve_budget_fraction * period_s if period_s is not None else None
        started = time.perf_counter()
        try:                                # a controller must not raise; never let it stop us
            if not self._was_driving:
                controller.reset()             # stale warm start after a stop or a switch
                self._was_driving = True
            controller.update_velocity_limits(vx_max=vx_max)
            expected_s = plan.expected_solve_s
            if expected_s is None:
                expected_s = 1e-3 * self.solve_times.percentiles((50,))[0]
            state = self._delay.predict(plan.odom.state, plan.odom.measured_at, now,
                                        expected_s, controller.config.tau_v,
                                        controller.config.tau_w)
            result = controller.solve(state, plan.path, plan.obstacles,
                                      goal_yaw=goal_yaw, goal_yaw_weight=goal_yaw_weight,
                                      moving_obstacles=plan.moving, budget_s=budget_s)
            x_pred = np.asarray(result.x_pred, dtype=float)
            ok = bool(result.success) and x_pred.ndim == 2 and x_pred.shape[0] >= 2 \
                and x_pred.shape[1] >= 6 and bool(np.isfinite(x_pred).all())
            if ok:                              # the plan's command (its rule checked too)
                raw = command_of(result, cfg.command_rule)
                ok = raw.shape == (3,) and bool(np.isfinite(raw).all())
            self.solve_times.add(float(result.solve_time_ms))
            self._report(mode, getattr(result, 'solver_info', {}))
        except Exception as exc:
            plan.reason = f'controller raised {type(exc).__name__}: {exc}'
        solve_s = time.perf_counter() - started
        if period_s is not None and solve_s > period_s:
            counters['deadline_misses'] += 1
        counters['solves'] += 1
        plan.result = result
        # the odometry's age when the command is ready (a rebuild in this cycle counts)
        odom_age = plan.time - plan.odom.time + time.perf_counter() - plan.started
        if odom_age > cfg.odom_timeout:
            counters['stale_commands'] += 1
            self._was_driving = False
            plan.state, plan.level = NavState.STOPPED, WARN
            plan.reason = (f'command not published: its odometry was {odom_age:.2f} s old '
                           f'when it was ready (> odom_timeout {cfg.odom_timeout:.2f} s)')
            return Proposal.hold(solved=ok)
        if ok:
            counters['consecutive_failures'] = 0
            plan.prediction = x_pred
            return Proposal(raw, MPC, solved=True)
        counters['solve_failures'] += 1
        counters['consecutive_failures'] += 1
        if not plan.reason:
            plan.reason = f'solve failed ({getattr(result, "status", "?")})'
        plan.level = WARN
        return Proposal(np.zeros(3), MPC, solved=False, failed=True)

    def _report(self, mode: str, info: Dict[str, object]) -> None:
        """
        Count and report what the solver's ladder said (the node logs it, throttled).

        Each rung whose answer was not taken (``info['attempts']``, e.g.
        ``rti:qp_status_1``) counts in ``solver_refused_answers`` (a QP failure also in
        ``solver_qp_failures``) and is reported under the key ('solver', mode, rung);
        each line the backend's C code printed (``info['console']``) counts in
        ``solver_console_lines`` and is reported under ('solver console', mode).
        """
        counters, warn = self._counters, self._on_solver_warning
        attempts = str(info.get('attempts', '')).split()
        stage = info.get('stage', '?')
        for attempt in attempts:
            rung, _, outcome = attempt.partition(':')
            if outcome == 'ok':
                continue
            counters['solver_refused_answers'] += 1
            if 'qp_status' in outcome or 'qp_failure' in outcome:
                counters['solver_qp_failures'] += 1
            if warn is not None:
                warn(('solver', mode, rung), f'{mode} solve: rung {rung} refused '
                     f'({outcome}), QP status {info.get("qp_status", "?")} at the answer; '
                     f'answer from {stage} (attempts: {" ".join(attempts)})')
        lines = [line for line in str(info.get('console', '')).splitlines() if line]
        counters['solver_console_lines'] += len(lines)
        if warn is not None and lines:
            warn(('solver console', mode), f'{mode} solver printed: ' + ' | '.join(lines))


class YieldSource:
    """
    YIELDING: the YIELD behaviour's step, when a predicted crossing cannot be passed.

    A cycle that starts YIELDING goes on with :meth:`resume` (no solve); a NAVIGATING
    cycle hands over with :meth:`after_solve` when the solve cannot pass a crossing.
    """

    def __init__(self, behaviour: YieldBehaviour):
        self.behaviour = behaviour

    def resume(self, now: float, plan, scene, vet=None) -> Optional[YieldStep]:
        """While yielding: the next step, or None once the way is clear."""
        return straightened(self.behaviour.keep_yielding(now, plan.odom.state, plan.path,
                                                         *scene), vet)

    def after_solve(self, now: float, plan, scene, vet=None) -> Optional[YieldStep]:
        """After a solve: the first step when its plan cannot pass a crossing, else None."""
        return straightened(self.behaviour.check(now, plan.odom.state, plan.path, plan.result,
                                                 *scene), vet)

    def stop(self) -> None:
        """Leave YIELDING (any state that does not drive)."""
        self.behaviour.stop_yielding()


def straightened(step: Optional[YieldStep], vet) -> Optional[YieldStep]:
    """
    Return ``step``, or the step without its turn when the collision monitor passes more of that.

    ``vet(command)`` is the monitor's verdict on a command with this cycle's inputs. The
    monitor rolls a command out held, its turn too, so a step that turns to face its spot
    curves in the rollout and may be cut to nothing where the step itself leads out of a
    person's way; the straight step is what the monitor passes, and the step turns again
    once that no longer cuts it.
    """
    if step is None or vet is None or step.command[2] == 0.0:
        return step
    turning = vet(step.command)
    if turning.scale >= 1.0:
        return step
    straight = np.r_[step.command[:2], 0.0]
    if vet(straight).scale > turning.scale:
        return YieldStep(straight, step.reason, step.track_id)
    return step


class AlignSource:
    """ALIGNING: turn in place onto the goal heading (``align_yaw_gain``, capped)."""

    @staticmethod
    def propose(plan, cfg, omega_max: float) -> Proposal:
        """Return the in-place turn towards the goal yaw."""
        yaw_error = wrap_angle(plan.goal[2] - plan.odom.state[2])
        wz = min(omega_max, max(-omega_max, cfg.align_yaw_gain * yaw_error))
        return Proposal(np.array([0.0, 0.0, wz]), ALIGN)
