"""
An independent collision monitor: the last check between the final command and the base.

After the controller's command has been clamped, :class:`CollisionMonitor` looks at it
against every obstacle the node has, whatever the solver said. Modelled on Nav2's
``nav2_collision_monitor`` (its approach, stop and slow-down behaviours and its source
timeout), written here for a disc robot and the spec's lag model:

- **inputs**: the static obstacle points, and people: each moving track's predicted discs
  and its points (moving with its velocity, :func:`people_discs`);
- **approach**: the command, held for ``collision_monitor_time_s``, is rolled forward
  with the lag model (:func:`~.mpc.lag_model.hold_command_positions`); its
  translation is scaled down (the largest of a few scales, all rolled out at once) until
  the robot's disc never comes within ``robot_radius + collision_monitor_margin_m`` of an
  obstacle point or of a person's predicted disc at that time. An obstacle that braking
  (a zero command) would not keep that far from (one already inside, a person walking
  at the robot) may come no closer over the rollout than braking would let it: a step
  aside out of a person's way is kept, a step towards them is not.
- **stop zone**: an obstacle within ``robot_radius + collision_monitor_stop_m`` now that
  the command comes closer to than braking would: no translation (a turn on the spot is
  kept).
- **slow-down zone**: such an obstacle within ``robot_radius +
  collision_monitor_slowdown_m``: the translation is at most
  ``collision_monitor_slowdown_ratio`` of the command.
- **people, passive safety**: while the robot moves, no person comes within
  ``collision_monitor_person_gap_m`` of its edge. The command is rolled forward held, and
  held for one control cycle and then braked; if in both a person's points (moving with
  their track) come closer than that, or the robot enters a person's predicted disc (at
  its size now), while it still moves, the translation is braked to zero (a person
  already that near: it stays at rest while they are). A person who walks faster than
  the robot can step aside then meets a robot at rest, not one moving (a turn on the
  spot is kept). 0 turns this off.
- **source timeout**: obstacle data older than ``collision_monitor_source_timeout_s``
  while the command moves the robot: stop, and say so.

Plain numpy; no rclpy and nothing of the solver.
"""

from dataclasses import dataclass
import math
from typing import Optional

import numpy as np

from ..common.param_fields import param
from .mpc.lag_model import hold_command_positions, hold_command_states

# The scales of the command's translation tried by the approach check, largest first.
SCALES = np.linspace(1.0, 0.0, 11)
# The rollout's time step [s]: at 0.45 m/s, 1 mm of clearance lost between samples.
STEP_S = 0.1
MOVING_EPS = 1e-6             # a translation below this [m/s] is no motion
STILL_MPS = 0.02              # passive safety: a robot slower than this [m/s] is at rest


@dataclass
class CollisionMonitorConfig:
    """The collision monitor: mpc_node's ``collision_monitor`` and ``collision_monitor_*``."""

    enabled: bool = param(True, 'check every command against the obstacle points '
                          'and people\'s predictions, independently of the solver '
                          '(collision_monitor.py)', name='collision_monitor')
    time_s: float = param(1.5, 'collision monitor: the command is rolled '
                          'forward this long with the lag model [s]',
                          min=0.1, max=10.0)
    margin_m: float = param(0.05, 'collision monitor: the rollout keeps '
                            'robot_radius + this from every obstacle [m]',
                            min=0.0, max=2.0)
    stop_m: float = param(0.02, 'collision monitor stop zone: an obstacle '
                          'within robot_radius + this stops the translation '
                          '[m]', min=0.0, max=2.0)
    slowdown_m: float = param(0.06, 'collision monitor slow-down zone: an '
                              'obstacle within robot_radius + this limits '
                              'the translation [m]', min=0.0, max=5.0)
    slowdown_ratio: float = param(0.5, 'collision monitor: the translation '
                                  'factor in the slow-down zone', min=0.0,
                                  max=1.0)
    person_gap_m: float = param(0.15, 'collision monitor, passive safety: '
                                'a command after which the robot could '
                                'not brake to rest before a person comes '
                                'within this of its edge is braked (0: '
                                'off) [m]',
                                min=0.0, max=2.0)
    source_timeout_s: float = param(1.0, 'collision monitor: obstacle data '
                                    'older than this stops a moving command '
                                    '(once any arrived, or always with '
                                    'require_obstacle_data) [s]', min=0.01,
                                    max=60.0)


@dataclass
class MonitorVerdict:
    """What the monitor did to one command."""

    command: np.ndarray       # (vx, vy, wz), the command to publish
    action: str               # off, ok, approach, slowdown, stop, brake, stale
    scale: float = 1.0        # the factor applied to the translation
    time_to_collision_s: float = math.inf   # of the command as given (inf: none within)
    closest_m: float = math.inf             # robot disc edge to the nearest obstacle now
    reason: str = ''          # why it acted ('' for ok and off)


class CollisionMonitor:
    """
    Approach, stop and slow-down checks of a command (see the module docstring).

    ``config``: its :class:`CollisionMonitorConfig`; ``robot_radius`` [m]: the robot's
    disc; ``rate_hz``: the control rate (a command is held for one cycle before braking).
    """

    def __init__(self, config: CollisionMonitorConfig, robot_radius: float, rate_hz: float):
        self.config = config
        self.robot_radius = robot_radius
        self.rate_hz = rate_hz

    def check(self, command, state, points=None, discs=None, disc_dt: float = 0.1,
              data_age_s: float = 0.0, tau_v: float = 0.15,
              tau_w: float = 0.10) -> MonitorVerdict:
        """
        Return the verdict on ``command`` (vx, vy, wz) from ``state`` [px, py, yaw, vx, vy, wz].

        ``points`` (M, 2): obstacle points; ``discs`` (P, S, 3): people's predicted discs
        [x, y, radius], stage k at ``k * disc_dt`` from now (stage 0: where they are);
        ``data_age_s``: the age of the newest obstacle data (inf: expected, never came;
        0: none expected). ``tau_v``, ``tau_w``: the lag model's time constants.
        """
        cfg = self.config
        cmd = np.asarray(command, dtype=float).reshape(3).copy()
        if not cfg.enabled:
            return MonitorVerdict(cmd, 'off')
        x = np.asarray(state, dtype=float).reshape(-1)[:6]
        if not (np.isfinite(cmd).all() and np.isfinite(x).all()):
            return MonitorVerdict(np.zeros(3), 'stop', 0.0, reason='non-finite command or state')
        moving = math.hypot(cmd[0], cmd[1]) > MOVING_EPS
        if moving and data_age_s > cfg.source_timeout_s:
            return MonitorVerdict(np.array([0.0, 0.0, 0.0]), 'stale', 0.0, reason=(
                f'collision monitor: obstacle data {data_age_s:.2f} s old (> '
                f'collision_monitor_source_timeout_s {cfg.source_timeout_s:.2f}'
                ' s): stopped'))
        n = max(1, int(math.ceil(cfg.time_s / STEP_S)))
        reach = (self.robot_radius + cfg.margin_m
                 + (math.hypot(x[3], x[4]) + math.hypot(cmd[0], cmd[1])) * n * STEP_S)
        pts, centres, radii = self._obstacles(x, points, discs, disc_dt, n, reach)
        if len(pts) + centres.shape[1] == 0:
            return MonitorVerdict(cmd, 'ok')
        bar = self.robot_radius + cfg.margin_m

        def gaps(trials):                                   # (S, n+1, K) disc-edge gaps
            xy = hold_command_positions(x, trials, n, STEP_S, tau_v, tau_w)
            rel = xy[:, :, None, :] - pts[None, None]
            return np.concatenate([
                np.sqrt(np.einsum('stkd,stkd->stk', rel, rel)),
                np.linalg.norm(xy[:, :, None, :] - centres[None], axis=3) - radii[None]],
                axis=2)
        gap = gaps(np.array([cmd, [0.0, 0.0, 0.0]]))        # the command, and braking
        now = gap[0, 0]
        closest = float(now.min())
        need = np.minimum(bar, gap[-1].min(axis=0))         # braking's closest, when inside
        hit = np.flatnonzero((gap[0] < np.minimum(bar, gap[-1]) - 1e-9).any(axis=1))
        ttc = float(hit[0] * STEP_S) if len(hit) else math.inf
        scale, action, reason = 1.0, 'ok', ''
        if (gap[0].min(axis=0) < need - 1e-9).any():        # scaled down: try them all
            trials = np.repeat(cmd[None], len(SCALES) - 1, axis=0)
            trials[:, :2] *= SCALES[1:, None]
            ok = (gaps(trials).min(axis=1) >= need[None] - 1e-9).all(axis=1)
            scale = float(SCALES[1:][np.argmax(ok)]) if ok.any() else 0.0
            action = 'approach'
            reason = (f'collision monitor: command scaled by {scale:.1f}, collision in '
                      f'{ttc:.2f} s')
        # the zones count the obstacles the command comes closer to than braking would
        # (one may be left; a person walking at a braking robot is not the command's doing)
        approached = gap[0].min(axis=0) < np.minimum(now, gap[-1].min(axis=0)) - 1e-9
        near = float(now[approached].min()) if approached.any() else math.inf
        if near < self.robot_radius + cfg.stop_m and moving:
            scale, action = 0.0, 'stop'
            reason = (f'collision monitor: obstacle {near - self.robot_radius:.2f} m from the '
                      f'robot edge, inside the stop zone ({cfg.stop_m:.2f} m)')
        elif (near < self.robot_radius + cfg.slowdown_m and moving
              and scale > cfg.slowdown_ratio):
            scale, action = cfg.slowdown_ratio, 'slowdown'
            reason = (f'collision monitor: obstacle {near - self.robot_radius:.2f} m from the '
                      f'robot edge, in the slow-down zone '
                      f'({cfg.slowdown_m:.2f} m)')
        cmd[:2] *= scale
        passive = cfg.person_gap_m > 0.0 and centres.shape[1]
        if (passive and scale > 0.0 and moving
                and not self._stops_clear_of_people(x, cmd, centres, radii, n, tau_v, tau_w)):
            cmd[:2] = 0.0
            scale, action = 0.0, 'brake'
            reason = (f'collision monitor: a person would come within '
                      f'{cfg.person_gap_m:.2f} m of the robot before it '
                      'could stop: braking')
        return MonitorVerdict(cmd, action, scale, ttc, closest - self.robot_radius, reason)

    def _stops_clear_of_people(self, x, cmd, centres, radii, n, tau_v, tau_w) -> bool:
        """
        Whether the robot under ``cmd`` keeps clear of people while it moves.

        Clear, while it moves: ``collision_monitor_person_gap_m`` from each person's points
        (``centres`` (n+1, K, 2) of radius 0, moving with their track) and out of their
        predicted discs (``radii`` > 0), each at its size now (the growth with the
        prediction's uncertainty is for the approach check), either with ``cmd``
        held for the rollout (a step out of their way that makes it) or with ``cmd`` for one
        cycle and then braking (at rest before they come).
        """
        cfg = self.config
        bar = np.where(radii == 0.0, cfg.person_gap_m, 0.0)[1:]
        hold = min(n, max(1, int(round(1.0 / (self.rate_hz * STEP_S)))))
        held = hold_command_states(x, [cmd], n, STEP_S, tau_v, tau_w)[0]
        braked = hold_command_states(held[hold], [[0.0, 0.0, 0.0]], n - hold, STEP_S, tau_v,
                                     tau_w)[0]
        for states in (held, np.concatenate([held[:hold + 1], braked[1:]])):   # (n+1, 6)
            gap = (np.linalg.norm(states[1:, None, :2] - centres[1:], axis=2) - radii[0]
                   - self.robot_radius)
            moving = np.hypot(states[1:, 3], states[1:, 4]) > STILL_MPS
            if not (gap[moving] < bar[moving] - 1e-9).any():
                return True
        return False

    @staticmethod
    def _obstacles(x, points, discs, disc_dt, n, reach):
        """Points (M, 2), then disc centres (n+1, K, 2) and radii (n+1, K), within ``reach``."""
        t = STEP_S * np.arange(n + 1)
        pts = np.zeros((0, 2))
        if points is not None:
            pts = np.asarray(points, dtype=float).reshape(-1, 2)
            rel = pts - x[:2]
            pts = pts[np.einsum('ij,ij->i', rel, rel) <= reach * reach]    # NaN drops out
        if discs is not None:
            d = np.asarray(discs, dtype=float)
            if d.ndim == 3 and d.shape[2] == 3 and d.shape[1] and len(d):
                d = d[np.isfinite(d).all(axis=(1, 2))]
                at = np.minimum(t / disc_dt, d.shape[1] - 1)     # stages, interpolated
                lo = np.floor(at).astype(int)
                hi = np.minimum(lo + 1, d.shape[1] - 1)
                w = (at - lo)[None, :, None]
                d = (1.0 - w) * d[:, lo] + w * d[:, hi]                    # (P, n+1, 3)
                near = (np.linalg.norm(d[:, :, :2] - x[:2], axis=2) - d[:, :, 2]
                        <= reach).any(axis=1)
                d = d[near].transpose(1, 0, 2)
                return pts, d[:, :, :2], d[:, :, 2]
        return pts, np.zeros((n + 1, 0, 2)), np.zeros((n + 1, 0))


def people_discs(points, discs, n_steps: int, dt: float) -> np.ndarray:
    """
    People's points (K, 4) [x, y, vx, vy] as discs of radius 0 moving at their track's velocity.

    Returns them (K, n_steps + 1, 3), stage k at ``k * dt``, after the predicted ``discs``
    (P, S, 3) (resampled to as many stages), for :meth:`CollisionMonitor.check`: the monitor
    sees a person's points, not only the predicted disc, so a track the prediction drops
    (or mispredicts) still stops the robot.
    """
    t = dt * np.arange(n_steps + 1)
    pts = np.asarray(points, dtype=float).reshape(-1, 4)
    out = np.zeros((len(pts), n_steps + 1, 3))
    out[:, :, :2] = pts[:, None, :2] + t[None, :, None] * pts[:, None, 2:]
    if discs is not None and np.size(discs):
        d = np.asarray(discs, dtype=float)
        d = d[:, np.minimum(np.arange(n_steps + 1), d.shape[1] - 1)]
        out = np.concatenate([d, out])
    return out


def monitor_values(verdict: Optional[MonitorVerdict]) -> dict:
    """Return the diagnostics of a verdict: monitor_action, _scale, _time_to_collision_s, ..."""
    if verdict is None:
        return {'monitor_action': 'none', 'monitor_scale': 'nan',
                'monitor_time_to_collision_s': 'nan', 'monitor_closest_m': 'nan'}

    def number(v, fmt):
        return format(v, fmt) if math.isfinite(v) else ('inf' if v > 0 else 'nan')
    return {'monitor_action': verdict.action, 'monitor_scale': number(verdict.scale, '.2f'),
            'monitor_time_to_collision_s': number(verdict.time_to_collision_s, '.2f'),
            'monitor_closest_m': number(verdict.closest_m, '.3f')}
