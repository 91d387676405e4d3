"""Map (map_server PGM + YAML) and world loading, including clear errors on bad files."""

import os
import subprocess
import sys

from a_star_mpc_planner.ros.share import package_path
from a_star_mpc_planner.simulation.worlds import (builtin_world_names, FREE, load_map, load_world,
                                                  MapFormatError, OCCUPIED,
                                                  occupancy_from_rectangles, resolve_world,
                                                  save_map, UNKNOWN)
import numpy as np
from PIL import Image
import pytest
from repo_paths import WORLDS_DIR

WORLDS = WORLDS_DIR
BUILTIN = ['appearing_obstacle', 'corridor_slalom', 'crowd_counterflow', 'crowd_groups',
           'crowd_junction', 'crowd_overtaking', 'office', 'open_room', 'people_crossing',
           'person_head_on', 'replay_synthetic', 'u_turn']


def write_pgm(path, pixels):
    Image.fromarray(np.asarray(pixels, dtype=np.uint8), mode='L').save(path)


def write_yaml(path, text):
    with open(path, 'w') as f:
        f.write(text)


def test_pgm_trinary_thresholds_and_row_order(tmp_path):
    # Image rows top to bottom: the bottom image row becomes data row 0.
    write_pgm(tmp_path / 'm.pgm', [[0, 254, 128],
                                   [254, 254, 0]])
    write_yaml(tmp_path / 'm.yaml', 'image: m.pgm\nresolution: 0.1\norigin: [-1.0, 2.0, 0.0]\n'
               'negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.25\n')
    grid = load_map(str(tmp_path / 'm.yaml'))
    np.testing.assert_array_equal(grid.data, [[FREE, FREE, OCCUPIED],
                                              [OCCUPIED, FREE, UNKNOWN]])
    assert grid.data.dtype == np.int8
    assert grid.resolution == 0.1 and grid.origin_xy == (-1.0, 2.0)
    np.testing.assert_allclose(grid.occupied_centres(), [[-0.75, 2.05], [-0.95, 2.15]])
    rows, cols = grid.cell_of([[-0.75, 2.05]])
    assert (rows[0], cols[0]) == (0, 2)


def test_negate_flips_the_meaning(tmp_path):
    write_pgm(tmp_path / 'm.pgm', [[0, 255]])
    write_yaml(tmp_path / 'm.yaml', 'image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n'
               'negate: 1\n')
    np.testing.assert_array_equal(load_map(str(tmp_path / 'm.yaml')).data, [[FREE, OCCUPIED]])


def test_save_then_load_round_trip(tmp_path):
    grid = occupancy_from_rectangles((2.0, 1.0), 0.05, [(0.5, 0.2, 0.8, 0.6)])
    grid.data[5, 5] = UNKNOWN
    save_map(str(tmp_path / 'r.yaml'), grid)
    back = load_map(str(tmp_path / 'r.yaml'))
    np.testing.assert_array_equal(back.data, grid.data)
    assert back.resolution == grid.resolution and back.origin == grid.origin


@pytest.mark.parametrize('yaml_text, message', [
    ('resolution: 0.05\norigin: [0, 0, 0]\n', "missing required key 'image'"),
    ('image: m.pgm\norigin: [0, 0, 0]\n', "missing required key 'resolution'"),
    ('image: m.pgm\nresolution: -0.05\norigin: [0, 0, 0]\n', "'resolution' must be > 0"),
    ('image: m.pgm\nresolution: .nan\norigin: [0, 0, 0]\n', 'must be a finite number'),
    ('image: m.pgm\nresolution: 0.05\n', "missing required key 'origin'"),
    ('image: m.pgm\nresolution: 0.05\norigin: [0, 0]\n', "'origin' must be a list of 3"),
    ('image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nfree_thresh: 0.9\n',
     'free_thresh < occupied_thresh'),
    ('image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nmode: raw\n', 'not supported'),
    ('image: missing.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n', 'map image not found'),
    ('image: m.pgm\nresolution: [0.05\n', 'not valid YAML'),
    ('- just\n- a list\n', 'YAML mapping'),
])
def test_bad_map_yaml_gives_a_clear_error(tmp_path, yaml_text, message):
    write_pgm(tmp_path / 'm.pgm', [[0, 254]])
    write_yaml(tmp_path / 'bad.yaml', yaml_text)
    with pytest.raises(MapFormatError, match=message) as info:
        load_map(str(tmp_path / 'bad.yaml'))
    assert 'bad.yaml' in str(info.value) or 'missing.pgm' in str(info.value)


def test_corrupt_image_and_missing_file(tmp_path):
    (tmp_path / 'm.pgm').write_bytes(b'P5\n not an image at all')
    write_yaml(tmp_path / 'm.yaml', 'image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n')
    with pytest.raises(MapFormatError, match='cannot read map image'):
        load_map(str(tmp_path / 'm.yaml'))
    with pytest.raises(MapFormatError, match='file not found'):
        load_map(str(tmp_path / 'nope.yaml'))


def test_world_file_errors(tmp_path):
    write_pgm(tmp_path / 'm.pgm', [[254, 254]])
    write_yaml(tmp_path / 'm.yaml', 'image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n')
    write_yaml(tmp_path / 'a.world.yaml', 'map: m.yaml\ngoal: [1, 1, 0]\n')
    with pytest.raises(MapFormatError, match="missing required key 'start'"):
        load_world(str(tmp_path / 'a.world.yaml'))
    write_yaml(tmp_path / 'b.world.yaml', 'map: m.yaml\nstart: [0, 0, 0]\ngoal: [1, 1, 0]\n'
               'obstacles:\n  - {radius: 0.2}\n')
    with pytest.raises(MapFormatError, match=r'obstacles\[0\].waypoints'):
        load_world(str(tmp_path / 'b.world.yaml'))
    with pytest.raises(MapFormatError, match='unknown world'):
        resolve_world('no_such_world', WORLDS)
    for track, message in (('[[0, 1, 1], [0, 2, 2]]', 'strictly increasing'),
                           ('[[0, 1]]', r'obstacles\[0\].track'), ('[]', 'non-empty')):
        write_yaml(tmp_path / 'c.world.yaml', 'map: m.yaml\nstart: [0, 0, 0]\ngoal: [1, 1, 0]\n'
                   f'obstacles:\n  - {{radius: 0.2, track: {track}}}\n')
        with pytest.raises(MapFormatError, match=message):
            load_world(str(tmp_path / 'c.world.yaml'))


def test_timed_track_is_read_and_interpolated(tmp_path):
    write_pgm(tmp_path / 'm.pgm', [[254, 254]])
    write_yaml(tmp_path / 'm.yaml', 'image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n')
    write_yaml(tmp_path / 'a.world.yaml', 'map: m.yaml\nstart: [0, 0, 0]\ngoal: [1, 1, 0]\n'
               'obstacles:\n  - {radius: 0.25, track: [[2, 1, 1], [4, 3, 1], [5, 3, 2]]}\n')
    spec = load_world(str(tmp_path / 'a.world.yaml')).obstacles[0]
    assert spec.is_person and spec.track.shape == (3, 3)
    assert spec.position_at(1.99) is None and spec.position_at(5.01) is None
    np.testing.assert_allclose(spec.position_at(3.0), (2.0, 1.0))
    np.testing.assert_allclose(spec.position_at(4.5), (3.0, 1.5))


def test_builtin_worlds_load_and_are_consistent():
    assert builtin_world_names(WORLDS) == BUILTIN
    for name in BUILTIN:
        world = load_world(resolve_world(name, WORLDS))
        grid = world.map
        assert grid.resolution == pytest.approx(0.05)
        assert grid.data[0].min() == OCCUPIED and grid.data[-1].min() == OCCUPIED   # border
        for pose in (world.start, world.goal):
            rows, cols = grid.cell_of([pose[:2]])
            assert grid.data[rows[0], cols[0]] == FREE, f'{name}: {pose} is not free'
    appearing = load_world(resolve_world('appearing_obstacle', WORLDS))
    assert appearing.obstacles[0].appear_within_m > 0.0
    assert load_world(resolve_world('open_room', WORLDS)).obstacles[0].speed > 0.0


def test_package_path_finds_shipped_files_installed_or_not():
    params = package_path('config', 'planner_params_default.yaml')
    assert os.path.isfile(params) and os.path.isdir(package_path('worlds'))
    # Without an ament index (a plain source checkout), the source tree's files.
    env = {k: v for k, v in os.environ.items() if k != 'AMENT_PREFIX_PATH'}
    code = ('from a_star_mpc_planner.ros.share import package_path, worlds_dir; '
            'print(package_path("config", "planner_params_default.yaml")); print(worlds_dir())')
    out = subprocess.run([sys.executable, '-c', code], env=env, capture_output=True, text=True,
                         cwd=os.path.dirname(WORLDS), check=True).stdout.split()
    assert out == [os.path.join(os.path.dirname(WORLDS), 'config',
                                'planner_params_default.yaml'), WORLDS]
