"""
Launch the whole stack: a_star_node + mpc_node, plus sim_node unless on a real robot.

    ros2 launch a_star_mpc_planner full_stack.launch.py world:=office mode:=tracking
    ros2 launch a_star_mpc_planner full_stack.launch.py simulate:=false   # on the robot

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
    """Describe the three nodes sharing one params file and one namespace."""
    default_params = os.path.join(get_package_share_directory('a_star_mpc_planner'),
                                  'config', 'planner_params_default.yaml')
    params = LaunchConfiguration('params_file')
    namespace = LaunchConfiguration('namespace')

    def node(executable, extra=None, condition=None):
        return Node(package='a_star_mpc_planner', executable=executable, name=executable,
                    namespace=namespace, parameters=[params] + ([extra] if extra else []),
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
        node('sim_node', {'world': LaunchConfiguration('world')},
             IfCondition(LaunchConfiguration('simulate'))),
        node('a_star_node'),
        node('mpc_node', {'mpc_mode': LaunchConfiguration('mode')}),
    ])
