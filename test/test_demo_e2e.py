"""End to end: the demo runs the three real nodes over DDS and reaches the goal."""

import json
import os
import subprocess
import sys

from a_star_mpc_planner.demo import EXIT_NO_START


def test_demo_reaches_the_goal_in_the_open_room(tmp_path):
    out = tmp_path / 'demo_output'
    # Held to a timeout: 60 s to start, 60 s to drive the 7.2 m diagonal (~17 s at 0.45 m/s).
    proc = subprocess.run(
        [sys.executable, '-m', 'a_star_mpc_planner.demo', '--world', 'open_room',
         '--output', str(out), '--timeout', '60', '--startup-timeout', '60'],
        capture_output=True, text=True, timeout=170, env=dict(os.environ))
    logs = '\n'.join(f'--- {f}\n' + (out / 'logs' / f).read_text()[-2000:]
                     for f in sorted(os.listdir(out / 'logs'))) if (out / 'logs').is_dir() else ''
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:] + logs
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['goal_reached'] and summary['collisions'] == 0
    assert summary['final_state'] == 'GOAL_REACHED'
    assert 7.0 < summary['driven_length_m'] < 8.0
    assert summary['closest_approach_m'] > 0.3
    assert summary['contour_error_max_m'] < 0.2
    assert summary['solves'] > 20 and summary['solve_ms_p50'] > 0.0
    assert (out / 'demo_run.png').stat().st_size > 10000
    assert (out / 'solve_times.png').stat().st_size > 5000
    assert 'time to goal' in proc.stdout and 'distance to goal' in proc.stdout


def test_demo_refuses_an_unknown_world(tmp_path):
    proc = subprocess.run([sys.executable, '-m', 'a_star_mpc_planner.demo', '--world', 'nope',
                           '--output', str(tmp_path)], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == EXIT_NO_START and "unknown world 'nope'" in proc.stderr
