"""The shipped RViz config shows what the package publishes; the launch files can start it."""

import ast
import glob
import os

from a_star_mpc_planner.common.param_fields import load_node_params
from a_star_mpc_planner.ros.qos import LATCHED_QOS
import pytest
from rclpy.qos import DurabilityPolicy
from ros_test_utils import DEFAULT_PARAMS, PACKAGE_DIR
import yaml

pytestmark = pytest.mark.ros      # rclpy / DDS: deselect with -m 'not ros'

RVIZ_FILE = os.path.join(PACKAGE_DIR, 'rviz', 'a_star_mpc_planner.rviz')
# Which display shows which published topic: (RViz display class, node, topic parameter).
EXPECTED_DISPLAYS = {
    ('rviz_default_plugins/Map', 'sim_node', 'map_topic'),
    ('rviz_default_plugins/Map', 'a_star_node', 'costmap_topic'),
    ('rviz_default_plugins/Path', 'a_star_node', 'path_topic'),
    ('rviz_default_plugins/Path', 'mpc_node', 'predicted_path_topic'),
    ('rviz_default_plugins/MarkerArray', 'mpc_node', 'markers_topic'),
    ('rviz_default_plugins/Odometry', 'sim_node', 'odom_topic'),
}
LATCHED_TOPICS = {('sim_node', 'map_topic'), ('a_star_node', 'costmap_topic')}


def _rviz():
    with open(RVIZ_FILE) as f:
        return yaml.safe_load(f)['Visualization Manager']


def _displays(displays):
    for display in displays:          # groups nest their displays
        yield display
        yield from _displays(display.get('Displays', []))


def _default(node, key):
    return load_node_params(DEFAULT_PARAMS, node)[key]


def test_each_display_shows_a_topic_the_package_publishes_in_the_map_frame():
    manager = _rviz()
    assert manager['Global Options']['Fixed Frame'] == _default('sim_node', 'map_frame')
    shown = {(d['Class'], d['Topic']['Value']): d for d in _displays(manager['Displays'])
             if 'Topic' in d}
    expected = {(cls, _default(node, key)) for cls, node, key in EXPECTED_DISPLAYS}
    assert set(shown) == expected
    for _, node, key in EXPECTED_DISPLAYS:
        topic = _default(node, key)
        assert not topic.startswith('/'), f'{topic}: relative, so a namespace works'
    for cls, node, key in EXPECTED_DISPLAYS:
        qos = shown[(cls, _default(node, key))]['Topic']
        if (node, key) in LATCHED_TOPICS:     # latched map: RViz must ask for the last one
            assert LATCHED_QOS.durability == DurabilityPolicy.TRANSIENT_LOCAL
            assert qos['Durability Policy'] == 'Transient Local'
            assert qos['Reliability Policy'] == 'Reliable'
        else:
            assert qos['Durability Policy'] == 'Volatile'
    costmap = shown[('rviz_default_plugins/Map', _default('a_star_node', 'costmap_topic'))]
    assert costmap['Color Scheme'] == 'costmap'
    odom = shown[('rviz_default_plugins/Odometry', _default('sim_node', 'odom_topic'))]
    assert odom['Topic']['Reliability Policy'] == 'Best Effort'   # matches any odom publisher


def test_goal_tool_publishes_where_the_planner_listens():
    tools = {t['Class']: t for t in _rviz()['Tools']}
    goal = tools['rviz_default_plugins/SetGoal']['Topic']['Value']
    assert goal == _default('a_star_node', 'goal_topic')        # the goal owner
    assert _default('mpc_node', 'goal_topic') == _default('a_star_node', 'accepted_goal_topic')


def _launch_tree(name):
    with open(os.path.join(PACKAGE_DIR, 'launch', name)) as f:
        return ast.parse(f.read())


def _declared_arguments(tree):
    return {call.args[0].value for call in ast.walk(tree)
            if isinstance(call, ast.Call) and getattr(call.func, 'id', '') ==
            'DeclareLaunchArgument' and isinstance(call.args[0], ast.Constant)}


def test_launch_files_declare_rviz_and_start_it_with_the_installed_config():
    assert any(os.path.samefile(f, RVIZ_FILE) for f in glob.glob(
        os.path.join(PACKAGE_DIR, 'rviz', '*.rviz')))
    with open(os.path.join(PACKAGE_DIR, 'setup.py')) as f:
        assert "share('rviz', '*.rviz')" in f.read()
    for name in ('full_stack.launch.py', 'mpc_node.launch.py'):
        tree = _launch_tree(name)
        assert {'rviz', 'use_sim_time', 'namespace'} <= _declared_arguments(tree), name
        strings = {n.value for n in ast.walk(tree) if isinstance(n, ast.Constant)}
        assert {'rviz2', 'a_star_mpc_planner.rviz', '-d'} <= strings, name


def test_full_stack_passes_use_sim_time_to_every_node():
    tree = _launch_tree('full_stack.launch.py')
    nodes = [call for call in ast.walk(tree)
             if isinstance(call, ast.Call)
             and getattr(call.func, 'id', '') in ('Node', 'LifecycleNode')]
    assert len(nodes) == 3            # the package's three via node() (plain, managed), rviz2
    for call in nodes:
        parameters = next(k.value for k in call.keywords if k.arg == 'parameters')
        assert 'sim_time' in {n.id for n in ast.walk(parameters) if isinstance(n, ast.Name)}
