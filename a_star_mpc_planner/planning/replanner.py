"""
a_star_node's policy in plain Python (no rclpy), as :mod:`navigator` is mpc_node's.

:class:`Replanner` decides when to replan (a new goal, a new map, the first pose, a live
obstacle that blocks the current path, a requested replan, and the periodic
``replan_rate_hz``), which live obstacle points to keep (those younger than
``obstacle_timeout``, and not on a moving track), marks them on the costmap and plans with
:func:`a_star.plan_path`.

- **The live costmap** is one :class:`costmap.LiveCostmap` per map, updated in place by
  each scan, only around the cells that changed.
- **Skipped replans.** A periodic replan is skipped while the path is still collision-free
  on the live costmap, the goal is the same, the robot is within ``max_path_deviation`` of
  the path and no obstacle cell has been freed since the plan (nothing got cheaper), as
  Nav2 replans only when the path becomes invalid.
- **Reused search data.** With ``reuse_cost_to_go``, the goal's cost-to-go on the map's
  costmap (:mod:`.cost_to_go`, computed once per map and goal off the planning thread)
  is the A* heuristic of the replans to that goal: live points only add obstacles, so it
  stays admissible and consistent.
- **People are not walls.** With ``ignore_moving_obstacles``, every scan goes through a
  :class:`~a_star_mpc_planner.perception.moving_obstacles.MovingObstacleTracks` (the one
  mpc_node's people tracks use) and the points of confirmed moving tracks are left out:
  the controller avoids people by their predicted motion, so the path does not route
  round where a person was.

Each plan gives a :class:`PlanOutcome`: the state, the reason, the trigger, the path and
where the goal went when it had to move out of the lethal zone. Time is the caller's
``now`` [s], so the benchmarks drive it with simulated time.
"""

from dataclasses import dataclass, field
import math
from typing import Optional

import numpy as np

from ..perception.moving_obstacles import MovingObstacleTracks
from .a_star import path_is_collision_free, plan_path, PlannerConfig, PlanResult
from .a_star_node_config import AStarNodeConfig
from .cost_to_go import CostToGoCache
from .costmap import Costmap, LiveCostmap

# The periodic replan is due once a period has passed, to within this much [s].
_DUE_SLACK_S = 1e-9
# Longest gap between two checks of the periodic replan in a node's timer [s].
_MAX_POLL_S = 0.1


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
        self._live: Optional[LiveCostmap] = None    # the same, with the live points, in place
        self._shown = None                          # (costmap, version) of the last outcome
        self._planned_on = None                     # (live costmap, freed_version) of the path
        self._obstacle_tracks = MovingObstacleTracks()
        self._cost_to_go = CostToGoCache()
        self._pose: Optional[np.ndarray] = None     # (2,) start of the next plan
        self._goal: Optional[np.ndarray] = None
        self._obstacles = (-math.inf, np.zeros((0, 2)))    # (receipt time, points)
        self._path = np.zeros((0, 2))
        self._pending: Optional[str] = None         # the trigger of an event-driven replan
        self._last_replan = -math.inf
        self._goal_move_reported = False            # for the current goal
        self.status = {'state': 'IDLE', 'reason': 'no goal yet', 'plans': 0, 'failures': 0,
                       'skipped_replans': 0}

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
        self._costmap = costmap
        self._live = LiveCostmap(costmap, self.planner_config.goal_clearance)
        self._shown, self._planned_on = (self._live, 0), None
        self._obstacle_tracks.reset()
        self._obstacle_tracks.set_static_map(costmap.map_obstacle, costmap.origin_xy,
                                             costmap.resolution)
        self._obstacles = (-math.inf, np.zeros((0, 2)))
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
        """Take live obstacle points (map frame); replan at once if they block the path."""
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        points = points[np.isfinite(points).all(axis=1)]
        if self.config.ignore_moving_obstacles:
            points = self._obstacle_tracks.update(points, now)
        self._obstacles = (now, points)
        if self._live is None:
            return False
        self._live.set_points(points)
        blocked = not path_is_collision_free(self._live, self._path)
        if blocked:
            self.request('obstacle on the path')
        return blocked

    @property
    def moving_tracks(self) -> int:
        """Return how many confirmed moving tracks the last scan had (their points left out)."""
        if not self.config.ignore_moving_obstacles:
            return 0
        return len(self._obstacle_tracks.moving_tracks())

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
        """Replan if one is due (:meth:`due`) and not skipped; return its outcome, or None."""
        trigger = self.due(now)
        if trigger == 'periodic' and self.path_still_valid(now):
            self._last_replan = now
            self.status['skipped_replans'] += 1
            return None
        return self.replan(now, trigger) if trigger is not None else None

    def path_still_valid(self, now: float) -> bool:
        """Tell whether a periodic replan may be skipped (``skip_valid_replans``)."""
        live = self.live_costmap(now)
        if (not self.config.skip_valid_replans or self._path.shape[0] == 0
                or self._planned_on is None or self._planned_on[0] is not live
                or live.freed_version != self._planned_on[1] or self._pose is None):
            return False
        deviation = np.hypot(*(self._path - self._pose).T).min()
        return (deviation <= self.config.max_path_deviation
                and path_is_collision_free(live, self._path))

    def live_costmap(self, now: float) -> Optional[Costmap]:
        """Return the live costmap: the map's, with the points younger than obstacle_timeout."""
        received, points = self._obstacles
        if (self._live is not None and points.shape[0] > 0
                and now - received > self.config.obstacle_timeout):
            self._obstacles = (received, np.zeros((0, 2)))
            self._live.set_points(self._obstacles[1])
        return self._live

    def replan(self, now: float, trigger: str) -> PlanOutcome:
        """Plan from the pose to the goal now (or say what is missing)."""
        self._pending, self._last_replan = None, now
        missing = self.missing_inputs()
        if self._goal is None:
            outcome = PlanOutcome('IDLE', 'no goal yet', trigger)
        elif missing:
            outcome = PlanOutcome('WAITING', 'waiting for ' + ' and '.join(missing), trigger)
        else:
            outcome = self._plan(now, trigger)
        self._record(outcome)
        return outcome

    def missing_inputs(self) -> list:
        """Return the inputs a plan still needs: 'map', 'odometry' (empty when none)."""
        return [name for name, value in (('map', self._costmap), ('odometry', self._pose))
                if value is None]

    def _plan(self, now: float, trigger: str) -> PlanOutcome:
        costmap = self.live_costmap(now)
        try:
            if self.planner_config.goal_clearance > costmap.exact_distance_m:
                costmap = self._live = LiveCostmap(self._costmap,
                                                   self.planner_config.goal_clearance)
                costmap.set_points(self._obstacles[1])
            result = plan_path(costmap, self._pose, self._goal, self.planner_config,
                               self._goal_cost_to_go())
        except Exception as exc:     # a planner bug must not stop the replanning
            result = PlanResult(False, reason=f'planner error: {type(exc).__name__}: {exc}')
        changed = self._shown != (costmap, costmap.version)
        self._shown = (costmap, costmap.version)
        self._planned_on = (costmap, costmap.freed_version)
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

    @property
    def cost_to_go_ready(self) -> bool:
        """Tell whether the current goal's cost-to-go is ready for the next replan."""
        return self._costmap is not None and self._goal is not None and \
            self._goal_cost_to_go() is not None

    def _goal_cost_to_go(self):
        """Return the goal's cost-to-go on the map when ready (``reuse_cost_to_go``)."""
        if not self.config.reuse_cost_to_go:
            return None
        (row,), (col,), (on_map,) = self._costmap.world_to_cell(self._goal)
        return self._cost_to_go.get(self._costmap, (row, col)) if on_map else None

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
