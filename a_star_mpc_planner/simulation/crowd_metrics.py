"""
What crowd-navigation benchmarks measure, from a run's samples (plain numpy).

The input is the run sampled at times ``t`` (T,): the robot's position and world-frame
velocity (T, 2) each, and every person's position (T, P, 2), NaN while absent, with their
radii (P,). Distances are between the discs' edges (robot radius to person radius).

- **collisions**, split by fault: a contact is the first sample of a person's disc
  overlapping the robot's. It is **robot-at-fault** when the robot was moving (faster
  than :data:`STILL_MPS`) towards the person (its velocity has a positive component
  along the line to the person's centre), else **person-at-fault** (the robot was still,
  or moving away: replayed people do not yield). Each contact also says how long the
  person had been there (present without a break) and how far from the robot they were
  when they came (edge to edge: a person who appears near the robot, as a recorded track
  does at the edge of the area it was recorded in, leaves it no time to get out of the
  way), the robot's speed, and how fast each of them closed on the other (the velocity
  component along the line between the centres; the person's from its last two samples):
  the **mover** is ``robot``, ``person``, ``both`` or ``neither`` by which closed faster
  than :data:`STILL_MPS`. With ``min_seen_s``, a contact with a person there for less
  than that (one who appears on or next to the robot, as a replayed track may) is
  reported but not counted.
- **least distance** to a person, over the run and over the samples while the robot moves.
- **personal-space time**: the seconds a person is within :data:`PERSONAL_SPACE_M` of the
  robot (edge to edge), each sample counting its interval to the next.
- **path irregularity**: the robot's heading change per metre driven beyond the path's
  own, ``turn(trajectory) / length(trajectory) - turn(path) / length(path)`` [rad/m], with
  both polylines resampled every :data:`TURN_STEP_M` of arc length first (the direction of
  travel, not the body yaw: the robot is holonomic).
- **T/T0**: the time to goal against the same world without its people.
"""

from dataclasses import asdict, dataclass
import math
from typing import List, Optional, Tuple

import numpy as np

from ..common.geometry import arc_lengths, points_at_arc_length, wrap_angle

PERSONAL_SPACE_M = 0.5      # edge-to-edge distance of the personal space [m]
STILL_MPS = 0.05            # the robot is still below this speed [m/s]
TURN_STEP_M = 0.1           # arc-length step of the irregularity's resampling [m]


@dataclass
class Contact:
    """The start of one contact of the robot with a person (see the module docstring)."""

    time_s: float
    person: int
    robot_at_fault: bool
    seen_s: float = math.inf            # how long the person had been there
    came_gap_m: float = math.inf        # their gap to the robot when they came [m]
    robot_speed_mps: float = 0.0
    robot_closing_mps: float = 0.0      # the robot's velocity towards the person
    person_closing_mps: float = 0.0     # the person's velocity towards the robot

    @property
    def mover(self) -> str:
        """Return who moved towards the other: robot, person, both or neither."""
        robot = self.robot_closing_mps > STILL_MPS
        person = self.person_closing_mps > STILL_MPS
        return {(True, True): 'both', (True, False): 'robot', (False, True): 'person',
                (False, False): 'neither'}[(robot, person)]


@dataclass
class CrowdMetrics:
    """The figures of one run among people (see the module docstring)."""

    goal_reached: bool
    time_to_goal_s: float                   # nan when not reached
    robot_at_fault_collisions: int
    person_at_fault_collisions: int
    least_person_distance_m: float          # inf when no person was ever there
    least_person_distance_moving_m: float   # the same, while the robot moves
    personal_space_s: float
    path_irregularity_rad_per_m: float
    time_ratio: float                       # T / T0; nan when either is unknown

    def as_dict(self) -> dict:
        """Return the figures as a JSON-ready dict (non-finite numbers as None)."""
        return {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                for k, v in asdict(self).items()}


def turning(xy, step_m: float = TURN_STEP_M) -> Tuple[float, float]:
    """Return (total absolute direction change [rad], length [m]) of a polyline (K, 2)."""
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    xy = xy[np.isfinite(xy).all(axis=1)]
    if len(xy) < 2:
        return 0.0, 0.0
    arc = arc_lengths(xy)
    if arc[-1] < 2.0 * step_m:
        return 0.0, float(arc[-1])
    points = points_at_arc_length(xy, np.arange(0.0, arc[-1], step_m), arc)
    step = np.diff(points, axis=0)
    heading = np.arctan2(step[:, 1], step[:, 0])
    return float(np.abs(wrap_angle(np.diff(heading))).sum()), float(arc[-1])


def person_gaps(robot_xy, people_xy, people_radius, robot_radius: float) -> np.ndarray:
    """Edge-to-edge gaps (T, P) of the robot to each person (NaN while a person is absent)."""
    robot_xy = np.asarray(robot_xy, dtype=float).reshape(-1, 1, 2)
    people_xy = np.asarray(people_xy, dtype=float).reshape(len(robot_xy), -1, 2)
    centre = np.linalg.norm(people_xy - robot_xy, axis=2)
    return centre - np.asarray(people_radius, dtype=float).reshape(1, -1) - robot_radius


def contacts(robot_xy, robot_velocity, people_xy, people_radius, robot_radius: float,
             times) -> List[Contact]:
    """Return every contact's start (a person's disc newly overlapping the robot's)."""
    times = np.asarray(times, dtype=float).reshape(-1)
    gaps = person_gaps(robot_xy, people_xy, people_radius, robot_radius)
    with np.errstate(invalid='ignore'):
        touching = gaps < 0.0                           # NaN (absent) is not touching
    starts = touching.copy()
    starts[1:] &= ~touching[:-1]
    velocity = np.asarray(robot_velocity, dtype=float).reshape(-1, 2)
    robot_xy = np.asarray(robot_xy, dtype=float).reshape(-1, 2)
    people_xy = np.asarray(people_xy, dtype=float).reshape(len(robot_xy), -1, 2)
    present = np.isfinite(people_xy).all(axis=2)
    out = []
    for k, person in zip(*np.nonzero(starts)):
        towards = people_xy[k, person] - robot_xy[k]
        speed = float(np.hypot(*velocity[k]))
        at_fault = speed > STILL_MPS and float(velocity[k] @ towards) > 0.0
        unit = towards / max(float(np.hypot(*towards)), 1e-9)
        absent = np.flatnonzero(~present[:k + 1, person])
        first = absent[-1] + 1 if len(absent) else 0
        person_closing = 0.0
        if k > first:
            step = (people_xy[k, person] - people_xy[k - 1, person]) / (times[k] - times[k - 1])
            person_closing = float(-step @ unit)
        out.append(Contact(float(times[k]), int(person), at_fault,
                           seen_s=float(times[k] - times[first]),
                           came_gap_m=float(gaps[first, person]), robot_speed_mps=speed,
                           robot_closing_mps=float(velocity[k] @ unit),
                           person_closing_mps=person_closing))
    return out


def crowd_metrics(times, robot_xy, robot_velocity, people_xy, people_radius,
                  robot_radius: float, path_xy, time_to_goal_s: Optional[float] = None,
                  baseline_time_s: Optional[float] = None,
                  min_seen_s: float = 0.0) -> CrowdMetrics:
    """
    Return the :class:`CrowdMetrics` of one run (arrays as in the module docstring).

    ``path_xy``: the path the robot was given (for the irregularity); ``time_to_goal_s``:
    None when the goal was not reached; ``baseline_time_s``: T0 (None: unknown);
    ``min_seen_s``: a contact counts only with a person there at least that long.
    """
    times = np.asarray(times, dtype=float).reshape(-1)
    robot_xy = np.asarray(robot_xy, dtype=float).reshape(-1, 2)
    velocity = np.asarray(robot_velocity, dtype=float).reshape(-1, 2)
    people_xy = np.asarray(people_xy, dtype=float).reshape(len(times), -1, 2)
    gaps = person_gaps(robot_xy, people_xy, people_radius, robot_radius)
    nearest = np.full(len(times), np.inf)
    if gaps.shape[1]:
        present = np.isfinite(gaps)
        nearest = np.where(present.any(axis=1), np.where(present, gaps, np.inf).min(axis=1),
                           np.inf)
    moving = np.hypot(velocity[:, 0], velocity[:, 1]) > STILL_MPS
    intervals = np.diff(times, append=times[-1]) if len(times) else np.zeros(0)
    found = [c for c in contacts(robot_xy, velocity, people_xy, people_radius, robot_radius,
                                 times) if c.seen_s >= min_seen_s]
    robot_turn, robot_length = turning(robot_xy)
    path_turn, path_length = turning(path_xy)
    irregularity = ((robot_turn / robot_length if robot_length > 0.0 else 0.0)
                    - (path_turn / path_length if path_length > 0.0 else 0.0))
    reached = time_to_goal_s is not None and math.isfinite(time_to_goal_s)
    ratio = math.nan
    if reached and baseline_time_s is not None and baseline_time_s > 0.0:
        ratio = float(time_to_goal_s) / float(baseline_time_s)
    return CrowdMetrics(
        goal_reached=bool(reached),
        time_to_goal_s=float(time_to_goal_s) if reached else math.nan,
        robot_at_fault_collisions=sum(c.robot_at_fault for c in found),
        person_at_fault_collisions=sum(not c.robot_at_fault for c in found),
        least_person_distance_m=float(nearest.min()) if len(nearest) else math.inf,
        least_person_distance_moving_m=(float(nearest[moving].min()) if moving.any()
                                        else math.inf),
        personal_space_s=float(intervals[nearest < PERSONAL_SPACE_M].sum()),
        path_irregularity_rad_per_m=float(irregularity),
        time_ratio=ratio)


class CrowdRecording:
    """Samples of a run, appended as it goes; :meth:`metrics` reduces them."""

    def __init__(self, people_radius, robot_radius: float):
        self.people_radius = np.asarray(people_radius, dtype=float).reshape(-1)
        self.robot_radius = float(robot_radius)
        self.times: List[float] = []
        self.robot_xy: List[np.ndarray] = []
        self.robot_velocity: List[np.ndarray] = []
        self.people_xy: List[np.ndarray] = []

    def add(self, time_s: float, robot_xy, robot_velocity, people_xy) -> None:
        """Add one sample: world-frame robot position and velocity, people (P, 2) (NaN: absent)."""
        self.times.append(float(time_s))
        self.robot_xy.append(np.asarray(robot_xy, dtype=float).reshape(2))
        self.robot_velocity.append(np.asarray(robot_velocity, dtype=float).reshape(2))
        self.people_xy.append(np.asarray(people_xy, dtype=float).reshape(-1, 2))

    def arrays(self):
        """Return the samples as arrays: times, robot xy, robot velocity, people (T, P, 2)."""
        return (np.asarray(self.times, dtype=float), np.reshape(self.robot_xy, (-1, 2)),
                np.reshape(self.robot_velocity, (-1, 2)),
                np.reshape(self.people_xy, (-1, len(self.people_radius), 2)))

    def metrics(self, path_xy, time_to_goal_s=None, baseline_time_s=None,
                min_seen_s: float = 0.0) -> CrowdMetrics:
        """Return the :class:`CrowdMetrics` of the samples so far."""
        return crowd_metrics(*self.arrays(), self.people_radius, self.robot_radius, path_xy,
                             time_to_goal_s, baseline_time_s, min_seen_s)

    def contacts(self) -> List[Contact]:
        """Return every contact of the samples so far, with its detail."""
        times, robot_xy, velocity, people_xy = self.arrays()
        return contacts(robot_xy, velocity, people_xy, self.people_radius, self.robot_radius,
                        times)


def world_velocity(state) -> np.ndarray:
    """Return the world-frame (vx, vy) of a state ``[px, py, yaw, vx, vy, wz]`` (body twist)."""
    c, s = math.cos(state[2]), math.sin(state[2])
    return np.array([c * state[3] - s * state[4], s * state[3] + c * state[4]])
