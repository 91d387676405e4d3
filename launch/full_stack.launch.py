"""
Launch the whole stack: a_star_node + mpc_node, plus sim_node unless on a real robot.

    ros2 launch a_star_mpc_planner full_stack.launch.py world:=office mode:=tracking
    ros2 launch a_star_mpc_planner full_stack.launch.py simulate:=false   # on the robot
    ros2 launch a_star_mpc_planner full_stack.launch.py rviz:=true        # plus RViz
    ros2 launch a_star_mpc_planner full_stack.launch.py managed:=true     # lifecycle nodes

Then send a goal to a_star_node, the goal owner: RViz's "2D Goal Pose" on /goal_pose, or
``ros2 topic pub --once -w 1 --keep-alive 3 /goal_pose geometry_msgs/msg/PoseStamped ...``.
It publishes the accepted goal, latched, on ``a_star/goal``, which mpc_node follows.

``managed:=true`` starts mpc_node and a_star_node as lifecycle nodes (the executables
``mpc_lifecycle_node`` and ``a_star_lifecycle_node``, same node names and parameters);
with ``autostart:=true`` (the default) launch configures then activates them, as Nav2's
lifecycle manager does; ``autostart:=false`` leaves them unconfigured for
``ros2 lifecycle set /mpc_node configure`` then ``activate``. Without ROS launch, the
``demo`` console script starts the three plain nodes as a small process supervisor.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.conditions import IfCondition, UnlessCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import LifecycleNode, LifecycleTransition, Node
from lifecycle_msgs.msg import Transition

MANAGED = ('a_star_node', 'mpc_node')     # the nodes with a lifecycle variant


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
        """Start the plain node unless managed:=true, else its lifecycle variant."""
        return [node(executable, extra, UnlessCondition(LaunchConfiguration('managed'))),
                node(executable, extra, IfCondition(LaunchConfiguration('managed')), True)]

    def autostart(context):
        """Configure, then activate, the managed nodes (launch_ros' LifecycleTransition)."""
        if not (_true(context, 'managed') and _true(context, 'autostart')):
            return []
        ns = namespace.perform(context).strip('/')
        names = ['/' + '/'.join(filter(None, (ns, n))) for n in MANAGED]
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
        Node(package='rviz2', executable='rviz2', name='rviz2', namespace=namespace,
             arguments=['-d', os.path.join(share, 'rviz', 'a_star_mpc_planner.rviz')],
             parameters=[sim_time], output='screen',
             condition=IfCondition(LaunchConfiguration('rviz'))),
        node('sim_node', {'world': LaunchConfiguration('world')},
             IfCondition(LaunchConfiguration('simulate'))),
        *both('a_star_node'),
        *both('mpc_node', {'mpc_mode': LaunchConfiguration('mode')}),
        OpaqueFunction(function=autostart),
    ])


def _true(context, name: str) -> bool:
    return LaunchConfiguration(name).perform(context).lower() in ('true', '1', 'yes')
