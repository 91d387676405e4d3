#!/usr/bin/env python3
"""
The planner on a base station, the controller on the robot, over a lossy link (root only).

Each run puts sim_node and mpc_node in a network namespace ``robot`` and a_star_node in
``base``, joined by :mod:`link_emulator` (a userspace TUN relay: delay, jitter, loss and
outages, both ways), with ``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET``. This process records
in ``robot`` (state, diagnostics, collisions) and sends the office world's goal on
``goal_pose`` once both nodes are ready, once, as a user would; the goal crosses the link.

Per run: time to goal (from the goal sent to GOAL_REACHED), the first path (from the goal
sent to the first NAVIGATING: the goal's and the path's trip over the link, and the plan),
time STOPPED from then on while the link was up and its most frequent reasons, the
outage's resume delay (the link back up to the first NAVIGATING), collisions, the link's
traffic each way and the IP fragments it carried (none once the profile's 1400-byte UDP
messages are in use). The goal is sent once
mpc_node has odometry and a_star_node is ready. Variants:

- ``main``: the source tree of ``--baseline-ref`` (``git archive``), as the issue measured;
- ``this``: this tree, with its two-machine settings (the Fast DDS profile
  ``config/fastdds_two_machines.xml`` and a_star_node on mpc_node's ``planner/odom``);
- ``this-no-profile``: this tree without the profile.

    python benchmarks/two_machines.py [--variants main this] [--scenarios none lossy]  # root
"""

import argparse
from collections import Counter
import math
import os
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path[:0] = [ROOT, os.path.join(ROOT, 'benchmarks')]

from link_emulator import cleanup_on_signals, LinkSpec, NamespaceLink  # noqa: E402

SCENARIOS = {            # name: (link spec, outage (s after the goal, duration) or None)
    'none': (LinkSpec(), None),
    'lossy': (LinkSpec(50.0, 20.0, 0.02), None),
    'bad': (LinkSpec(150.0, 50.0, 0.10), None),
    'outage': (LinkSpec(50.0, 20.0, 0.02), (12.0, 3.0)),
}
BASELINE_REF = '59b392c'            # main when issue 22's work started
PROFILE = os.path.join('config', 'fastdds_two_machines.xml')
DOMAINS = range(150, 200)           # the benchmark's own, held by ros.domains' lock
MPC_RATE_HZ = 10.0                  # mpc_node's default: one diagnostics message a cycle


class Run:
    """One run's recording, filled by the recorder node's callbacks (in ``robot``)."""

    def __init__(self):
        self.states = []           # (time, state)
        self.reasons = []          # (time, diagnostics message) while STOPPED
        self.collisions = []
        self.goal_sent = self.reached = None
        self.has_odometry = False  # mpc_node's diagnostics say it has odometry


def _recorder(rclpy_modules, context, run: Run):
    (Node, DiagnosticArray, PoseStamped, String) = rclpy_modules
    node = Node('two_machines_recorder', context=context)
    node.goal_pub = node.create_publisher(PoseStamped, 'goal_pose', 10)

    def on_state(msg):
        now = time.monotonic()
        run.states.append((now, msg.data))
        if msg.data == 'GOAL_REACHED' and run.goal_sent and run.reached is None:
            run.reached = now

    def on_diag(msg):
        for status in msg.status:
            if not status.name.endswith('controller'):
                continue
            ages = {kv.key: kv.value for kv in status.values}
            run.has_odometry = ages.get('odom_age_receipt_s', 'nan') != 'nan'
            if run.states and run.states[-1][1] == 'STOPPED':
                run.reasons.append((time.monotonic(), status.message))
    node.create_subscription(String, 'navigation/state', on_state, 10)
    node.create_subscription(DiagnosticArray, 'mpc/diagnostics', on_diag, 10)
    node.create_subscription(String, 'sim/collision',
                             lambda msg: run.collisions.append(msg.data), 10)
    return node


def _node_cmd(tree, module, *args):
    return [sys.executable, '-m', f'a_star_mpc_planner.ros.{module}', '--ros-args',
            '--params-file', os.path.join(tree, 'config', 'planner_params_default.yaml'),
            *args]


def run_one(tree: str, variant: str, scenario: str, domain: int, log_dir: str,
            timeout_s: float) -> dict:
    """Run the office world to its goal over one scenario's link; return the figures."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PoseStamped
    from std_msgs.msg import String

    spec, outage = SCENARIOS[scenario]
    link = NamespaceLink('a22', spec)
    cleanup_on_signals(link.close)
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='SUBNET',
               PYTHONPATH=tree + os.pathsep + os.environ.get('PYTHONPATH', ''),
               PYTHONUNBUFFERED='1')
    env.pop('ROS_STATIC_PEERS', None)
    env.pop('FASTRTPS_DEFAULT_PROFILES_FILE', None)
    planner_args = []
    if variant == 'this':
        env['FASTRTPS_DEFAULT_PROFILES_FILE'] = os.path.join(tree, PROFILE)
        planner_args = ['-p', 'odom_topic:=planner/odom']
    procs, logs = {}, {}
    link.open()
    try:
        commands = {
            'sim_node': ('robot', _node_cmd(tree, 'sim_node', '-p', 'world:=office')),
            'mpc_node': ('robot', _node_cmd(tree, 'mpc_node')),
            'a_star_node': ('base', _node_cmd(tree, 'a_star_node', *planner_args)),
        }
        for name, (side, cmd) in commands.items():
            logs[name] = open(os.path.join(log_dir, f'{variant}_{scenario}_{name}.log'), 'w')
            procs[name] = subprocess.Popen(link.exec_in(side, 'nice', '-n', '10', *cmd),
                                           env=env, stdout=logs[name],
                                           stderr=subprocess.STDOUT, cwd=tree)
        return _record(link, procs, logs, outage, timeout_s, domain, env,
                       (rclpy, SingleThreadedExecutor,
                        (Node, DiagnosticArray, PoseStamped, String)))
    finally:
        for proc in procs.values():
            if proc.poll() is None:
                proc.send_signal(2)
        for proc in procs.values():
            try:
                proc.wait(10)
            except subprocess.TimeoutExpired:
                proc.kill()
        for log in logs.values():
            log.close()
        link.close()


def _ready(logs) -> bool:
    texts = {name: open(log.name).read() for name, log in logs.items()}
    return ' ready: ' in texts['a_star_node'] and ' ready: ' in texts['mpc_node']


def _record(link, procs, logs, outage, timeout_s, domain, env, modules) -> dict:
    """Record one run in ``robot`` on a thread moved into it (rclpy starts its DDS there)."""
    import threading
    result = {}

    def body():
        link.enter('robot')
        os.environ.update({k: env[k] for k in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE')})
        if 'FASTRTPS_DEFAULT_PROFILES_FILE' in env:
            os.environ['FASTRTPS_DEFAULT_PROFILES_FILE'] = env['FASTRTPS_DEFAULT_PROFILES_FILE']
        else:
            os.environ.pop('FASTRTPS_DEFAULT_PROFILES_FILE', None)
        rclpy, executor_cls, node_modules = modules
        context = rclpy.Context()
        rclpy.init(context=context)
        run = Run()
        node = _recorder(node_modules, context, run)
        executor = executor_cls(context=context)
        executor.add_node(node)
        try:
            result.update(_drive(link, procs, logs, outage, timeout_s, run, node, executor))
        finally:
            executor.shutdown()
            node.destroy_node()
            rclpy.try_shutdown(context=context)
    thread = threading.Thread(target=body, name='recorder', daemon=True)   # Ctrl-C ends it
    thread.start()
    thread.join()
    return result


def _drive(link, procs, logs, outage, timeout_s, run, node, executor) -> dict:
    deadline = time.monotonic() + 180.0
    while time.monotonic() < deadline and not (
            _ready(logs) and run.states and run.has_odometry
            and node.goal_pub.get_subscription_count() > 0):
        executor.spin_once(timeout_sec=0.05)
        if any(p.poll() is not None for p in procs.values()):
            raise RuntimeError('a node exited during start-up: see the logs')
    if not run.states:
        raise RuntimeError('the stack did not come up in 180 s')
    goal = PoseStampedOf(node)
    node.goal_pub.publish(goal)
    run.goal_sent = time.monotonic()
    window = None
    if outage is not None:
        window = (run.goal_sent + outage[0], run.goal_sent + outage[0] + outage[1])
        link.outage(window[0], outage[1])
    stats0 = {side: dict(s) for side, s in link.stats.items()}
    while time.monotonic() < run.goal_sent + timeout_s and run.reached is None:
        executor.spin_once(timeout_sec=0.02)
    end = run.reached or time.monotonic()
    for _ in range(20):                       # late collision reports
        executor.spin_once(timeout_sec=0.02)
    return summarize(run, window, end, link, stats0)


def PoseStampedOf(node):  # noqa: N802 (reads as the message it returns)
    """Return the office world's goal as a PoseStamped in ``map``."""
    from geometry_msgs.msg import PoseStamped
    msg = PoseStamped()
    msg.header.frame_id = 'map'
    msg.header.stamp = node.get_clock().now().to_msg()
    msg.pose.position.x, msg.pose.position.y = 10.5, 6.0
    msg.pose.orientation.w = 1.0
    return msg


def summarize(run: Run, window, end: float, link, stats0) -> dict:
    """Reduce the recording: time to goal, STOPPED (link up), reasons, resume delay."""
    stopped = 0.0
    driving = [t for t, s in run.states if t >= run.goal_sent and s == 'NAVIGATING']
    first_drive = driving[0] if driving else end         # never drove: STOPPED is 0 then
    states = [(t, s) for t, s in run.states if t >= first_drive] + [(end, '')]
    for (t0, s0), (t1, _) in zip(states, states[1:]):
        if s0 != 'STOPPED':
            continue
        if window is not None:         # only the part while the link was up
            overlap = max(0.0, min(t1, window[1]) - max(t0, window[0]))
            stopped += (t1 - t0) - overlap
        else:
            stopped += t1 - t0
    since = first_drive if driving else run.goal_sent        # never drove: why not
    reasons = Counter(_reason_kind(m) for t, m in run.reasons if since <= t < end
                      and (window is None or not window[0] <= t < window[1]))
    resume = math.nan
    if window is not None:
        at_return = [s for t, s in run.states if t <= window[1]]
        after = [t for t, s in run.states if t > window[1] and s == 'NAVIGATING']
        if at_return and at_return[-1] != 'STOPPED':
            resume = 0.0
        elif after:
            resume = after[0] - window[1]
    seconds = max(1e-9, end - run.goal_sent)
    traffic = {side: (link.stats[side]['bytes'] - stats0[side]['bytes']) / seconds / 1e3
               for side in link.stats}
    fragments = sum(link.stats[side]['fragments'] for side in link.stats)
    return {'time_to_goal': (run.reached - run.goal_sent) if run.reached else math.nan,
            'first_drive': (first_drive - run.goal_sent) if driving else math.nan,
            'stopped': stopped if driving else math.nan,
            'reasons': reasons.most_common(2), 'resume': resume,
            'collisions': len(run.collisions), 'uplink_kBps': traffic['robot'],
            'downlink_kBps': traffic['base'], 'ip_fragments': fragments}


def _reason_kind(message: str) -> str:
    """Shorten a STOPPED reason to its kind ('path stale (2.06 s > 2.00 s)' -> path stale)."""
    return message.split('(')[0].split(':')[0].strip() or 'STOPPED'


def baseline_tree(ref: str, folder: str) -> str:
    """Export ``ref`` of this repository into ``folder``; return it."""
    archive = subprocess.run(['git', '-C', ROOT, 'archive', ref], check=True,
                             capture_output=True).stdout
    subprocess.run(['tar', '-x', '-C', folder], input=archive, check=True)
    return folder


def main():
    """Parse the arguments, run every variant over every scenario, print the table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    ap.add_argument('--variants', nargs='+', default=['main', 'this'],
                    choices=['main', 'this', 'this-no-profile'])
    ap.add_argument('--scenarios', nargs='+', default=list(SCENARIOS), choices=list(SCENARIOS))
    ap.add_argument('--baseline-ref', default=BASELINE_REF)
    ap.add_argument('--timeout', type=float, default=120.0, help='per run, after the goal [s]')
    ap.add_argument('--logs', default=os.path.join(tempfile.gettempdir(), 'two_machines_logs'))
    args = ap.parse_args()
    if os.geteuid() != 0:
        sys.exit('two_machines: needs root (network namespaces, /dev/net/tun)')
    from a_star_mpc_planner.ros.domains import claim_domain
    claimed = claim_domain(DOMAINS)
    if claimed is None:
        sys.exit('two_machines: every ROS domain of the benchmark is in use')
    domain, _lock = claimed
    os.makedirs(args.logs, exist_ok=True)
    print(f'two_machines: office world, ROS_DOMAIN_ID {domain}, load average '
          f'{os.getloadavg()[0]:.2f}; logs in {args.logs}', flush=True)
    rows = []
    with tempfile.TemporaryDirectory(prefix='two_machines_') as folder:
        trees = {'main': baseline_tree(args.baseline_ref, folder), 'this': ROOT,
                 'this-no-profile': ROOT}
        for variant in args.variants:
            for scenario in args.scenarios:
                r = run_one(trees[variant], variant, scenario, domain, args.logs, args.timeout)
                rows.append((variant, scenario, r))
                print(_row(variant, scenario, r, rows), flush=True)
    print()
    print('| code | link (each direction) | time to goal | × none | first path | time STOPPED '
          '(link up) | why | resume after outage | collisions | uplink / downlink kB/s '
          '| IP fragments |')
    print('|---|---|---|---|---|---|---|---|---|---|---|')
    for variant, scenario, r in rows:
        print(_row(variant, scenario, r, rows))
    print(f'load average at the end {os.getloadavg()[0]:.2f}')


def _row(variant, scenario, r, rows) -> str:
    spec, outage = SCENARIOS[scenario]
    link = spec.text() + (f', plus a {outage[1]:g} s outage' if outage else '')
    none = [x['time_to_goal'] for v, s, x in rows if v == variant and s == 'none']
    ratio = r['time_to_goal'] / none[0] if none and none[0] > 0 else math.nan
    why = '; '.join(f'{kind} {n / MPC_RATE_HZ:.1f} s' for kind, n in r['reasons']) or '–'
    resume = '–' if math.isnan(r['resume']) else f'{r["resume"]:.2f} s'

    def seconds(value, missing):
        return missing if math.isnan(value) else f'{value:.1f} s'
    return (f'| {variant} | {link} | {seconds(r["time_to_goal"], "not reached")} | '
            f'{ratio:.2f} | {seconds(r["first_drive"], "never drove")} | '
            f'{seconds(r["stopped"], "–")} | {why} | {resume} | '
            f'{r["collisions"]} | '
            f'{r["uplink_kBps"]:.0f} / {r["downlink_kBps"]:.0f} | {r["ip_fragments"]} |')


if __name__ == '__main__':
    main()
