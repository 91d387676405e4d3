#!/usr/bin/env python3
"""
Regenerate the built-in worlds' map files (``<name>.pgm`` + ``<name>.yaml``).

Run from anywhere: ``python worlds/generate_maps.py``. Each map is a set of axis-aligned
walls on a 0.05 m grid with a border wall; the ``*.world.yaml`` files next to the maps
(start, goal, dynamic obstacles) are written by hand.
"""

import os
import sys

RESOLUTION = 0.05
WALL = 0.10   # wall thickness [m]

# name: (size [m], walls as (x0, y0, x1, y1) boxes)
MAPS = {
    # 8 m x 6 m, nothing inside.
    'open_room': ((8.0, 6.0), []),
    # Three rooms joined by 1.0 m doorways (wall at x=4 open at y 5..6; at x=8 open at y 1.5..2.5).
    'office': ((12.0, 8.0), [
        (4.0, 0.0, 4.0 + WALL, 5.0), (4.0, 6.0, 4.0 + WALL, 8.0),
        (8.0, 0.0, 8.0 + WALL, 1.5), (8.0, 2.5, 8.0 + WALL, 8.0),
        (0.0, 7.0, 1.5, 7.0 + WALL),   # a shelf in the first room, off the path
    ]),
    # 14 m x 3 m corridor with three baffles that leave 1.2 m gaps on alternating sides.
    'corridor_slalom': ((14.0, 3.0), [
        (4.0, 0.0, 4.0 + WALL, 1.8), (7.0, 1.2, 7.0 + WALL, 3.0),
        (10.0, 0.0, 10.0 + WALL, 1.8),
    ]),
    # 10 m x 6 m with a 7.5 m wall down the middle: the goal is behind it (a hairpin).
    'u_turn': ((10.0, 6.0), [(0.0, 2.9, 7.5, 3.1)]),
    # 12 m x 4 m hall; the world file adds a disc that appears on the path mid-run.
    'appearing_obstacle': ((12.0, 4.0), []),
    # 12 m x 6 m hall; the world file adds two people crossing the robot's line.
    'people_crossing': ((12.0, 6.0), []),
    # 12 m x 3 m corridor; the world file adds a person walking towards the robot.
    'person_head_on': ((12.0, 3.0), []),
}


def main(out_dir=None):
    """Write every map in :data:`MAPS` into ``out_dir`` (default: this directory)."""
    here = os.path.dirname(os.path.abspath(__file__))
    sys.path.insert(0, os.path.dirname(here))
    from a_star_mpc_planner.simulation.worlds import occupancy_from_rectangles, save_map
    out_dir = out_dir or here
    for name, (size, walls) in MAPS.items():
        grid = occupancy_from_rectangles(size, RESOLUTION, walls)
        save_map(os.path.join(out_dir, name + '.yaml'), grid)
        print(f'{name}: {grid.data.shape[1]}x{grid.data.shape[0]} cells')


if __name__ == '__main__':
    main(sys.argv[1] if len(sys.argv) > 1 else None)
