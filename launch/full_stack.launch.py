"""
Launch the whole stack: a_star_node + mpc_node, plus sim_node unless on a real robot.

    ros2 launch a_star_mpc_planner full_stack.launch.py world:=office mode:=tracking
    ros2 launch a_star_mpc_planner full_stack.launch.py simulate:=false   # on the robot
    ros2 launch a_star_mpc_planner full_stack.launch.py rviz:=true        # plus RViz
    ros2 launch a_star_mpc_planner full_stack.launch.py managed:=true     # lifecycle nodes
    # the planner on a base station, the controller on the robot (a lossy Wi-Fi link):
    ros2 launch a_star_mpc_planner full_stack.launch.py two_machines:=true controller:=false \
        simulate:=false                                                   # on the base
    ros2 launch a_star_mpc_planner full_stack.launch.py two_machines:=true planner:=false

Then send a goal to a_star_node, the goal owner: RViz's "2D Goal Pose" on /goal_pose, or
``ros2 topic pub --once -w 1 --keep-alive 3 /goal_pose geometry_msgs/msg/PoseStamped ...``.
It publishes the accepted goal, latched, on ``a_star/goal``, which mpc_node follows.

``managed:=true`` starts mpc_node and a_star_node as lifecycle nodes (the executables
``mpc_lifecycle_node`` and ``a_star_lifecycle_node``, same node names and parameters);
with ``autostart:=true`` (the default) launch configures then activates them, as Nav2's
lifecycle manager does; ``autostart:=false`` leaves them unconfigured for
``ros2 lifecycle set /mpc_node configure`` then ``activate``. Without ROS launch, the
``demo`` console script starts the three plain nodes as a small process supervisor.

``two_machines:=true`` sets ``FASTRTPS_DEFAULT_PROFILES_FILE`` to the package's
``config/fastdds_two_machines.xml`` for every node it starts (short writer heartbeat,
1400-byte UDP messages) and points a_star_node at mpc_node's 5 Hz ``planner/odom``;
``planner:=false`` / ``controller:=false`` leave out a_star_node / mpc_node
(docs/A_STAR_MPC_PLANNER.md, "Planner on another machine").
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction, SetEnvironmentVariable
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration, PythonExpression
from launch_ros.actions import LifecycleNode, LifecycleTransition, Node
from lifecycle_msgs.msg import Transition

MANAGED = ('a_star_node', 'mpc_node')     # the nodes with a lifecycle variant
ROLE = {'a_star_node': 'planner', 'mpc_node': 'controller'}     # the argument starting each


def generate_launch_description():
    """Describe the three nodes sharing one params file, one namespace and one clock."""
    share = get_package_share_directory('a_star_mpc_planner')
    default_params = os.path.join(share, 'config', 'planner_params_default.yaml')
    params = LaunchConfiguration('params_file')
    namespace = LaunchConfiguration('namespace')
    sim_time = {'use_sim_time': LaunchConfiguration('use_sim_time')}

    def node(executable, extra=None, condition=None, managed=False):
        extra = [extra] if extra else []
        if managed:                       # mpc_node -> mpc_lifecycle_node, same node name
            return LifecycleNode(
                package='a_star_mpc_planner', name=executable, namespace=namespace,
                executable=executable.replace('_node', '_lifecycle_node'),
                parameters=[params, sim_time] + extra,
                output='screen', emulate_tty=True, condition=condition)
        return Node(package='a_star_mpc_planner', executable=executable, name=executable,
                    namespace=namespace, parameters=[params, sim_time] + extra,
                    output='screen', emulate_tty=True, condition=condition)

    def both(executable, extra=None):
        """Start the plain node unless managed:=true, else its lifecycle variant (if its role)."""
        role = LaunchConfiguration(ROLE[executable])
        return [node(executable, extra, _all_true(role, ('not', 'managed'))),
                node(executable, extra, _all_true(role, 'managed'), True)]

    def autostart(context):
        """Configure, then activate, the managed nodes (launch_ros' LifecycleTransition)."""
        if not (_true(context, 'managed') and _true(context, 'autostart')):
            return []
        ns = namespace.perform(context).strip('/')
        names = ['/' + '/'.join(filter(None, (ns, n))) for n in MANAGED
                 if _true(context, ROLE[n])]
        return [LifecycleTransition(lifecycle_node_names=names, transition_ids=[
            Transition.TRANSITION_CONFIGURE, Transition.TRANSITION_ACTIVATE])]

    return LaunchDescription([
        DeclareLaunchArgument('params_file', default_value=default_params,
                              description='ROS parameters file (one section per node)'),
        DeclareLaunchArgument('namespace', default_value='',
                              description='robot namespace; every topic name is relative'),
        DeclareLaunchArgument('simulate', default_value='true',
                              description='start sim_node (false on a real robot)'),
        DeclareLaunchArgument('managed', default_value='false',
                              description='start mpc_node and a_star_node as lifecycle nodes'),
        DeclareLaunchArgument('autostart', default_value='true',
                              description='with managed:=true, configure and activate them'),
        DeclareLaunchArgument('world', default_value='office',
                              description='sim_node world: built-in name or *.world.yaml'),
        DeclareLaunchArgument('mode', default_value='contouring',
                              description='mpc_mode: contouring or tracking'),
        DeclareLaunchArgument('use_sim_time', default_value='false',
                              description='every node follows /clock (from a bag or a '
                                          'simulator that publishes it; sim_node does not)'),
        DeclareLaunchArgument('rviz', default_value='false',
                              description='start RViz with rviz/a_star_mpc_planner.rviz'),
        DeclareLaunchArgument('two_machines', default_value='false',
                              description='planner and controller on two machines: the Fast '
                                          'DDS profile config/fastdds_two_machines.xml, and '
                                          'a_star_node on planner/odom'),
        DeclareLaunchArgument('planner', default_value='true',
                              description='start a_star_node (false on the robot when the '
                                          'planner runs on a base station)'),
        DeclareLaunchArgument('controller', default_value='true',
                              description='start mpc_node (false on the base station)'),
        SetEnvironmentVariable('FASTRTPS_DEFAULT_PROFILES_FILE',
                               os.path.join(share, 'config', 'fastdds_two_machines.xml'),
                               condition=IfCondition(LaunchConfiguration('two_machines'))),
        Node(package='rviz2', executable='rviz2', name='rviz2', namespace=namespace,
             arguments=['-d', os.path.join(share, 'rviz', 'a_star_mpc_planner.rviz')],
             parameters=[sim_time], output='screen',
             condition=IfCondition(LaunchConfiguration('rviz'))),
        node('sim_node', {'world': LaunchConfiguration('world')},
             IfCondition(LaunchConfiguration('simulate'))),
        *both('a_star_node', {'odom_topic': PythonExpression([
            "'planner/odom' if ", *_is_true(LaunchConfiguration('two_machines')),
            " else 'odom'"])}),
        *both('mpc_node', {'mpc_mode': LaunchConfiguration('mode')}),
        OpaqueFunction(function=autostart),
    ])


TRUE = ('true', '1', 'yes')     # how a launch argument says true


def _true(context, name: str) -> bool:
    return LaunchConfiguration(name).perform(context).lower() in TRUE


def _is_true(value) -> list:
    """Return the PythonExpression pieces testing the substitution ``value`` for true."""
    return ["'", value, f"'.lower() in {TRUE!r}"]


def _all_true(*terms) -> IfCondition:
    """Return a condition: every launch argument of ``terms`` true (``("not", name)``: false)."""
    expression = []
    for term in terms:
        negate, value = (True, LaunchConfiguration(term[1])) if isinstance(term, tuple) else \
            (False, term if not isinstance(term, str) else LaunchConfiguration(term))
        expression += [' and ' if expression else '', 'not ' if negate else '',
                       *_is_true(value)]
    return IfCondition(PythonExpression(expression))
