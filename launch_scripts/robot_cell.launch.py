# The robot cell: two feed axes on one ROS domain, one per robot, each in its own namespace with
# its own plant, controller and `feed/drill_cycle` action (/robot1/feed/drill_cycle,
# /robot2/feed/drill_cycle), each the whole of feed_axis.launch.py.
#
#   ros2 launch launch_scripts/robot_cell.launch.py
#   ros2 launch launch_scripts/robot_cell.launch.py record:=true
#
# No node uses sim time: each lockstep plant would publish the one global /clock, which would then
# drive both controllers' clocks. The plants run in realtime, or with plant_mode:=lockstep in
# lockstep with exact stamps while the nodes keep their own clocks. Recording is off by default
# (one bag per axis under bags/ when on).
#
# Honesty note (as in feed_axis.launch.py): `ros2 launch` is not installable here, so this file has
# NOT been run with ros2 launch; tests/launch/test_robot_cell.py reads it, starts the nodes with the
# command lines launch_ros would give them and runs two drill cycles at once.

import os

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, IncludeLaunchDescription
from launch.launch_description_sources import PythonLaunchDescriptionSource
from launch.substitutions import LaunchConfiguration

LAUNCH_DIR = os.path.dirname(os.path.abspath(__file__))
AXIS_LAUNCH = os.path.join(LAUNCH_DIR, 'feed_axis.launch.py')
DEFAULT_PARAMS_FILE = os.path.join(LAUNCH_DIR, 'params', 'drill.yaml')

# The robots' namespaces, one feed axis each. The test reads this tuple from the AST.
CELL = ('/robot1', '/robot2')


def generate_launch_description():
    params_file = LaunchConfiguration('params_file')
    record = LaunchConfiguration('record')
    plant_mode = LaunchConfiguration('plant_mode')
    arguments = [
        DeclareLaunchArgument(
            'params_file', default_value=DEFAULT_PARAMS_FILE,
            description='params file for every node of both axes (its `/**/node:` sections apply in '
                        'any namespace); default: params/drill.yaml'),
        DeclareLaunchArgument(
            'record', default_value='false', choices=['true', 'false'],
            description='start a feed_recorder per axis'),
        DeclareLaunchArgument(
            'plant_mode', default_value='realtime', choices=['realtime', 'lockstep'],
            description='the plants\' mode (lockstep: exact stamps, as fast as the loop runs)'),
    ]
    axes = [
        IncludeLaunchDescription(
            PythonLaunchDescriptionSource(AXIS_LAUNCH),
            launch_arguments={
                'namespace': namespace,
                'params_file': params_file,
                'use_sim_time': 'false',
                'record': record,
                'plant_mode': plant_mode,
            }.items(),
        )
        for namespace in CELL
    ]
    return LaunchDescription(arguments + axes)
