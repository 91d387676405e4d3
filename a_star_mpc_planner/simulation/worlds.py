"""
Maps and worlds on disk: ROS map_server PGM + YAML maps and the simulator's world files.

A map is read exactly as ``nav2_map_server`` reads it in ``trinary`` mode: a pixel's
occupancy probability is ``(255 - value) / 255`` (or ``value / 255`` with ``negate: 1``);
above ``occupied_thresh`` it is occupied (100), below ``free_thresh`` free (0), otherwise
unknown (-1). Row 0 of :attr:`OccupancyMap.data` is the *bottom* row of the image (the
``nav_msgs/OccupancyGrid`` convention), so cell ``(row, col)`` has its centre at
``origin + ((col + 0.5) * resolution, (row + 0.5) * resolution)``.

A world file (``<name>.world.yaml``) names a map and gives the start pose, a default goal
and optional dynamic obstacles (discs that move along waypoints and/or appear mid-run)::

    map: office.yaml                 # relative to the world file
    start: [x, y, yaw]
    goal: [x, y, yaw]
    obstacles:
      - {radius: 0.25, waypoints: [[x, y], [x, y]], speed: 0.3}   # ping-pongs
      - {radius: 0.3, waypoints: [[x, y]], appear_within_m: 2.0}  # appears near the robot
      - {radius: 0.25, track: [[t, x, y], [t, x, y], ...]}        # a timed track

A timed track (a recorded or generated walker) is absent before its first time, moves by
linear interpolation between its samples and is gone after its last; its times must be
strictly increasing.

Every problem with a file raises :class:`MapFormatError` naming the file and the fault.
"""

from dataclasses import dataclass, field
import math
import os
from typing import List, Optional, Sequence, Tuple

import numpy as np
import yaml

from ..common.occupancy import FREE, OCCUPIED, UNKNOWN
from ..common.source_tree import source_path

WORLD_SUFFIX = '.world.yaml'


class MapFormatError(ValueError):
    """A map or world file is missing, unreadable or malformed."""


@dataclass
class OccupancyMap:
    """An occupancy grid: int8 ``data`` (H, W) with row 0 at the bottom, values 0/100/-1."""

    data: np.ndarray
    resolution: float
    origin: Tuple[float, float, float] = (0.0, 0.0, 0.0)   # x, y, yaw of cell (0, 0) corner

    @property
    def origin_xy(self) -> Tuple[float, float]:
        """Return the x, y of the map's lower-left corner."""
        return (float(self.origin[0]), float(self.origin[1]))

    @property
    def size_m(self) -> Tuple[float, float]:
        """Width and height of the map in metres."""
        return (self.data.shape[1] * self.resolution, self.data.shape[0] * self.resolution)

    def occupied_mask(self) -> np.ndarray:
        """Boolean (H, W): cells that are occupied (unknown cells are not)."""
        return self.data >= OCCUPIED

    def cell_of(self, xy) -> Tuple[np.ndarray, np.ndarray]:
        """(row, col) integer indices of world points (may lie outside the grid)."""
        p = np.asarray(xy, dtype=float).reshape(-1, 2)
        col = np.floor((p[:, 0] - self.origin[0]) / self.resolution).astype(int)
        row = np.floor((p[:, 1] - self.origin[1]) / self.resolution).astype(int)
        return row, col

    def occupied_centres(self) -> np.ndarray:
        """(M, 2) world x, y of the centres of the occupied cells."""
        rows, cols = np.nonzero(self.occupied_mask())
        return np.column_stack([self.origin[0] + (cols + 0.5) * self.resolution,
                                self.origin[1] + (rows + 0.5) * self.resolution])


@dataclass
class ObstacleSpec:
    """
    A disc obstacle of a world: static, moving along ``waypoints``, appearing late, or timed.

    With two or more waypoints and ``speed > 0`` it moves along them and back (ping-pong).
    It is absent until the run time reaches ``appear_time_s`` *and* the robot has come
    within ``appear_within_m`` of its first waypoint (0 disables that trigger).
    With ``track`` (K, 3) rows ``[t, x, y]`` it is a timed track instead: present from its
    first time to its last, linearly interpolated in between (``waypoints`` are its points).
    """

    radius: float
    waypoints: np.ndarray                   # (K, 2)
    speed: float = 0.0
    appear_time_s: float = 0.0
    appear_within_m: float = 0.0
    track: Optional[np.ndarray] = None      # (K, 3) [t, x, y], times strictly increasing

    @property
    def is_person(self) -> bool:
        """Tell whether it is a person: a timed track, or waypoints walked at a speed."""
        return self.track is not None or (self.speed > 0.0 and len(self.waypoints) > 1)

    def position_at(self, time_s: float) -> Optional[np.ndarray]:
        """Return a timed track's (x, y) at ``time_s``, None outside its times."""
        t = self.track[:, 0]
        if not t[0] <= time_s <= t[-1]:
            return None
        return np.array([np.interp(time_s, t, self.track[:, 1]),
                         np.interp(time_s, t, self.track[:, 2])])


@dataclass
class World:
    """A simulator world: a map, the robot's start pose, a default goal and dynamic obstacles."""

    name: str
    map: OccupancyMap
    start: Tuple[float, float, float]
    goal: Tuple[float, float, float]
    obstacles: List[ObstacleSpec] = field(default_factory=list)
    description: str = ''
    map_yaml_path: str = ''


def _fail(path: str, what: str):
    raise MapFormatError(f'{path}: {what}')


def _read_yaml(path: str) -> dict:
    if not os.path.isfile(path):
        _fail(path, 'file not found')
    try:
        with open(path) as f:
            data = yaml.safe_load(f)
    except (OSError, yaml.YAMLError) as exc:
        _fail(path, f'not valid YAML ({exc})')
    if not isinstance(data, dict):
        _fail(path, 'expected a YAML mapping at the top level')
    return data


def _number(path, data, key, default=None) -> float:
    if key not in data:
        if default is None:
            _fail(path, f'missing required key {key!r}')
        return default
    value = data[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        _fail(path, f'{key!r} must be a finite number, got {value!r}')
    return float(value)


def _vector(path, value, n, key) -> Tuple[float, ...]:
    try:
        out = tuple(float(v) for v in value)
    except (TypeError, ValueError):
        _fail(path, f'{key!r} must be a list of {n} numbers, got {value!r}')
    if len(out) != n or not all(math.isfinite(v) for v in out):
        _fail(path, f'{key!r} must be a list of {n} finite numbers, got {value!r}')
    return out


def _read_pgm(path: str) -> np.ndarray:
    from PIL import Image, UnidentifiedImageError
    if not os.path.isfile(path):
        _fail(path, 'map image not found')
    try:
        with Image.open(path) as img:
            img.load()
            if img.mode not in ('L', 'LA', 'P', 'RGB', 'RGBA', '1', 'I', 'I;16'):
                _fail(path, f'unsupported image mode {img.mode}')
            pixels = np.asarray(img.convert('L'), dtype=np.float64)
    except (OSError, UnidentifiedImageError, SyntaxError, ValueError) as exc:
        _fail(path, f'cannot read map image ({exc})')
    if pixels.ndim != 2 or pixels.size == 0:
        _fail(path, 'map image is empty')
    return pixels


def load_map(yaml_path: str) -> OccupancyMap:
    """Load a map_server map (YAML metadata + image) as an :class:`OccupancyMap`."""
    meta = _read_yaml(yaml_path)
    if 'image' not in meta or not isinstance(meta['image'], str) or not meta['image']:
        _fail(yaml_path, "missing required key 'image' (the PGM file name)")
    resolution = _number(yaml_path, meta, 'resolution')
    if resolution <= 0.0:
        _fail(yaml_path, f"'resolution' must be > 0, got {resolution}")
    if 'origin' not in meta:
        _fail(yaml_path, "missing required key 'origin' ([x, y, yaw])")
    origin = _vector(yaml_path, meta['origin'], 3, 'origin')
    occupied_thresh = _number(yaml_path, meta, 'occupied_thresh', 0.65)
    free_thresh = _number(yaml_path, meta, 'free_thresh', 0.25)
    if not 0.0 <= free_thresh < occupied_thresh <= 1.0:
        _fail(yaml_path, f'need 0 <= free_thresh < occupied_thresh <= 1, got '
                         f'{free_thresh}, {occupied_thresh}')
    negate = meta.get('negate', 0)
    if negate not in (0, 1, False, True):
        _fail(yaml_path, f"'negate' must be 0 or 1, got {negate!r}")
    mode = meta.get('mode', 'trinary')
    if mode not in ('trinary', 'scale'):
        _fail(yaml_path, f"'mode' {mode!r} is not supported (use trinary or scale)")
    image_path = meta['image']
    if not os.path.isabs(image_path):
        image_path = os.path.join(os.path.dirname(os.path.abspath(yaml_path)), image_path)
    pixels = _read_pgm(image_path)
    p = pixels / 255.0 if negate else (255.0 - pixels) / 255.0
    data = np.full(p.shape, UNKNOWN, dtype=np.int8)
    data[p > occupied_thresh] = OCCUPIED
    data[p < free_thresh] = FREE
    if mode == 'scale':
        middle = (p >= free_thresh) & (p <= occupied_thresh)
        scaled = 99.0 * (p - free_thresh) / (occupied_thresh - free_thresh)
        data[middle] = np.round(scaled[middle]).astype(np.int8)
    return OccupancyMap(data=np.flipud(data).copy(), resolution=resolution, origin=origin)


def save_map(yaml_path: str, occupancy_map: OccupancyMap) -> None:
    """Write ``occupancy_map`` as ``<name>.pgm`` + ``<name>.yaml`` (map_server trinary format)."""
    from PIL import Image
    data = np.flipud(np.asarray(occupancy_map.data))
    pixels = np.full(data.shape, 205, dtype=np.uint8)   # unknown: grey, as map_saver writes
    pixels[data == FREE] = 254
    pixels[data >= OCCUPIED] = 0
    image_name = os.path.splitext(os.path.basename(yaml_path))[0] + '.pgm'
    Image.fromarray(pixels, mode='L').save(
        os.path.join(os.path.dirname(os.path.abspath(yaml_path)), image_name))
    meta = {'image': image_name, 'mode': 'trinary',
            'resolution': float(occupancy_map.resolution),
            'origin': [float(v) for v in occupancy_map.origin],
            # free_thresh 0.196 keeps grey 205 unknown ((255 - 205) / 255 = 0.196 is not < it)
            'negate': 0, 'occupied_thresh': 0.65, 'free_thresh': 0.196}
    with open(yaml_path, 'w') as f:
        yaml.safe_dump(meta, f, sort_keys=False, default_flow_style=None)


def _obstacle(path: str, index: int, raw) -> ObstacleSpec:
    key = f'obstacles[{index}]'
    if not isinstance(raw, dict):
        _fail(path, f'{key} must be a mapping')
    radius = _number(path, raw, 'radius')
    if radius <= 0.0:
        _fail(path, f'{key}.radius must be > 0')
    if 'track' in raw:
        samples = _track(path, key, raw['track'])
        return ObstacleSpec(radius, samples[:, 1:].copy(), track=samples)
    waypoints = raw.get('waypoints')
    if not isinstance(waypoints, list) or not waypoints:
        _fail(path, f'{key}.waypoints must be a non-empty list of [x, y]')
    points = np.array([_vector(path, w, 2, f'{key}.waypoints') for w in waypoints])
    speed = _number(path, raw, 'speed', 0.0)
    appear_time = _number(path, raw, 'appear_time_s', 0.0)
    appear_within = _number(path, raw, 'appear_within_m', 0.0)
    if speed < 0.0 or appear_time < 0.0 or appear_within < 0.0:
        _fail(path, f'{key}: speed, appear_time_s and appear_within_m must be >= 0')
    return ObstacleSpec(radius, points, speed, appear_time, appear_within)


def _track(path: str, key: str, raw) -> np.ndarray:
    """Read a timed track's ``[[t, x, y], ...]`` (at least one sample, times increasing)."""
    if not isinstance(raw, list) or not raw:
        _fail(path, f'{key}.track must be a non-empty list of [t, x, y]')
    samples = np.array([_vector(path, row, 3, f'{key}.track') for row in raw])
    if np.any(np.diff(samples[:, 0]) <= 0.0):
        _fail(path, f'{key}.track: the times must be strictly increasing')
    return samples


def load_world(world_path: str) -> World:
    """Load a ``*.world.yaml`` and the map it names."""
    meta = _read_yaml(world_path)
    if not isinstance(meta.get('map'), str):
        _fail(world_path, "missing required key 'map' (a map_server YAML file)")
    map_path = meta['map']
    if not os.path.isabs(map_path):
        map_path = os.path.join(os.path.dirname(os.path.abspath(world_path)), map_path)
    for key in ('start', 'goal'):
        if key not in meta:
            _fail(world_path, f'missing required key {key!r} ([x, y, yaw])')
    start = _vector(world_path, meta['start'], 3, 'start')
    goal = _vector(world_path, meta['goal'], 3, 'goal')
    raw_obstacles = meta.get('obstacles') or []
    if not isinstance(raw_obstacles, list):
        _fail(world_path, "'obstacles' must be a list")
    obstacles = [_obstacle(world_path, i, o) for i, o in enumerate(raw_obstacles)]
    name = os.path.basename(world_path)
    name = name[:-len(WORLD_SUFFIX)] if name.endswith(WORLD_SUFFIX) else os.path.splitext(name)[0]
    return World(name=str(meta.get('name', name)), map=load_map(map_path), start=start,
                 goal=goal, obstacles=obstacles, description=str(meta.get('description', '')),
                 map_yaml_path=map_path)


def worlds_dir() -> str:
    """Return the source tree's built-in worlds (the ROS layer's share.worlds_dir: installed)."""
    return source_path('worlds')


def builtin_world_names(directory: Optional[str] = None) -> List[str]:
    """Names of the built-in worlds, sorted."""
    directory = directory or worlds_dir()
    if not os.path.isdir(directory):
        return []
    return sorted(f[:-len(WORLD_SUFFIX)] for f in os.listdir(directory)
                  if f.endswith(WORLD_SUFFIX))


def resolve_world(name_or_path: str, directory: Optional[str] = None) -> str:
    """Return the world file of a built-in world name, or ``name_or_path`` if a file."""
    if os.path.isfile(name_or_path):
        return name_or_path
    candidate = os.path.join(directory or worlds_dir(), name_or_path + WORLD_SUFFIX)
    if os.path.isfile(candidate):
        return candidate
    known = ', '.join(builtin_world_names(directory)) or 'none found'
    raise MapFormatError(f'unknown world {name_or_path!r} (built-in worlds: {known})')


def occupancy_from_rectangles(size_m: Sequence[float], resolution: float,
                              rectangles: Sequence[Sequence[float]],
                              border: bool = True) -> OccupancyMap:
    """Build a free map of ``size_m`` with occupied axis-aligned boxes ``(x0, y0, x1, y1)``."""
    width = int(round(size_m[0] / resolution))
    height = int(round(size_m[1] / resolution))
    data = np.zeros((height, width), dtype=np.int8)
    centres_x = (np.arange(width) + 0.5) * resolution
    centres_y = (np.arange(height) + 0.5) * resolution
    for x0, y0, x1, y1 in rectangles:
        cols = (centres_x >= min(x0, x1)) & (centres_x <= max(x0, x1))
        rows = (centres_y >= min(y0, y1)) & (centres_y <= max(y0, y1))
        data[np.ix_(rows, cols)] = OCCUPIED
    if border:
        data[0, :] = data[-1, :] = OCCUPIED
        data[:, 0] = data[:, -1] = OCCUPIED
    return OccupancyMap(data=data, resolution=resolution, origin=(0.0, 0.0, 0.0))
