"""The drilling cycle as a robot cell calls it: rclpy's ActionClient (Kilted, Fast DDS) against the
real feed_controller serving `feed/drill_cycle`, with feed_plant_sim in lockstep (exact stamps:
the cycle's figures are the same every run, and the same as feed_sim's offline run of that goal).

1. A blind hole: accepted; feedback phases in order at drill.feedback_rate_hz of simulated time;
   the result's fields; the same figures as `feed_sim --cycle` of the same goal; the phase on
   feed/controller_state; setpoints sent while it runs are refused and counted.
2. Rejections with their reasons (on /rosout): invalid goals, a second goal while one runs, a goal
   under MRAC; a switch to MRAC while a cycle runs is refused (set_parameters answers why).
3. Cancel mid-feed: a controlled retract to retract_position, status CANCELED; a cancel of a
   goal that has ended is answered GOAL_TERMINATED.
4. Faults abort with their reason: the plant's thrust raised beyond drill.max_thrust_v, the plant
   stopped (SIGSTOP) for the measurement timeout.
5. The graph: `ros2 action list -t` / `ros2 action info` through rclpy's graph API.

Domain 70 is this file's own. Binaries as in test_user_tracking.py.
"""
import json
import math
import os
import signal
import subprocess
import time

import pytest
import rclpy
import yaml
from action_msgs.msg import GoalStatus
from action_msgs.srv import CancelGoal
from rclpy.action import ActionClient, get_action_names_and_types
from rclpy.action.graph import get_action_server_names_and_types_by_node
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rcl_interfaces.msg import Log
from std_msgs.msg import Float64

from feed_msgs.action import DrillCycle
from feed_msgs.msg import ControllerState
from peer_support import stop
from test_user_tracking import PAPER, ROOT, binary

DOMAIN = 70
TIMEOUT = 30.0
PHASES = ["approach", "feed", "peck_retract", "peck_return", "dwell", "retract"]
# The blind hole: 10 mm deep at 2 mm/s from a surface at 20 mm, 0.2 s dwell.
BLIND = dict(surface_position=0.02, depth=0.01, feed_rate=0.002, dwell_time=0.2, retract_position=0.0)
# A short one for the tests that only need a cycle to run.
SHORT = dict(surface_position=0.005, depth=0.002, feed_rate=0.004, dwell_time=0.05, retract_position=0.0)
# The drilling configuration: paper.yaml, precision.yaml (the ESO holds depth against the thrust)
# and drill.yaml; the plant's workpiece (surface at 20 mm by default) 50 mm thick: blind holes.
PARAMS_FILES = [PAPER] + [ROOT / "launch_scripts" / "params" / f for f in ("precision.yaml", "drill.yaml")]
WORKPIECE = ("workpiece.thickness_m", "0.05")
# The axis holds still wherever static friction stopped it within drill.yaml's hold band of a
# still setpoint (the observer's disturbance estimate is held there): "at 0" means within it,
# plus the encoder's 1 µm.
HOLD_BAND_M = yaml.safe_load(PARAMS_FILES[-1].read_text())["/**/feed_controller"]["ros__parameters"]["observer"]["hold_deadband_m"]
AT_HOME_M = HOLD_BAND_M + 1.5e-6


def start(name, tmp, *params):
    args = [binary(name), "--ros-args"]
    for f in PARAMS_FILES:
        args += ["--params-file", str(f)]
    for p in params:
        args += ["-p", p]
    log_path = tmp / f"{name}.log"
    proc = subprocess.Popen(args, env=dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN)), stdout=open(log_path, "w"),
                            stderr=subprocess.STDOUT)
    proc.log_path = log_path
    return proc


def log_tail(proc, n=30):
    return "\n".join(proc.log_path.read_text(errors="replace").splitlines()[-n:])


class Cell:
    """The robot cell's rclpy node: the action client, /rosout, controller state, parameters."""

    def __init__(self, context):
        self.node = rclpy.create_node("drill_cell", context=context)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self.client = ActionClient(self.node, DrillCycle, "feed/drill_cycle")
        self.logs, self.states = [], []
        self.node.create_subscription(Log, "/rosout", self.logs.append,
                                      QoSProfile(depth=1000, durability=DurabilityPolicy.TRANSIENT_LOCAL))
        # Sampled: best-effort, keep last 1. The lockstep loop runs several thousand cycles a
        # second; a reliable reader that cannot keep up would fill the controller's send window.
        self.node.create_subscription(ControllerState, "feed/controller_state", self.on_state,
                                      QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))
        self.setpoints = self.node.create_publisher(Float64, "feed/setpoint", 10)
        self.controller_params = AsyncParameterClient(self.node, "feed_controller")
        self.plant_params = AsyncParameterClient(self.node, "feed_plant_sim")
        self.last_state = None

    def on_state(self, s):
        self.last_state = s
        if s.drill_phase:
            self.states.append(s)

    def spin_until(self, condition, what, timeout=TIMEOUT):
        deadline = time.monotonic() + timeout
        while not condition():
            assert time.monotonic() < deadline, f"timed out after {timeout} s waiting for {what}"
            self.executor.spin_once(timeout_sec=0.02)

    def wait(self, future, what, timeout=TIMEOUT):
        self.executor.spin_until_future_complete(future, timeout_sec=timeout)
        assert future.done(), f"{what}: no answer within {timeout} s"
        return future.result()

    def send(self, **goal):
        """Sends a goal; returns (goal handle, feedback list)."""
        feedback = []
        handle = self.wait(self.client.send_goal_async(DrillCycle.Goal(**goal),
                                                       feedback_callback=lambda m: feedback.append(m.feedback)),
                           "send_goal")
        return handle, feedback

    def run(self, **goal):
        """Sends an accepted goal and waits for its result; returns (result response, feedback)."""
        handle, feedback = self.send(**goal)
        assert handle.accepted, f"goal {goal} rejected: {self.rejection_reasons()[-1:]}"
        return self.wait(handle.get_result_async(), "get_result", timeout=120), feedback

    def rejection_reasons(self):
        return [l.msg for l in self.logs if l.name == "feed_controller" and "rejected:" in l.msg]

    def rejected_with(self, goal, *words):
        n = len(self.rejection_reasons())
        handle, _ = self.send(**goal)
        assert not handle.accepted, f"goal {goal} accepted"
        self.spin_until(lambda: len(self.rejection_reasons()) > n, "the rejection's reason on /rosout")
        reason = self.rejection_reasons()[-1]
        for w in words:
            assert w in reason, reason
        return reason

    def set(self, client, name, value):
        r = self.wait(client.set_parameters([Parameter(name, value=value)]), f"set {name}")
        assert r.results[0].successful, r.results[0].reason


@pytest.fixture(scope="module")
def cell(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("drill_action")
    controller = start("feed_controller", tmp)
    plant = start("feed_plant_sim", tmp, "mode:=lockstep", ":=".join(WORKPIECE))
    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=DOMAIN)
    c = Cell(context)
    c.procs = (controller, plant)
    c.tmp = tmp
    try:
        assert c.client.wait_for_server(timeout_sec=TIMEOUT), "feed/drill_cycle not found"
        c.spin_until(lambda: c.last_state is not None, "feed/controller_state")
        for client in (c.controller_params, c.plant_params):
            assert client.wait_for_services(timeout_sec=TIMEOUT)
    except AssertionError as e:
        pytest.fail(f"{e}\n{log_tail(controller)}\n{log_tail(plant)}")
    yield c
    c.node.destroy_node()
    rclpy.shutdown(context=context)
    stop(plant, controller)


@pytest.fixture(autouse=True)
def at_home(cell):
    """Each test starts with no cycle running, the axis at 0 (a setpoint, between cycles) and a
    fresh plate: the plant keeps the holes it has drilled (a second cycle at the same place cuts
    nothing), and a workpiece of another thickness is a new one."""
    cell.spin_until(lambda: cell.last_state.drill_phase == "", "no cycle running", timeout=120)
    cell.plates = getattr(cell, "plates", 0) + 1
    cell.set(cell.plant_params, WORKPIECE[0], float(WORKPIECE[1]) + cell.plates * 1e-6)
    cell.setpoints.publish(Float64(data=0.0))
    cell.spin_until(lambda: abs(cell.last_state.position) < AT_HOME_M and abs(cell.last_state.reference) < 1e-12,
                    "the axis back at 0")


def phases_of(messages, field="phase"):
    """The phases in the order they came, each once."""
    out = []
    for m in messages:
        if not out or out[-1] != getattr(m, field):
            out.append(getattr(m, field))
    return out


def feed_sim_cycle(tmp, goal, after_s=0.0):
    """feed_sim's offline run of `goal` with the same plant, the goal arriving after the sample of
    `after_s` as it did in the node: its summary's `cycle` object."""
    summary = tmp / "cycle.json"
    args = [binary("feed_sim"), "--set", "feed_plant_sim." + "=".join(WORKPIECE), "--cycle-after", repr(after_s)]
    for f in PARAMS_FILES:
        args += ["--params-file", str(f)]
    goal_yaml = "{" + ", ".join(f"{k}: {v}" for k, v in goal.items()) + "}"
    subprocess.run(args + ["--cycle", goal_yaml, "--summary", str(summary)], check=True, timeout=120,
                   capture_output=True)
    return json.loads(summary.read_text())["cycle"]


def test_the_action_is_in_the_graph_with_its_type(cell):
    cell.spin_until(lambda: ("/feed/drill_cycle", ["feed_msgs/action/DrillCycle"]) in get_action_names_and_types(cell.node),
                    "ros2 action list -t")
    # By node: the node's ros_discovery_info may come after its endpoints, and an earlier one may
    # not list the action's yet (rcl_action raises for an unknown node, returns [] for one whose
    # entities it has not heard of): wait for the graph to settle, as `ros2 action info` would.
    expected = [("/feed/drill_cycle", ["feed_msgs/action/DrillCycle"])]
    seen = []

    def by_node():
        try:
            seen[:] = get_action_server_names_and_types_by_node(cell.node, "feed_controller", "/")
        except rclpy._rclpy_pybind11.RCLError:
            return False
        return seen == expected

    cell.spin_until(by_node, "the action server listed for /feed_controller")
    assert seen == expected, seen


def test_blind_hole(cell):
    refused_before = cell.last_state.rejected_references
    handle, feedback = cell.send(**BLIND)
    assert handle.accepted
    result_future = handle.get_result_async()
    # a setpoint while the cycle runs is refused and counted
    cell.spin_until(lambda: feedback and feedback[-1].phase == "feed", "the feed phase")
    cell.setpoints.publish(Float64(data=0.0))
    response = cell.wait(result_future, "get_result", timeout=120)
    assert response.status == GoalStatus.STATUS_SUCCEEDED, response
    r = response.result
    assert r.success and r.message == "", r
    assert abs(r.depth_error) <= 5e-5 and abs(r.depth_reached - BLIND["depth"]) <= 5e-5, r
    assert 0 <= r.max_overshoot <= 5e-5, r
    assert r.cycle_time > BLIND["depth"] / BLIND["feed_rate"], r
    assert phases_of(feedback) == ["approach", "feed", "dwell", "retract"], phases_of(feedback)
    # 20 Hz of simulated time (lockstep stamps): one feedback per 50 ms of the cycle, +- the ends
    assert abs(len(feedback) - r.cycle_time * 20) <= 2, (len(feedback), r.cycle_time)
    assert all(f.depth_remaining >= -5e-5 for f in feedback)
    cell.spin_until(lambda: cell.last_state.rejected_references > refused_before, "the refused setpoint counted")
    seen = phases_of(cell.states, "drill_phase")  # sampled: a short phase may be missed, never reordered
    assert seen and all(p in ["approach", "feed", "dwell", "retract"] for p in seen), seen
    assert [p for p in ["approach", "feed", "dwell", "retract"] if p in seen] == seen, seen
    assert "feed" in seen, seen
    cell.spin_until(lambda: cell.last_state.drill_phase == "", "drill_phase empty after the cycle")
    # the DDS lockstep run and feed_sim's offline run of the same goal, arriving after the same
    # sample (the controller's log says which; until then both held the axis at rest at 0),
    # agree exactly
    accepted = [l for l in cell.procs[0].log_path.read_text().splitlines() if "accepted after the sample of t = " in l]
    after_s = float(accepted[-1].split("accepted after the sample of t = ")[1].split(" s:")[0])
    sim = feed_sim_cycle(cell.tmp, BLIND, after_s)
    for field in ("success", "depth_reached", "depth_error", "max_overshoot", "feed_rate_ripple", "cycle_time"):
        assert getattr(r, field) == sim[field], f"{field}: DDS {getattr(r, field)!r}, feed_sim {sim[field]!r}"


@pytest.mark.parametrize("change, words", [
    (dict(depth=0.0), ("depth", "> 0")),
    (dict(feed_rate=-0.002), ("feed_rate", "> 0")),
    (dict(feed_rate=math.nan), ("feed_rate", "finite")),
    (dict(surface_position=0.2), ("outside the stroke",)),
    (dict(rapid_velocity=50.0), ("rapid_velocity", "limits.max_velocity_m_s")),
])
def test_invalid_goals_are_rejected_with_a_reason(cell, change, words):
    cell.rejected_with(dict(SHORT, **change), *words)


def test_a_second_goal_is_rejected_while_one_runs(cell):
    handle, _ = cell.send(**SHORT)
    assert handle.accepted
    cell.rejected_with(SHORT, "one goal at a time")
    response = cell.wait(handle.get_result_async(), "get_result", timeout=120)
    assert response.status == GoalStatus.STATUS_SUCCEEDED, response


def test_the_controller_stays_pole_placement_while_a_cycle_runs(cell):
    handle, _ = cell.send(**SHORT)
    assert handle.accepted
    r = cell.wait(cell.controller_params.set_parameters([Parameter("controller", value="mrac")]), "set controller")
    assert not r.results[0].successful, "a switch to mrac was accepted while a cycle runs"
    assert "while a drill cycle runs" in r.results[0].reason, r.results[0].reason
    response = cell.wait(handle.get_result_async(), "get_result", timeout=120)
    assert response.status == GoalStatus.STATUS_SUCCEEDED, response
    assert cell.last_state.controller == "pole_placement"
    # between cycles the switch is allowed, and a goal under MRAC is refused with the reason
    cell.set(cell.controller_params, "controller", "mrac")
    try:
        cell.rejected_with(SHORT, "runs under pole placement", "reference model")
    finally:
        cell.set(cell.controller_params, "controller", "pole_placement")


def test_cancel_mid_feed_retracts(cell):
    handle, feedback = cell.send(**BLIND)
    assert handle.accepted
    result_future = handle.get_result_async()
    cell.spin_until(lambda: feedback and feedback[-1].phase == "feed" and feedback[-1].depth_remaining < 0.008,
                    "2 mm into the feed")
    cancel = cell.wait(handle.cancel_goal_async(), "cancel")
    assert cancel.return_code == CancelGoal.Response.ERROR_NONE and len(cancel.goals_canceling) == 1, cancel
    response = cell.wait(result_future, "get_result", timeout=120)
    assert response.status == GoalStatus.STATUS_CANCELED, response
    assert not response.result.success and "cancel" in response.result.message, response.result
    assert phases_of(feedback)[-1] == "retract", phases_of(feedback)
    cell.spin_until(lambda: abs(cell.last_state.position - BLIND["retract_position"]) < 5e-5,
                    "the axis back at retract_position")
    # a cancel of a goal that has ended: GOAL_TERMINATED, as rcl_action answers
    late = cell.wait(handle.cancel_goal_async(), "late cancel")
    assert late.return_code == CancelGoal.Response.ERROR_GOAL_TERMINATED, late


def test_thrust_beyond_the_limit_aborts(cell):
    # the plate's 1.5 V of thrust against a limit set below it: a jammed bit, as the node sees it
    cell.set(cell.controller_params, "drill.max_thrust_v", 1.0)
    try:
        response, feedback = cell.run(**BLIND)
    finally:
        cell.set(cell.controller_params, "drill.max_thrust_v", 5.0)
    assert response.status == GoalStatus.STATUS_ABORTED, response
    assert "thrust estimate" in response.result.message and "drill.max_thrust_v" in response.result.message, response.result
    assert phases_of(feedback)[-1] == "retract", phases_of(feedback)


def test_a_stopped_plant_aborts_for_the_measurement_timeout(cell):
    plant = cell.procs[1]
    handle, feedback = cell.send(**BLIND)
    assert handle.accepted
    result_future = handle.get_result_async()
    cell.spin_until(lambda: feedback and feedback[-1].phase == "feed", "the feed phase")
    plant.send_signal(signal.SIGSTOP)
    try:
        response = cell.wait(result_future, "get_result")
    finally:
        plant.send_signal(signal.SIGCONT)
    assert response.status == GoalStatus.STATUS_ABORTED, response
    assert "measurement timeout" in response.result.message, response.result
