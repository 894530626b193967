"""The robot cell of launch_scripts/robot_cell.launch.py: two feed axes on one domain, /robot1 and
/robot2, each the whole of feed_axis.launch.py with its own `feed/drill_cycle` action.

As for feed_axis.launch.py (test_launch_file.py), `ros2 launch` is not installable here: the file
is read, not imported. Its CELL tuple and the arguments it passes to the included axis launch give
each axis's launch arguments; the nodes are started with the command lines launch_ros would give
them (test_launch_file.start_launched). Then rclpy's ActionClient sends each robot a different
cycle at once, and each must run its own and hear nothing of the other: each axis's result and
feedback belong to its goal, each controller accepted exactly one goal, and each controller's
state only ever shows its own axis's positions.

The test runs the cell with plant_mode:=lockstep (exact stamps; the cycles do not depend on how
loaded the machine is); each axis's figures are checked against its own goal. Domain 71 is this
file's own.
"""
import ast
import os
import time

import pytest
import rclpy
from action_msgs.msg import GoalStatus
from rclpy.action import ActionClient

from feed_msgs.action import DrillCycle
from feed_msgs.msg import ControllerState
from test_launch_file import (LAUNCH_DIR, calls, kwarg, launch_arguments, launched, module_assignment,
                              start_launched, stop_launched)

CELL_FILE = LAUNCH_DIR / 'robot_cell.launch.py'
DOMAIN = '71'
TIMEOUT = 30.0
# Different holes, so each axis's figures say whose goal it ran.
GOALS = {
    '/robot1': dict(surface_position=0.003, depth=0.002, feed_rate=0.004, dwell_time=0.05, retract_position=0.0),
    '/robot2': dict(surface_position=0.008, depth=0.003, feed_rate=0.006, dwell_time=0.05, retract_position=-0.002),
}


def cell_tree():
    return ast.parse(CELL_FILE.read_text(), filename=str(CELL_FILE))


def axis_arguments(namespace, **cell_args):
    """The arguments robot_cell.launch.py gives the included feed_axis.launch.py for the cell's
    own arguments `cell_args` (their defaults where not given)."""
    t = cell_tree()
    include = calls(t, 'IncludeLaunchDescription')
    assert len(include) == 1, 'one include, in a loop over CELL'
    given = kwarg(include[0], 'launch_arguments').func.value  # the dict literal before .items()
    defaults = {ast.literal_eval(c.args[0]): ast.literal_eval(kwarg(c, 'default_value'))
                for c in calls(t, 'DeclareLaunchArgument') if isinstance(kwarg(c, 'default_value'), ast.Constant)}
    defaults.update(cell_args)
    args = {}
    for k, v in zip(given.keys, given.values):
        key = ast.literal_eval(k)
        if isinstance(v, ast.Name) and v.id == 'namespace':
            args[key] = namespace
        elif isinstance(v, ast.Constant):
            args[key] = v.value
        else:  # LaunchConfiguration of the cell's own argument of that name
            args[key] = defaults[key] if key in defaults else str(LAUNCH_DIR / 'params' / 'drill.yaml')
    return args


def test_the_cell_is_two_namespaced_axes_in_realtime():
    assert ast.literal_eval(module_assignment(cell_tree(), 'CELL')) == tuple(GOALS)
    for ns in GOALS:
        args = axis_arguments(ns)
        assert args['namespace'] == ns and args['use_sim_time'] == 'false' and args['record'] == 'false', args
        assert args['plant_mode'] == 'realtime', args
        launch_arguments(**args)  # every one is an argument of feed_axis.launch.py
        lockstep = axis_arguments(ns, plant_mode='lockstep')
        nodes = {name: values for _, name, values in launched(launch_arguments(**lockstep))}
        assert nodes['feed_plant_sim'] == {'mode': 'lockstep'} and nodes['feed_controller'] == {'use_sim_time': False}, nodes


def test_two_cycles_at_once_neither_hears_the_other(tmp_path):
    env = dict(os.environ, ROS_DOMAIN_ID=DOMAIN)
    procs = {}
    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=int(DOMAIN))
    node = rclpy.create_node('robot_cell', context=context)
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(node)

    def spin_until(condition, what, timeout=TIMEOUT):
        deadline = time.monotonic() + timeout
        while not condition():
            for name, (p, log) in procs.items():
                assert p.poll() is None, f'{name} exited while waiting for {what}:\n{log.read_text()[-3000:]}'
            assert time.monotonic() < deadline, f'timed out after {timeout} s waiting for {what}'
            executor.spin_once(timeout_sec=0.02)

    try:
        for ns in GOALS:
            # lockstep: exact stamps, so the cycles are the same every run (this machine is loaded)
            args = launch_arguments(**axis_arguments(ns, plant_mode='lockstep'))
            start_launched(args, tmp_path, env, procs, params_file=args['params_file'])
        clients = {ns: ActionClient(node, DrillCycle, f'{ns}/feed/drill_cycle') for ns in GOALS}
        positions = {ns: [] for ns in GOALS}
        for ns in GOALS:
            node.create_subscription(ControllerState, f'{ns}/feed/controller_state',
                                     lambda m, ns=ns: positions[ns].append(m.position), 100)
        for ns, c in clients.items():
            spin_until(lambda: c.server_is_ready(), f'{ns}/feed/drill_cycle')
        spin_until(lambda: all(positions.values()), 'both controllers\' state')

        feedback = {ns: [] for ns in GOALS}
        sent = {ns: c.send_goal_async(DrillCycle.Goal(**GOALS[ns]),
                                      feedback_callback=lambda m, ns=ns: feedback[ns].append(m.feedback))
                for ns, c in clients.items()}
        spin_until(lambda: all(f.done() for f in sent.values()), 'both goals answered')
        handles = {ns: f.result() for ns, f in sent.items()}
        assert all(h.accepted for h in handles.values()), handles
        results = {ns: h.get_result_async() for ns, h in handles.items()}
        spin_until(lambda: all(f.done() for f in results.values()), 'both results', timeout=60)

        for ns, goal in GOALS.items():
            other = next(o for o in GOALS if o != ns)
            r = results[ns].result()
            assert r.status == GoalStatus.STATUS_SUCCEEDED, (ns, r)
            assert abs(r.result.depth_reached - goal['depth']) < 2e-4, (ns, r.result)
            bottom = goal['surface_position'] + goal['depth']
            assert feedback[ns], f'{ns}: no feedback'
            assert all(abs(f.depth_remaining - (bottom - f.position)) < 1e-9 for f in feedback[ns]), \
                f'{ns}: feedback of another goal'
            # this axis never went where only the other's goal leads (both start at 0)
            lo = min(0.0, goal['retract_position']) - 5e-4
            hi = max(0.0, bottom) + 5e-4
            assert all(lo <= y <= hi for y in positions[ns]), f'{ns} moved outside its own cycle'
            log = procs[f'{ns}/feed_controller'][1].read_text()
            assert log.count('drill cycle') and log.count(' accepted after the sample of t = ') == 1, f'{ns}: not one accepted goal:\n{log[-2000:]}'
            assert f"surface {GOALS[other]['surface_position']} m" not in log, f'{ns} heard {other}\'s goal'
    finally:
        node.destroy_node()
        rclpy.shutdown(context=context)
        codes = stop_launched(procs)
    assert all(c == 0 for c in codes.values()), codes
