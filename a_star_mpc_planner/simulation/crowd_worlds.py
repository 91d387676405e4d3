"""
Crowd worlds of our own: generators of people as timed tracks (plain Python).

Each generator takes a seed and returns a :class:`CrowdScene`: the map (size and wall
boxes), the robot's start and goal, and people as timed tracks (``[t, x, y]`` rows, see
:mod:`.worlds`) who walk straight at 0.5 to 1.5 m/s, appear where they enter and are
gone where they leave. The people are non-reactive: they do not see the robot.

- ``crowd_counterflow``: a 4 m corridor; 10 people walk down it towards the robot.
- ``crowd_junction``: two 4 m corridors cross; the robot goes west to east through the
  junction while 12 people cross it north to south and south to north.
- ``crowd_groups``: a hall with groups of 2 to 4 people standing beside the path, and
  4 people walking past on the far side.
- ``crowd_overtaking``: a 4 m corridor; one person comes from behind along the robot's
  line, faster than it, and overtakes it; 4 more walk the other way along the far wall.

``worlds/generate_maps.py`` writes seed 0 of each as a built-in world;
``benchmarks/crowds.py`` runs several seeds (:func:`crowd_world`).
"""

from dataclasses import dataclass, field
from typing import Callable, Dict, List, Sequence, Tuple

import numpy as np

from .worlds import ObstacleSpec, occupancy_from_rectangles, World

PERSON_RADIUS = 0.25
RESOLUTION = 0.05
STANDING_S = 600.0        # a standing person's track lasts the whole run


@dataclass
class CrowdScene:
    """A generated crowd world before it is a :class:`~.worlds.World` or a file."""

    description: str
    size_m: Tuple[float, float]
    walls: List[Tuple[float, float, float, float]]
    start: Tuple[float, float, float]
    goal: Tuple[float, float, float]
    tracks: List[np.ndarray] = field(default_factory=list)   # (K, 3) [t, x, y] each


def walker(start_xy: Sequence[float], end_xy: Sequence[float], speed: float,
           t0: float) -> np.ndarray:
    """Return the timed track of a walk in a straight line from ``t0`` at ``speed``."""
    start, end = np.asarray(start_xy, dtype=float), np.asarray(end_xy, dtype=float)
    duration = float(np.hypot(*(end - start))) / speed
    return np.array([[t0, *start], [t0 + duration, *end]])


def stander(xy: Sequence[float]) -> np.ndarray:
    """Return the timed track of a person standing at ``xy`` for the whole run."""
    return np.array([[0.0, *xy], [STANDING_S, *xy]])


def _speeds(rng, n):
    return rng.uniform(0.5, 1.5, n)


def counterflow(seed: int) -> CrowdScene:
    """Let 10 people walk down a 16 m x 4 m corridor towards the robot, over 24 s."""
    rng = np.random.default_rng(seed)
    scene = CrowdScene('10 people walk down a 4 m corridor towards the robot (counter-flow)',
                       (16.0, 4.0), [], (1.0, 2.0, 0.0), (15.0, 2.0, 0.0))
    starts = np.sort(rng.uniform(0.0, 24.0, 10))
    for t0, speed in zip(starts, _speeds(rng, 10)):
        y = rng.uniform(0.6, 3.4)
        end_y = float(np.clip(y + rng.uniform(-0.4, 0.4), 0.6, 3.4))
        scene.tracks.append(walker((15.7, y), (0.3, end_y), speed, t0))
    return scene


def junction(seed: int) -> CrowdScene:
    """Let 12 people cross the robot's corridor at a junction of two, both ways."""
    rng = np.random.default_rng(seed)
    scene = CrowdScene('12 people cross a junction of two 4 m corridors, both ways, '
                       'while the robot goes straight through', (14.0, 14.0),
                       [(0.0, 0.0, 5.0, 5.0), (9.0, 0.0, 14.0, 5.0),
                        (0.0, 9.0, 5.0, 14.0), (9.0, 9.0, 14.0, 14.0)],
                       (1.0, 7.0, 0.0), (13.0, 7.0, 0.0))
    starts = np.sort(rng.uniform(0.0, 26.0, 12))
    for k, (t0, speed) in enumerate(zip(starts, _speeds(rng, 12))):
        x = rng.uniform(5.6, 8.4)
        ends = ((x, 13.7), (x + rng.uniform(-0.3, 0.3), 0.3))
        if k % 2:
            ends = ends[::-1]
        scene.tracks.append(walker(ends[0], ends[1], speed, t0))
    return scene


def groups(seed: int) -> CrowdScene:
    """Put groups of 2 to 4 standing people beside the path in a hall; 4 walk past."""
    rng = np.random.default_rng(seed)
    scene = CrowdScene('groups of 2 to 4 people stand beside the path; 4 people walk past',
                       (14.0, 6.0), [], (1.0, 3.0, 0.0), (13.0, 3.0, 0.0))
    for k, x in enumerate((3.0, 6.0, 9.0, 11.5)):
        side = 1.0 if k % 2 == 0 else -1.0
        centre = np.array([x + rng.uniform(-0.4, 0.4), 3.0 + side * rng.uniform(1.3, 1.6)])
        count = int(rng.integers(2, 5))
        angles = rng.uniform(0.0, 2.0 * np.pi) + 2.0 * np.pi * np.arange(count) / count
        for angle in angles:
            scene.tracks.append(stander(centre + 0.45 * np.array([np.cos(angle),
                                                                  np.sin(angle)])))
    for t0, speed in zip(np.sort(rng.uniform(0.0, 20.0, 4)), _speeds(rng, 4)):
        y = 3.0 + rng.choice([-1.0, 1.0]) * rng.uniform(0.5, 0.8)
        scene.tracks.append(walker((13.7, y), (0.3, y), speed, t0))
    return scene


def overtaking(seed: int) -> CrowdScene:
    """Let one person overtake the robot along its line; 4 walk the other way far off."""
    rng = np.random.default_rng(seed)
    scene = CrowdScene('a person comes from behind along the robot\'s line and overtakes it; '
                       '4 people walk the other way along the far wall', (16.0, 4.0), [],
                       (1.5, 2.0, 0.0), (15.0, 2.0, 0.0))
    y = 2.0 + rng.uniform(-0.2, 0.2)
    scene.tracks.append(walker((0.3, y), (15.7, y), rng.uniform(0.9, 1.3),
                               rng.uniform(3.0, 6.0)))
    for t0, speed in zip(np.sort(rng.uniform(0.0, 20.0, 4)), _speeds(rng, 4)):
        y = rng.uniform(3.1, 3.4)
        scene.tracks.append(walker((15.7, y), (0.3, y), speed, t0))
    return scene


CROWDS: Dict[str, Callable[[int], CrowdScene]] = {
    'crowd_counterflow': counterflow,
    'crowd_junction': junction,
    'crowd_groups': groups,
    'crowd_overtaking': overtaking,
}


def crowd_world(name: str, seed: int = 0) -> World:
    """Return the crowd world ``name`` generated with ``seed`` (in memory, no files)."""
    scene = CROWDS[name](seed)
    grid = occupancy_from_rectangles(scene.size_m, RESOLUTION, scene.walls)
    people = [ObstacleSpec(PERSON_RADIUS, track[:, 1:].copy(), track=track)
              for track in scene.tracks]
    return World(name, grid, scene.start, scene.goal, people, scene.description)
