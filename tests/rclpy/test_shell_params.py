"""The feed_ros node shell against a real rclpy peer (Kilted, Fast DDS).

The `shell_demo` example (feed_ros/examples/shell_demo.rs) runs as a separate process; rclpy's
AsyncParameterClient lists, gets, sets (valid and invalid) and describes its parameters, a
/parameter_events subscriber sees the accepted change, and std_msgs/Float64 flows both ways with
rclpy's default QoS (reliable, keep last 10, volatile): rclpy publishes feed/in, the node answers
gain * data on feed/out.

The binary comes from FEED_SHELL_DEMO, else FEED_BIN_DIR/examples/shell_demo, else it is built
with cargo. Domain 47 is this file's own.
"""
import json
import os
import pathlib
import subprocess
import time

import pytest
import rclpy
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rcl_interfaces.msg import Log, ParameterEvent, ParameterType
from std_msgs.msg import Float64

from peer_support import probe_node, wait_future

ROOT = pathlib.Path(__file__).resolve().parents[2]
DOMAIN = 47
TIMEOUT = 20.0


def demo_binary():
    path = os.environ.get("FEED_SHELL_DEMO")
    if not path and os.environ.get("FEED_BIN_DIR"):
        candidate = pathlib.Path(os.environ["FEED_BIN_DIR"]) / "examples" / "shell_demo"
        path = str(candidate) if candidate.exists() else None
    if path:
        assert os.access(path, os.X_OK), f"{path} is not executable"
        return path
    out = subprocess.run(
        ["cargo", "build", "-q", "-p", "feed_ros", "--example", "shell_demo", "--message-format=json"],
        cwd=ROOT, check=True, stdout=subprocess.PIPE, text=True).stdout
    for line in out.splitlines():
        m = json.loads(line)
        if m.get("reason") == "compiler-artifact" and m.get("target", {}).get("name") == "shell_demo":
            return m["executable"]
    raise RuntimeError("cargo did not report the shell_demo executable")


@pytest.fixture(scope="module")
def demo():
    env = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN))
    proc = subprocess.Popen(
        [demo_binary(), "--ros-args", "-r", "__node:=py_demo", "-p", "gain:=2.0"],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = proc.stdout.readline()
    assert line.startswith("ready /py_demo"), (line, proc.stderr.read() if proc.poll() is not None else "")
    yield proc
    proc.terminate()
    assert proc.wait(timeout=10) == 0


@pytest.fixture(scope="module")
def node(demo):
    yield from probe_node("shell_test_client", DOMAIN)


def wait(node, future, what):
    return wait_future(node, future, what, TIMEOUT)


def spin_until(node, condition, what, timeout=TIMEOUT):
    deadline = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        node.test_executor.spin_once(timeout_sec=0.05)


@pytest.fixture(scope="module")
def client(node):
    c = AsyncParameterClient(node, "py_demo")
    assert c.wait_for_services(timeout_sec=TIMEOUT), "parameter services of /py_demo not found"
    return c


def test_list_and_get(node, client):
    names = wait(node, client.list_parameters(), "list").result.names
    for n in ["gain", "limit", "rate_hz", "mode", "filter.taps", "use_sim_time"]:
        assert n in names
    values = wait(node, client.get_parameters(["gain", "mode", "filter.taps"]), "get").values
    assert values[0].type == ParameterType.PARAMETER_DOUBLE and values[0].double_value == 2.0
    assert values[1].string_value == "echo"
    assert values[2].integer_value == 3


def test_describe_shows_descriptions_and_ranges(node, client):
    d = wait(node, client.describe_parameters(["gain", "rate_hz", "filter.taps", "mode"]), "describe").descriptors
    gain, rate, taps, mode = d
    assert gain.description == "output = gain * input"
    assert gain.type == ParameterType.PARAMETER_DOUBLE and not gain.read_only
    assert (gain.floating_point_range[0].from_value, gain.floating_point_range[0].to_value) == (0.0, 10.0)
    assert rate.read_only and rate.description == "loop rate [Hz]"
    # (0, 10000] is open at 0: no inclusive FloatingPointRange, the exact rule in words
    assert not rate.floating_point_range
    assert rate.additional_constraints == "(0.0, 10000.0]: strictly greater than 0.0 and at most 10000.0"
    assert (taps.integer_range[0].from_value, taps.integer_range[0].to_value) == (1, 64)
    assert mode.additional_constraints == "one of echo, hold"


def test_set_valid_and_invalid(node, client):
    events, logs = [], []
    node.create_subscription(ParameterEvent, "/parameter_events", events.append, 10)
    node.create_subscription(Log, "/rosout", logs.append, 100)
    spin_until(node, lambda: node.count_publishers("/parameter_events") > 0 and node.count_publishers("/rosout") > 0,
               "/parameter_events and /rosout publishers")

    ok = wait(node, client.set_parameters([Parameter("gain", value=3.0)]), "set").results[0]
    assert ok.successful, ok.reason
    assert wait(node, client.get_parameters(["gain"]), "get").values[0].double_value == 3.0

    for param, needle in [
        (Parameter("gain", value="fast"), "wrong type for gain: expected double"),
        (Parameter("gain", value=11.0), "out of range"),
        (Parameter("gain", value=6.0), "gain (6) must not exceed limit (5)"),
        (Parameter("rate_hz", value=50.0), "cannot be changed while the node runs"),
        (Parameter("mode", value="loud"), "one of echo, hold"),
    ]:
        r = wait(node, client.set_parameters([param]), "set").results[0]
        assert not r.successful and needle in r.reason, (param.name, r.reason)
    values = wait(node, client.get_parameters(["gain", "rate_hz"]), "get").values
    assert (values[0].double_value, values[1].double_value) == (3.0, 100.0)

    def saw_gain_change():
        return any(e.node == "/py_demo" and any(p.name == "gain" and p.value.double_value == 3.0
                                                for p in e.changed_parameters) for e in events)
    spin_until(node, saw_gain_change, "a /parameter_events message with gain = 3.0")
    # the accepted change and the refusals are logged on /rosout under the node's logger name
    spin_until(node, lambda: any(l.name == "py_demo" and "parameter gain: 2.0 -> 3.0" in l.msg for l in logs),
               "the /rosout record of the change")
    spin_until(node, lambda: any(l.level == Log.WARN and "refused to set rate_hz" in l.msg for l in logs),
               "the /rosout warning of a refusal")


def test_float64_both_ways_with_default_qos(node, client):
    # gain is 3.0 after test_set_valid_and_invalid; set it here too so the test stands alone
    assert wait(node, client.set_parameters([Parameter("gain", value=3.0)]), "set").results[0].successful
    received = []
    pub = node.create_publisher(Float64, "feed/in", 10)
    node.create_subscription(Float64, "feed/out", lambda m: received.append(m.data), 10)
    spin_until(node, lambda: pub.get_subscription_count() > 0 and node.count_publishers("/feed/out") > 0,
               "the node's feed/in subscription and feed/out publisher")
    deadline = time.monotonic() + TIMEOUT
    while not received:
        # the node's reader may match rclpy's writer a little after rclpy sees the match
        assert time.monotonic() < deadline, "no answer on feed/out"
        pub.publish(Float64(data=1.5))
        node.test_executor.spin_once(timeout_sec=0.1)
    assert received[0] == 4.5


def test_64kb_joint_state_both_ways(node, client):
    """A sample of 64 KB crosses rclpy -> ros2-client (Fast DDS fragments it) and back (RustDDS
    fragments it): the demo echoes feed/joints_in to feed/joints_out unchanged."""
    from sensor_msgs.msg import JointState
    count = 64 * 1024 // 24  # three float64 arrays of this length: 64 KB
    sent = JointState(name=["feed_joint"], position=[i * 1e-6 for i in range(count)],
                      velocity=[-i * 1e-6 for i in range(count)], effort=[float(i) for i in range(count)])
    sent.header.frame_id = "large"
    received = []
    pub = node.create_publisher(JointState, "feed/joints_in", 10)
    node.create_subscription(JointState, "feed/joints_out", received.append, 10)
    spin_until(node, lambda: pub.get_subscription_count() > 0 and node.count_publishers("/feed/joints_out") > 0,
               "the node's feed/joints_in subscription and feed/joints_out publisher")
    # Matching is seen per side: the demo's feed/joints_out writer may not have matched our reader
    # yet when its echo goes out (a volatile sample before the match is nobody's). Re-send until
    # the echo is back; every copy is the same sample.
    for _ in range(10):
        pub.publish(sent)
        try:
            spin_until(node, lambda: received, "the 64 KB JointState back on feed/joints_out", timeout=2.0)
            break
        except AssertionError:
            continue
    assert received, "the 64 KB JointState never came back on feed/joints_out (10 tries, 2 s each)"
    back = received[0]
    assert back.header.frame_id == "large" and list(back.name) == ["feed_joint"]
    assert list(back.position) == list(sent.position)
    assert list(back.velocity) == list(sent.velocity) and list(back.effort) == list(sent.effort)
