"""
Launch mpc_node alone with a parameters file.

    ros2 launch a_star_mpc_planner mpc_node.launch.py
    ros2 launch a_star_mpc_planner mpc_node.launch.py namespace:=robot1 \
        params_file:=/path/to/my_params.yaml
    ros2 launch a_star_mpc_planner mpc_node.launch.py rviz:=true      # plus RViz
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description():
    """Describe mpc_node with its params file, namespace, use_sim_time and rviz arguments."""
    share = get_package_share_directory('a_star_mpc_planner')
    default_params = os.path.join(share, 'config', 'planner_params_default.yaml')
    namespace = LaunchConfiguration('namespace')
    sim_time = {'use_sim_time': LaunchConfiguration('use_sim_time')}
    return LaunchDescription([
        DeclareLaunchArgument('params_file', default_value=default_params,
                              description='ROS parameters file (section /**/mpc_node)'),
        DeclareLaunchArgument('namespace', default_value='',
                              description='robot namespace; every topic name is relative'),
        DeclareLaunchArgument('use_sim_time', default_value='false',
                              description='stamp outputs with /clock'),
        DeclareLaunchArgument('rviz', default_value='false',
                              description='start RViz with rviz/a_star_mpc_planner.rviz'),
        Node(
            package='a_star_mpc_planner',
            executable='mpc_node',
            name='mpc_node',
            namespace=namespace,
            parameters=[LaunchConfiguration('params_file'), sim_time],
            output='screen',
            emulate_tty=True,
        ),
        Node(package='rviz2', executable='rviz2', name='rviz2', namespace=namespace,
             arguments=['-d', os.path.join(share, 'rviz', 'a_star_mpc_planner.rviz')],
             parameters=[sim_time], output='screen',
             condition=IfCondition(LaunchConfiguration('rviz'))),
    ])
