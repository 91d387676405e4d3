"""
a_star_node's policy in plain Python (no rclpy), as :mod:`navigator` is mpc_node's.

:class:`Replanner` decides when to replan (a new goal, a new map, the first pose, a live
obstacle that blocks the current path, a requested replan, and the periodic
``replan_rate_hz``), which live obstacle points to keep (those younger than
``obstacle_timeout``), marks them on the costmap and plans with :func:`a_star.plan_path`.
Each plan gives a :class:`PlanOutcome`: the state, the reason, the trigger, the path and
where the goal went when it had to move out of the lethal zone. Time is the caller's
``now`` [s], so the benchmarks drive it with simulated time.
"""

from dataclasses import dataclass, field
import math
from typing import Optional

import numpy as np

from ..common.param_fields import diagnostics_aggregator_period_param, param, param_specs
from .a_star import path_is_collision_free, plan_path, PlannerConfig, PlanResult, \
    points_near_path
from .costmap import Costmap, CostmapConfig

# The periodic replan is due once a period has passed, to within this much [s].
_DUE_SLACK_S = 1e-9
# Longest gap between two checks of the periodic replan in a node's timer [s].
_MAX_POLL_S = 0.1


@dataclass(frozen=True)
class AStarNodeConfig:
    """Topics and timing of ``a_star_node``."""

    map_topic: str = param('map', 'OccupancyGrid input (transient-local)', read_only=True)
    odom_topic: str = param('odom', 'Odometry input: the start of each plan', read_only=True)
    goal_topic: str = param('goal_pose', 'PoseStamped goal requests input (the goal owner)',
                            read_only=True)
    accepted_goal_topic: str = param('a_star/goal', 'PoseStamped output (latched): the goal '
                                     'accepted, pose used, stamp of the request; no frame_id '
                                     'once cancelled. mpc_node follows it', read_only=True)
    followed_goal_topic: str = param('navigation/goal', 'PoseStamped input (latched): the goal '
                                     'mpc_node follows; taken back after a restart, and its '
                                     'cancel', read_only=True)
    obstacles_topic: str = param(
        'obstacles', 'PointCloud2 live obstacles (odometry frame or its child frame)',
        read_only=True)
    path_topic: str = param('a_star/path', 'nav_msgs/Path output (empty on failure)',
                            read_only=True)
    costmap_topic: str = param('a_star/costmap', 'Inflated OccupancyGrid output '
                               '(transient-local)', read_only=True)
    state_topic: str = param('a_star/state', 'std_msgs/String planner state output',
                             read_only=True)
    diagnostics_topic: str = param('a_star/diagnostics', 'DiagnosticArray output',
                                   read_only=True)
    diagnostics_aggregator_period_s: float = diagnostics_aggregator_period_param()
    replan_rate_hz: float = param(
        1.0, 'Periodic replanning rate [Hz]; goal, map and blocking-obstacle changes '
        'replan at once', min=0.05, max=50.0)
    obstacle_timeout: float = param(
        1.0, 'Live obstacle points older than this are forgotten [s]', min=0.0, max=60.0)


def a_star_node_parameter_groups() -> dict:
    """``{key: (config, specs)}`` of every parameter a_star_node declares (no prefixes)."""
    return {
        'costmap': (CostmapConfig(), param_specs(CostmapConfig)),
        'planner': (PlannerConfig(), param_specs(PlannerConfig)),
        'node': (AStarNodeConfig(), param_specs(AStarNodeConfig)),
    }


@dataclass(frozen=True)
class GoalMove:
    """A goal in the lethal zone, moved to the nearest free cell within ``goal_tolerance``."""

    requested: np.ndarray    # (2,) the goal as sent
    used: np.ndarray         # (2,) where the path ends
    shift_m: float           # distance between the two [m]


@dataclass
class PlanOutcome:
    """What one replan decided: state, reason, trigger, and the plan when there is one."""

    state: str                        # IDLE, WAITING, PLANNED or FAILED
    reason: str                       # '' when PLANNED, else why not
    trigger: str                      # what asked for this replan
    result: Optional[PlanResult] = None          # None unless a plan was attempted
    path: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))   # empty unless PLANNED
    costmap: Optional[Costmap] = None            # the costmap planned on (live points marked)
    costmap_changed: bool = False     # differs from the costmap of the previous outcome
    goal_move: Optional[GoalMove] = None         # set when the planned goal had to move
    goal_move_is_new: bool = False    # the first outcome reporting this goal's move

    @property
    def planned(self) -> bool:
        """Tell whether a plan was attempted (PLANNED or FAILED)."""
        return self.state in ('PLANNED', 'FAILED')


class Replanner:
    """When to replan, with which obstacle points, and what the plan gave."""

    def __init__(self, config: AStarNodeConfig = AStarNodeConfig(),
                 planner_config: PlannerConfig = PlannerConfig()):
        self.config = config
        self.planner_config = planner_config
        self._costmap: Optional[Costmap] = None     # the map's costmap, without live points
        self._shown_costmap: Optional[Costmap] = None
        self._pose: Optional[np.ndarray] = None     # (2,) start of the next plan
        self._goal: Optional[np.ndarray] = None
        self._obstacles = (-math.inf, np.zeros((0, 2)))    # (receipt time, points)
        self._path = np.zeros((0, 2))
        self._pending: Optional[str] = None         # the trigger of an event-driven replan
        self._last_replan = -math.inf
        self._goal_move_reported = False            # for the current goal
        self.status = {'state': 'IDLE', 'reason': 'no goal yet', 'plans': 0, 'failures': 0}

    # ------------------------------------------------------------------ inputs
    @property
    def path(self) -> np.ndarray:
        """Return the current (K, 2) path; empty before the first plan or after a failure."""
        return self._path

    @property
    def poll_period_s(self) -> float:
        """Return how often a timer should call :meth:`update` to keep the periodic rate [s]."""
        return min(_MAX_POLL_S, 0.5 / self.config.replan_rate_hz)

    def on_map(self, costmap: Costmap) -> None:
        """Take a new map's costmap (the caller shows it as is); replan at once."""
        self._costmap = self._shown_costmap = costmap
        self.request('new map')

    def on_pose(self, xy) -> None:
        """Take the robot's position, the start of the next plan; the first one replans."""
        first = self._pose is None
        self._pose = np.asarray(xy, dtype=float)[:2].copy()
        if first and self._goal is not None:
            self.request('first odometry')

    def on_goal(self, xy) -> bool:
        """Take a goal (map frame); a different one replans at once. Return whether it is new."""
        goal = np.asarray(xy, dtype=float)[:2].copy()
        if self._goal is not None and np.allclose(goal, self._goal, atol=1e-6):
            return False
        self._goal, self._goal_move_reported = goal, False
        self.request('new goal')
        return True

    def clear_goal(self) -> bool:
        """Forget the goal (cancelled): IDLE at the next update. Return whether one was set."""
        had_goal, self._goal = self._goal is not None, None
        self._path = np.zeros((0, 2))
        self.request('goal cancelled')
        return had_goal

    def on_obstacles(self, now: float, points) -> bool:
        """Keep live obstacle points (map frame); replan at once if they block the path."""
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        self._obstacles = (now, points)
        blocked = (self._costmap is not None
                   and points_near_path(self._costmap, self._path, points)
                   and not path_is_collision_free(self._costmap.with_points(points),
                                                  self._path))
        if blocked:
            self.request('obstacle on the path')
        return blocked

    def request(self, trigger: str) -> None:
        """Ask for a replan at the next :meth:`update` (the first pending trigger is kept)."""
        self._pending = self._pending or trigger

    # ------------------------------------------------------------------ planning
    def due(self, now: float) -> Optional[str]:
        """Return the trigger of the replan due at ``now``, or None."""
        if self._pending is not None:
            return self._pending
        if now - self._last_replan >= 1.0 / self.config.replan_rate_hz - _DUE_SLACK_S:
            return 'periodic'
        return None

    def update(self, now: float) -> Optional[PlanOutcome]:
        """Replan if one is due (:meth:`due`); return its outcome, or None."""
        trigger = self.due(now)
        return self.replan(now, trigger) if trigger is not None else None

    def live_costmap(self, now: float) -> Optional[Costmap]:
        """Return the map's costmap with the obstacle points younger than obstacle_timeout."""
        received, points = self._obstacles
        if (self._costmap is None or points.shape[0] == 0
                or now - received > self.config.obstacle_timeout):
            return self._costmap
        return self._costmap.with_points(points)

    def replan(self, now: float, trigger: str) -> PlanOutcome:
        """Plan from the pose to the goal now (or say what is missing)."""
        self._pending, self._last_replan = None, now
        missing = [name for name, value in (('map', self._costmap), ('odometry', self._pose))
                   if value is None]
        if self._goal is None:
            outcome = PlanOutcome('IDLE', 'no goal yet', trigger)
        elif missing:
            outcome = PlanOutcome('WAITING', 'waiting for ' + ' and '.join(missing), trigger)
        else:
            outcome = self._plan(now, trigger)
        self._record(outcome)
        return outcome

    def _plan(self, now: float, trigger: str) -> PlanOutcome:
        costmap = self.live_costmap(now)
        try:
            result = plan_path(costmap, self._pose, self._goal, self.planner_config)
        except Exception as exc:     # a planner bug must not stop the replanning
            result = PlanResult(False, reason=f'planner error: {type(exc).__name__}: {exc}')
        changed = costmap is not self._shown_costmap
        self._shown_costmap = costmap
        if not result.success:
            self._path = np.zeros((0, 2))
            return PlanOutcome('FAILED', result.reason, trigger, result, costmap=costmap,
                               costmap_changed=changed)
        self._path = result.path
        move = None
        if result.goal_moved_m > 0.0:
            move = GoalMove(self._goal.copy(), result.path[-1].copy(), result.goal_moved_m)
        is_new = move is not None and not self._goal_move_reported
        self._goal_move_reported |= is_new
        return PlanOutcome('PLANNED', '', trigger, result, result.path, costmap, changed,
                           move, is_new)

    def _record(self, outcome: PlanOutcome) -> None:
        """Update :attr:`status`, the flat key/values the node publishes as diagnostics."""
        status = self.status
        status.update(state=outcome.state, reason=outcome.reason, trigger=outcome.trigger)
        if not outcome.planned:
            return
        result = outcome.result
        status['plans'] += 1
        status['failures'] += int(not result.success)
        move = outcome.goal_move
        used = move.used if move is not None else (self._goal if result.success else None)
        status.update(
            success=result.success, plan_ms=round(result.plan_ms, 2),
            length_m=round(result.length_m, 3), path_points=int(result.path.shape[0]),
            start_moved_m=round(result.start_moved_m, 3),
            goal_requested=_xy_text(self._goal),
            goal_used=_xy_text(used) if used is not None else 'none (no plan)',
            goal_moved_m=round(result.goal_moved_m, 3), expanded_cells=result.expanded_cells)


def _xy_text(xy) -> str:
    return f'{xy[0]:.3f}, {xy[1]:.3f}'
