# The feed axis as a ROS 2 launch file: feed_plant_sim, feed_controller and feed_recorder.
#
#   ros2 launch launch_scripts/feed_axis.launch.py                       # the paper's design
#   ros2 launch launch_scripts/feed_axis.launch.py params_file:=$PWD/launch_scripts/params/mrac_rd3.yaml
#   ros2 launch launch_scripts/feed_axis.launch.py namespace:=/robot1 bag_dir:=/tmp/run1
#
# The executables are cargo's, not colcon's: there is no ament package to look them up in, so
# every node is started from a directory given by the argument `bin_dir`. Its default is the
# environment variable FEED_BIN_DIR if set, else <repo>/target/release, where <repo> is found from
# this file's own path (launch_scripts/..). Build them first: `cargo build --release`.
#
# Honesty note: `ros2 launch` (launch / launch_ros) is not installable on the project's machines
# (it is not on PyPI), so this file has NOT been run with ros2 launch here. It uses only the
# documented launch / launch_ros API; tests/launch/test_launch_file.py checks what can be checked
# without it: that it compiles, that every executable and file it names exists after the build,
# what its arguments do (its substitutions evaluated as launch defines them: use_sim_time:=true
# puts the plant in lockstep and the others on /clock, record:=false leaves the recorder out), that
# the nodes run with the command lines launch_ros would give them, and that every params file
# validates against the nodes' own parameter tables (feed_sim).
# launch_scripts/demo.sh starts the same three nodes with the same arguments from bash.
#
# Params files: the nodes' defaults are the paper's design (params/paper.yaml). A file keyed by a
# plain node name (`feed_controller:`) applies in the root namespace only, as in rclcpp; the
# variants in params/ use `/**/feed_controller:` keys so they apply in any namespace.

import os

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution, PythonExpression
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue

LAUNCH_DIR = os.path.dirname(os.path.abspath(__file__))
REPO_DIR = os.path.dirname(LAUNCH_DIR)
DEFAULT_BIN_DIR = os.environ.get('FEED_BIN_DIR') or os.path.join(REPO_DIR, 'target', 'release')
DEFAULT_PARAMS_FILE = os.path.join(LAUNCH_DIR, 'params', 'paper.yaml')

# (executable = default node name) in start order: the plant first so the controller's first
# measurement is there soon, the recorder last. The test reads this tuple from the AST.
NODES = ('feed_plant_sim', 'feed_controller', 'feed_recorder')


def generate_launch_description():
    params_file = LaunchConfiguration('params_file')
    namespace = LaunchConfiguration('namespace')
    use_sim_time = LaunchConfiguration('use_sim_time')
    bin_dir = LaunchConfiguration('bin_dir')
    bag_dir = LaunchConfiguration('bag_dir')
    record = LaunchConfiguration('record')
    plant_mode_arg = LaunchConfiguration('plant_mode')
    sim_time = ParameterValue(use_sim_time, value_type=bool)

    arguments = [
        DeclareLaunchArgument(
            'params_file', default_value=DEFAULT_PARAMS_FILE,
            description='ROS 2 params file for all three nodes (sections feed_controller, feed_plant_sim, '
                        'feed_recorder, /**); default: the paper\'s design'),
        DeclareLaunchArgument(
            'namespace', default_value='',
            description='namespace of all three nodes and their topics (e.g. /robot1); empty = root'),
        DeclareLaunchArgument(
            'use_sim_time', default_value='false', choices=['true', 'false'],
            description='true: the plant runs in lockstep mode and publishes /clock, controller and '
                        'recorder use it; false: the plant runs in realtime on its own clock'),
        DeclareLaunchArgument(
            'bin_dir', default_value=DEFAULT_BIN_DIR,
            description='directory of the cargo-built executables (default: $FEED_BIN_DIR, else '
                        '<repo>/target/release)'),
        DeclareLaunchArgument(
            'bag_dir', default_value='',
            description='bag directory feed_recorder creates (must not exist, or be empty); empty = '
                        'bags/feed_YYYYMMDD_HHMMSS under the current directory'),
        DeclareLaunchArgument(
            'record', default_value='true', choices=['true', 'false'],
            description='start feed_recorder'),
        DeclareLaunchArgument(
            'plant_mode', default_value='', choices=['', 'realtime', 'lockstep'],
            description='the plant\'s mode; empty = as use_sim_time says (lockstep with sim time). '
                        'lockstep with use_sim_time:=false: exact stamps, the nodes on their own '
                        'clocks (so several lockstep axes can share a domain, see robot_cell.launch.py)'),
    ]

    plant_mode = PythonExpression(
        ["'", plant_mode_arg, "' or ('lockstep' if '", use_sim_time, "'.lower() == 'true' else 'realtime')"])

    plant = Node(
        executable=PathJoinSubstitution([bin_dir, 'feed_plant_sim']),
        name='feed_plant_sim',
        namespace=namespace,
        output='screen',
        # The plant is the clock source in lockstep mode, so it never uses sim time itself.
        parameters=[params_file, {'mode': plant_mode}],
    )
    controller = Node(
        executable=PathJoinSubstitution([bin_dir, 'feed_controller']),
        name='feed_controller',
        namespace=namespace,
        output='screen',
        parameters=[params_file, {'use_sim_time': sim_time}],
    )
    recorder = Node(
        executable=PathJoinSubstitution([bin_dir, 'feed_recorder']),
        name='feed_recorder',
        namespace=namespace,
        output='screen',
        condition=IfCondition(record),
        # topics left at its default (empty): every feed topic of the namespace, /clock,
        # /parameter_events (the controller switch is in the bag) and /rosout.
        parameters=[params_file, {'use_sim_time': sim_time, 'output': bag_dir}],
    )
    return LaunchDescription(arguments + [plant, controller, recorder])
