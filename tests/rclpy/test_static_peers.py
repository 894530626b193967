"""Discovery where multicast is blocked: ROS_STATIC_PEERS (issue #14, point 8).

Two network namespaces joined by a veth pair, multicast switched off on both ends of the link
(and no multicast route): host A (10.231.0.1) runs feed_plant_sim and feed_controller, host B
(10.231.0.2) runs rclpy (Kilted, Fast DDS) and feedctl.
1. Without ROS_STATIC_PEERS rclpy does not find the nodes (bounded wait): multicast really is off.
2. With ROS_STATIC_PEERS naming the other host on both sides, rclpy lists both nodes, receives
   feed/controller_state and gets a parameter (request B -> A, reply A -> B); feedctl given the
   same variable reads one too.

Needs root (ip netns); skipped otherwise. Domain 65; its own namespaces, removed at the end.
"""
import os
import pathlib
import subprocess
import sys
import textwrap

import pytest

from peer_support import stop
from test_user_tracking import PAPER, binary

DOMAIN = 65
A, B = "10.231.0.1", "10.231.0.2"
TAG = f"feedsp{os.getpid()}"
NS_A, NS_B = f"{TAG}a", f"{TAG}b"

PROBE = textwrap.dedent("""
    import sys, time
    import rclpy
    from rclpy.parameter_client import AsyncParameterClient
    from feed_msgs.msg import ControllerState
    deadline = time.monotonic() + float(sys.argv[1])
    rclpy.init()
    node = rclpy.create_node("static_peer_probe")
    ex = rclpy.executors.SingleThreadedExecutor(); ex.add_node(node)
    states = []
    node.create_subscription(ControllerState, "/feed/controller_state", states.append, 10)
    def names():
        return {n for n, _ in node.get_node_names_and_namespaces()}
    while time.monotonic() < deadline and not {"feed_controller", "feed_plant_sim"} <= names():
        ex.spin_once(timeout_sec=0.05)
    print("nodes", sorted(names()), flush=True)
    if {"feed_controller", "feed_plant_sim"} <= names():
        while time.monotonic() < deadline and not states:
            ex.spin_once(timeout_sec=0.05)
        print("states", len(states), flush=True)
        c = AsyncParameterClient(node, "feed_controller")
        c.wait_for_services(timeout_sec=max(deadline - time.monotonic(), 0.1))
        f = c.get_parameters(["rate_hz"])
        ex.spin_until_future_complete(f, timeout_sec=max(deadline - time.monotonic(), 0.1))
        print("rate_hz", f.result().values[0].double_value if f.done() else None, flush=True)
""")


def sh(*cmd):
    subprocess.run(cmd, check=True, capture_output=True, text=True)


@pytest.fixture(scope="module")
def link():
    if os.geteuid() != 0:
        pytest.skip("needs root for ip netns")
    sh("ip", "netns", "add", NS_A)
    sh("ip", "netns", "add", NS_B)
    try:
        sh("ip", "link", "add", f"{TAG}0", "type", "veth", "peer", "name", f"{TAG}1")
        for ns, dev, addr in ((NS_A, f"{TAG}0", A), (NS_B, f"{TAG}1", B)):
            sh("ip", "link", "set", dev, "netns", ns)
            sh("ip", "netns", "exec", ns, "ip", "addr", "add", f"{addr}/24", "dev", dev)
            sh("ip", "netns", "exec", ns, "ip", "link", "set", dev, "multicast", "off")
            sh("ip", "netns", "exec", ns, "ip", "link", "set", dev, "up")
            sh("ip", "netns", "exec", ns, "ip", "link", "set", "lo", "up")
        yield
    finally:
        subprocess.run(["ip", "netns", "del", NS_A])
        subprocess.run(["ip", "netns", "del", NS_B])


def env(peer=None):
    e = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN))
    e.pop("ROS_STATIC_PEERS", None)
    e.pop("ROS_AUTOMATIC_DISCOVERY_RANGE", None)
    if peer:
        e["ROS_STATIC_PEERS"] = peer
    return e


def in_ns(ns, args):
    return ["ip", "netns", "exec", ns] + args


def start_nodes(tmp, peer):
    procs = []
    for name, extra in (("feed_plant_sim", ["-p", "mode:=realtime"]), ("feed_controller", [])):
        log = open(tmp / f"{name}.log", "w")
        procs.append(subprocess.Popen(in_ns(NS_A, [binary(name), "--ros-args", "--params-file", str(PAPER), *extra]),
                                      env=env(peer), stdout=log, stderr=subprocess.STDOUT))
    return procs


def probe(peer, seconds):
    out = subprocess.run(in_ns(NS_B, [sys.executable, "-c", PROBE, str(seconds)]), env=env(peer),
                         capture_output=True, text=True, timeout=seconds + 30)
    return out.stdout + out.stderr


def test_without_static_peers_nothing_is_found(link, tmp_path):
    procs = start_nodes(tmp_path, None)
    try:
        out = probe(None, 4.0)
    finally:
        stop(*procs)
    assert "nodes" in out and "feed_controller" not in out, out


def test_static_peers_join_rclpy_feedctl_and_the_nodes(link, tmp_path):
    procs = start_nodes(tmp_path, B)  # the nodes on A name B
    try:
        out = probe(A, 30.0)  # rclpy on B names A
        assert "'feed_controller'" in out and "'feed_plant_sim'" in out, out + "".join(
            pathlib.Path(tmp_path / f"{n}.log").read_text(errors="replace")[-1500:] for n in ("feed_controller", "feed_plant_sim"))
        states = [l for l in out.splitlines() if l.startswith("states")]
        assert states and int(states[0].split()[1]) > 0, out
        assert "rate_hz 1000.0" in out, out
        ctl = subprocess.run(in_ns(NS_B, [binary("feedctl"), "--timeout", "20", "param", "get", "/feed_controller", "rate_hz"]),
                             env=env(A), capture_output=True, text=True, timeout=60)
        assert ctl.returncode == 0 and "1000" in ctl.stdout, (ctl.returncode, ctl.stdout, ctl.stderr)
    finally:
        stop(*procs)
