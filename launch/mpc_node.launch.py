"""
Launch mpc_node alone with a parameters file.

    ros2 launch a_star_mpc_planner mpc_node.launch.py
    ros2 launch a_star_mpc_planner mpc_node.launch.py namespace:=robot1 \
        params_file:=/path/to/my_params.yaml
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description():
    """Describe mpc_node with its params file, namespace and use_sim_time arguments."""
    default_params = os.path.join(get_package_share_directory('a_star_mpc_planner'),
                                  'config', 'planner_params_default.yaml')
    return LaunchDescription([
        DeclareLaunchArgument('params_file', default_value=default_params,
                              description='ROS parameters file (section /**/mpc_node)'),
        DeclareLaunchArgument('namespace', default_value='',
                              description='robot namespace; every topic name is relative'),
        DeclareLaunchArgument('use_sim_time', default_value='false',
                              description='stamp outputs with /clock'),
        Node(
            package='a_star_mpc_planner',
            executable='mpc_node',
            name='mpc_node',
            namespace=LaunchConfiguration('namespace'),
            parameters=[LaunchConfiguration('params_file'),
                        {'use_sim_time': LaunchConfiguration('use_sim_time')}],
            output='screen',
            emulate_tty=True,
        ),
    ])
