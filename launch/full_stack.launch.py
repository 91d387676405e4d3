"""
Launch the whole stack: a_star_node + mpc_node, plus sim_node unless on a real robot.

    ros2 launch a_star_mpc_planner full_stack.launch.py world:=office mode:=tracking
    ros2 launch a_star_mpc_planner full_stack.launch.py simulate:=false   # on the robot
    ros2 launch a_star_mpc_planner full_stack.launch.py rviz:=true        # plus RViz

Then send a goal, e.g. RViz's "2D Goal Pose" on /goal_pose. Without ROS launch, the
``demo`` console script starts the same three nodes as a small process supervisor.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description():
    """Describe the three nodes sharing one params file, one namespace and one clock."""
    share = get_package_share_directory('a_star_mpc_planner')
    default_params = os.path.join(share, 'config', 'planner_params_default.yaml')
    params = LaunchConfiguration('params_file')
    namespace = LaunchConfiguration('namespace')
    sim_time = {'use_sim_time': LaunchConfiguration('use_sim_time')}

    def node(executable, extra=None, condition=None):
        return Node(package='a_star_mpc_planner', executable=executable, name=executable,
                    namespace=namespace,
                    parameters=[params, sim_time] + ([extra] if extra else []),
                    output='screen', emulate_tty=True, condition=condition)

    return LaunchDescription([
        DeclareLaunchArgument('params_file', default_value=default_params,
                              description='ROS parameters file (one section per node)'),
        DeclareLaunchArgument('namespace', default_value='',
                              description='robot namespace; every topic name is relative'),
        DeclareLaunchArgument('simulate', default_value='true',
                              description='start sim_node (false on a real robot)'),
        DeclareLaunchArgument('world', default_value='open_room',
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
        node('a_star_node'),
        node('mpc_node', {'mpc_mode': LaunchConfiguration('mode')}),
    ])
