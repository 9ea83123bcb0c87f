"""ROS 2 launch file for a full ROS 2 Jazzy install: the same graph as
``scripts/run.sh`` (sim, gait_generator, pneumatics with the sim backend,
energy_monitor, recorder), each node with its package's YAML file, on sim time.

    ros2 launch soft_quad_bringup soft_quad_sim.launch.py
    ros2 launch soft_quad_bringup soft_quad_sim.launch.py gait:=crawl record:=false
    ros2 launch soft_quad_bringup soft_quad_sim.launch.py turn_radius_m:=-0.4 stride_radius_m:=0.04 heel_offset_m:=0.08

Machines without ``launch`` (PyPI wheels) use ``scripts/run.sh`` instead, which
also stops after a set sim time and summarises the run. This file is checked
by tests/bringup/test_bringup_launch_file.py for the executables, parameter
files and arguments it names; it is not run there (no launch on that machine).
"""
import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue


def _config(package: str, node: str) -> str:
    return os.path.join(get_package_share_directory(package), 'config', f'{node}.yaml')


def generate_launch_description():
    args = [
        DeclareLaunchArgument('gait', default_value='trot', description='trot | crawl | stand'),
        DeclareLaunchArgument('turn_radius_m', default_value='0.0',
                              description='lambda [m]: > 0 left, < 0 right, 0 straight'),
        DeclareLaunchArgument('stride_radius_m', default_value='0.06', description='rho [m]'),
        DeclareLaunchArgument('heel_offset_m', default_value='0.0',
                              description='d in eq. (24) [m]; 0.08 reproduces the paper turns'),
        DeclareLaunchArgument('real_time_factor', default_value='1.0',
                              description='sim s per wall s; 0 = as fast as possible'),
        DeclareLaunchArgument('gui', default_value='false', description='PyBullet GUI'),
        DeclareLaunchArgument('record', default_value='true', description='record a bag'),
        DeclareLaunchArgument('bag', default_value='', description="bag path ('' = ./rosbag2_<time>)"),
    ]
    lc = LaunchConfiguration
    sim_time = {'use_sim_time': True}
    nodes = [
        Node(package='soft_quad_sim', executable='sim', name='sim', output='screen',
             parameters=[_config('soft_quad_sim', 'sim'),
                         {'real_time_factor': ParameterValue(lc('real_time_factor'), value_type=float),
                          'gui': ParameterValue(lc('gui'), value_type=bool),
                          # apply limb_curves at their stamps and wait for the gait generator (as run.sh)
                          'lockstep': True}]),
        Node(package='soft_quad_gait', executable='gait_generator', name='gait_generator', output='screen',
             parameters=[_config('soft_quad_gait', 'gait_generator'), sim_time,
                         {'gait': lc('gait'),
                          'turn_radius_m': ParameterValue(lc('turn_radius_m'), value_type=float),
                          'stride_radius_m': ParameterValue(lc('stride_radius_m'), value_type=float),
                          'heel_offset_m': ParameterValue(lc('heel_offset_m'), value_type=float)}]),
        Node(package='soft_quad_pneumatics', executable='pneumatics', name='pneumatics', output='screen',
             parameters=[_config('soft_quad_pneumatics', 'pneumatics'), sim_time, {'backend': 'sim'}]),
        Node(package='soft_quad_pneumatics', executable='energy_monitor', name='energy_monitor',
             output='screen', parameters=[_config('soft_quad_pneumatics', 'energy_monitor'), sim_time]),
        Node(package='soft_quad_analysis', executable='recorder', name='recorder', output='screen',
             condition=IfCondition(lc('record')),
             parameters=[_config('soft_quad_analysis', 'recorder'), sim_time, {'output': lc('bag')}]),
    ]
    return LaunchDescription(args + nodes)
