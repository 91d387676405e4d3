"""
YIELD, mpc_node's behaviour among people, in plain Python (no rclpy).

:class:`YieldBehaviour` decides, from the moving tracks' predicted discs
(:class:`~a_star_mpc_planner.perception.people.PeopleTracks`), when the robot yields and
what it does then:

* after each solve, :meth:`YieldBehaviour.check` looks at every moving track whose
  predicted disc comes onto the path ahead within the horizon (a *crossing*), nearest
  first; when one does and the solve cannot pass it safely (the solve failed, its plan overlaps the
  predicted (inflated) disc, or its progress collapsed), the robot yields;
* while yielding (:meth:`YieldBehaviour.keep_yielding`, no solve) it holds its
  place when that place stays out of every predicted disc, else goes to the best of the
  spots round it, up to ``yield_search_m`` away (:mod:`.wait_spots`), scored by their
  predicted clearance to the people along the way there and to the static points. It goes on once
  no crossing has been seen for ``yield_clear_s`` (or after ``yield_timeout_s``).
"""

from dataclasses import dataclass
import math
from typing import Dict, List, Optional

import numpy as np

from ..common.geometry import (arc_lengths, distance_to_polyline, points_at_arc_length,
                               wrap_angle)
from ..common.param_fields import param
from .wait_spots import candidate_spots, spot_scores, transit


@dataclass
class YieldConfig:
    """The YIELD behaviour (mpc_node parameters ``yield_to_moving_obstacles``, ``yield_*``)."""

    enabled: bool = param(
        True, 'YIELD: when a predicted crossing of the path ahead cannot be passed safely, '
        'wait out of the predicted way or step aside, and go on once it is clear',
        name='yield_to_moving_obstacles')
    horizon_s: float = param(
        2.0, 'how far ahead the predictions count for YIELD (crossing, planned gap, where '
        'to wait) [s], at least the time a full sidestep takes plus yield_clear_s (so that '
        'the robot is out of the way before a person arrives)', min=0.1, max=20.0)
    lookahead_m: float = param(1.5, 'path ahead checked for predicted crossings [m]',
                               min=0.1, max=50.0)
    clearance_m: float = param(
        0.10, 'margin round a predicted disc: for a crossing of the path ahead, and the '
        'least gap where the robot waits [m]', min=0.0, max=2.0)
    min_progress_m: float = param(
        0.4, 'planned progress over the horizon below this, with a crossing ahead, is a '
        'collapse [m]', min=0.0, max=50.0)
    clear_s: float = param(0.6, 'no crossing for this long before going on [s]',
                           min=0.0, max=30.0)
    timeout_s: float = param(20.0, 'stop yielding after this long (navigate again) [s]',
                             min=0.5, max=600.0)
    step_m: float = param(
        0.75, 'length of a full sidestep [m] (half steps are tried too); a person\'s disc '
        'walking at the robot is passed at this centre distance', min=0.05, max=3.0)
    gain: float = param(1.5, 'sidestep position gain [1/s]', min=0.05, max=20.0)
    reverse_mps: float = param(
        0.15, 'YIELDING only: the robot may step back this fast (out of a crossing person\'s '
        'way) [m/s]; 0 = never reverse', min=0.0, max=2.0)
    search_m: float = param(
        2.25, 'farthest spot YIELD looks at to wait in [m]: rings every yield_step_m from '
        'twice it out to this, each scored along the way there at the robot\'s speed limits '
        '(below 2 x yield_step_m: the sidesteps only)', min=0.0, max=10.0)


@dataclass
class YieldStep:
    """One yielding cycle: the command, why, and which track it yields to."""

    command: np.ndarray          # (vx, vy, wz) body frame
    reason: str
    track_id: int


class YieldBehaviour:
    """The YIELD state: whether the robot yields, to which track, why, and where it waits."""

    def __init__(self, config: Optional[YieldConfig] = None):
        self.config = config or YieldConfig()
        self._static = np.zeros((0, 2))
        self.yielding = False
        self._since = self._last_crossing = -math.inf
        self._target: Optional[np.ndarray] = None
        self._track_id = -1
        self._track_name = ''                  # the id of the track yielded to, for diagnostics
        self._dt = 0.1
        self.reason = ''

    def check(self, now: float, state, path, result, discs, ids, robot_radius: float,
              limits, static_points) -> Optional[YieldStep]:
        """After a solve: start yielding (and return the first step) when crossing is unsafe."""
        cfg = self.config
        if not cfg.enabled or len(discs) == 0:
            return None
        self._set_static(static_points)
        discs, self._dt = self._near_term(discs, limits)
        why = ''
        for crossing in self._crossings(state, path, discs, robot_radius):   # every track
            why = self._unsafe(state, result, discs[crossing], robot_radius)
            if why:
                break
        if not why:
            return None
        self.yielding, self._since, self._last_crossing = True, now, now
        self._target, self._track_id, self._track_name = None, crossing, ids[crossing]
        self.reason = f'yielding to moving obstacle {ids[crossing]}: {why}'
        return self._step(state, discs, robot_radius, limits)

    def keep_yielding(self, now: float, state, path, discs, ids, robot_radius: float,
                      limits, static_points) -> Optional[YieldStep]:
        """While yielding: the next step, or None once the way is clear (or on timeout)."""
        cfg = self.config
        if not self.yielding:
            return None
        self._set_static(static_points)
        discs, self._dt = self._near_term(discs, limits)
        crossings = self._crossings(state, path, discs, robot_radius) if len(discs) else []
        crossing = crossings[0] if crossings else None
        if crossing is not None:
            self._last_crossing, self._track_id, self._track_name = now, crossing, ids[crossing]
            self.reason = f'yielding to moving obstacle {ids[crossing]}: predicted crossing'
        if (now - self._last_crossing >= cfg.clear_s or now - self._since >= cfg.timeout_s
                or not cfg.enabled):
            self.stop_yielding()
            return None
        return self._step(state, discs, robot_radius, limits)

    def stop_yielding(self) -> None:
        """Leave YIELDING (a new goal, a stop, or the way is clear)."""
        self.yielding, self._target, self.reason = False, None, ''

    def diagnostics(self) -> Dict[str, str]:
        """Return the YIELD diagnostics values: yielding or not, why, and to which track."""
        track = self._track_name if self.yielding else ''
        return {'yielding': 'true' if self.yielding else 'false',
                'yield_reason': self.reason if self.yielding else '',
                'yield_track': track}

    def horizon_s(self, limits) -> float:
        """
        Return how far ahead YIELD looks [s]: ``yield_horizon_s``, or longer when needed.

        A full sidestep (``yield_step_m`` at the slower of ``vx_max`` and ``vy_max``, then
        the proportional approach's last ``1 / yield_gain`` s) and ``yield_clear_s`` must
        fit, or a person would be seen too late to step out of their way in time.
        """
        cfg = self.config
        slowest = max(min(limits[0], limits[1]), 1e-3)
        return max(cfg.horizon_s, cfg.step_m / slowest + 1.0 / cfg.gain + cfg.clear_s)

    def _near_term(self, discs, limits):
        """Return the predicted stages within :meth:`horizon_s`, and the stage step [s]."""
        dt = limits[2]
        return discs[:, :max(2, int(round(self.horizon_s(limits) / dt)) + 1)], dt

    def _set_static(self, points) -> None:
        self._static = (np.zeros((0, 2)) if points is None
                        else np.asarray(points, dtype=float).reshape(-1, 2))

    def _crossings(self, state, path, discs, robot_radius: float) -> List[int]:
        """Return every track whose predicted disc comes onto the path ahead, nearest first."""
        ahead = path_ahead(path, state[:2], self.config.lookahead_m)
        if len(ahead) == 0 or len(discs) == 0:
            return []
        band = discs[..., 2] + robot_radius + self.config.clearance_m
        gap = (distance_to_polyline(discs[..., :2].reshape(-1, 2), ahead).reshape(band.shape)
               - band).min(axis=1)
        order = np.argsort(gap, kind='stable')
        return [int(i) for i in order if gap[i] < 0.0]

    def _unsafe(self, state, result, disc, robot_radius: float) -> str:
        """Why the solve cannot pass the crossing (empty when it can)."""
        cfg = self.config
        x_pred = None if result is None else np.asarray(getattr(result, 'x_pred', None))
        if result is None or not getattr(result, 'success', False) or x_pred is None:
            return 'solve failed'
        stages = min(len(x_pred), len(disc))
        gap = float(np.min(np.hypot(*(x_pred[:stages, :2] - disc[:stages, :2]).T)
                           - disc[:stages, 2] - robot_radius))
        if gap < 0.0:
            return f'the plan overlaps its predicted disc ({gap:.2f} m)'
        progress = float(getattr(result, 'progress_m', 0.0))
        if progress < cfg.min_progress_m:
            return f'progress collapsed ({progress:.2f} m planned)'
        return ''

    def _step(self, state, discs, robot_radius: float, limits) -> YieldStep:
        """Hold where the predicted discs stay clear, else go to the best spot (wait_spots)."""
        cfg = self.config
        spots = candidate_spots(state, cfg.step_m, cfg.search_m)
        if self._target is not None:
            spots = np.vstack([spots, self._target])
        score = self._spot_scores(state, spots, discs, robot_radius, limits)
        if score[0] >= cfg.clearance_m:
            choice = 0                            # out of the predicted way: wait here
        elif self._target is not None and score[-1] >= cfg.clearance_m:
            choice = len(spots) - 1               # keep going to the chosen spot
        else:
            choice = int(np.argmax(score))
        self._target = None if choice == 0 else spots[choice].copy()
        return YieldStep(self._command_to(state, spots[choice], limits), self.reason,
                         self._track_id)

    def _spot_scores(self, state, spots, discs, robot_radius: float, limits) -> np.ndarray:
        """Least predicted gap to the people on the way to each spot and there (wait_spots)."""
        cfg = self.config
        path = transit(state, spots, max(2, discs.shape[1]), self._dt, limits, cfg.gain,
                       cfg.reverse_mps, 0.5 * cfg.step_m)
        return spot_scores(path, discs, self._static, robot_radius, cfg.clearance_m)

    def _body_velocity(self, state, delta, limits) -> np.ndarray:
        """Body-frame (vx, vy) towards world offsets ``delta`` (S, 2), within the limits."""
        c, s = math.cos(state[2]), math.sin(state[2])
        body = self.config.gain * np.column_stack([c * delta[:, 0] + s * delta[:, 1],
                                                   -s * delta[:, 0] + c * delta[:, 1]])
        vx_max, vy_max = limits[0], limits[1]
        reverse = self.config.reverse_mps
        scale = np.maximum.reduce([np.ones(len(body)),
                                   np.maximum(body[:, 0], 0.0) / max(vx_max, 1e-9),
                                   np.maximum(-body[:, 0], 0.0) / max(reverse, 1e-9),
                                   np.abs(body[:, 1]) / max(vy_max, 1e-9)])
        return body / scale[:, None]

    def _command_to(self, state, target, limits) -> np.ndarray:
        """
        Body-frame velocity towards ``target`` (proportional, within the limits).

        More than a half step away, sideways or ahead, the robot also turns to face the
        way it goes (up to 90 degrees: never backwards), so that its faster forward speed
        takes over from its slow lateral one (the navigator clamps the turn rate).
        """
        delta = np.asarray(target, dtype=float).reshape(1, 2) - np.asarray(state[:2])
        turn = 0.0
        if float(np.hypot(*delta[0])) > 0.5 * self.config.step_m:
            bearing = wrap_angle(math.atan2(delta[0, 1], delta[0, 0]) - state[2])
            if abs(bearing) <= 0.5 * math.pi + 1e-6:
                turn = self.config.gain * bearing
        return np.r_[self._body_velocity(state, delta, limits)[0], turn]


def path_ahead(path, position, length_m: float) -> np.ndarray:
    """Return the part of ``path`` (K, 2+) from its point nearest ``position``, ``length_m`` on."""
    path = np.asarray(path, dtype=float).reshape(-1, np.shape(path)[-1] if np.size(path) else 2)
    if len(path) == 0:
        return np.zeros((0, 2))
    xy = path[:, :2]
    arc = arc_lengths(xy)
    nearest = int(np.argmin(np.hypot(*(xy - np.asarray(position)[:2]).T)))
    s = np.linspace(arc[nearest], min(arc[-1], arc[nearest] + length_m),
                    max(2, int(length_m / 0.05)))
    return points_at_arc_length(xy, s, arc)
