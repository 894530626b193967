"""The nodes in the ROS graph as rclpy (Kilted, Fast DDS) sees it (issue #14, points 3 and 5).

1. One type per topic: with feed_controller, feed_plant_sim (realtime, then lockstep) and
   feed_recorder running, `get_topic_names_and_types()` lists exactly one type for every topic
   (ros2-client's spinner used to subscribe /clock as builtin_interfaces/msg/Time beside the
   real rosgraph_msgs/msg/Clock, so `ros2 topic echo /clock` refused "more than one type").
2. Leaving the graph: after SIGINT or SIGTERM every node is gone from rclpy's graph (its node name
   and its endpoints) within 1 s of the process exit, every time (RustDDS used to lose its
   participant and endpoint disposals about half the time, and the node lingered ~40 s).

Domain 61 is this file's own. Binaries as in test_user_tracking.py.
"""
import os
import signal
import subprocess
import time

import pytest
import rclpy

from peer_support import probe_node, stop
from test_user_tracking import PAPER, binary

DOMAIN = 61
TIMEOUT = 30.0
NODES = ("feed_controller", "feed_plant_sim", "feed_recorder")


def start(name, tmp, *params, tag=""):
    args = [binary(name), "--ros-args", "--params-file", str(PAPER)]
    for p in params:
        args += ["-p", p]
    log_path = tmp / f"{name}{tag}.log"
    log = open(log_path, "w")
    proc = subprocess.Popen(args, env=dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN)), stdout=log, stderr=subprocess.STDOUT)
    proc.log_path = log_path
    return proc


def node_params(name, tmp, tag=""):
    if name == "feed_recorder":
        return (f"output:={tmp / ('bag' + tag)}",)
    if name == "feed_plant_sim":
        return ("mode:=realtime",)
    return ()


@pytest.fixture(scope="module")
def graph():
    yield from probe_node("graph_probe", DOMAIN)


def spin_until(node, condition, timeout, what):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if condition():
            return
        node.test_executor.spin_once(timeout_sec=0.02)
    pytest.fail(f"{what}: not within {timeout} s")


def node_names(node):
    return {ns.rstrip("/") + "/" + n for n, ns in node.get_node_names_and_namespaces()}


# /clock readers once all three nodes are discovered: each node's shell and ros2-client's spinner
# (the spinner's reader is not listed under the node: rclpy names it _NODE_NAME_UNKNOWN_), and
# the recorder's own. rclpy counts readers of any type, so a wrong-typed one is counted too.
CLOCK_READERS = 2 * 3 + 1


def assert_one_type_per_topic(node, procs, mode):
    # Wait until rclpy has discovered every /clock reader, so a wrong-typed one cannot still be
    # on its way when the types are read.
    def missing():
        seen = node_names(node)
        return ([f"node /{n}" for n in NODES if f"/{n}" not in seen]
                + ([f"/clock readers {len(node.get_subscriptions_info_by_topic('/clock'))} < {CLOCK_READERS}"]
                   if len(node.get_subscriptions_info_by_topic("/clock")) < CLOCK_READERS else [])
                + (["/feed/controller_state writer"] if node.count_publishers("/feed/controller_state") < 1 else [])
                + ([f"/feed/command readers {node.count_subscribers('/feed/command')} < 2"]
                   if node.count_subscribers("/feed/command") < 2 else []))
    try:
        spin_until(node, lambda: not missing(), TIMEOUT, f"all three nodes and their /clock readers in the graph ({mode})")
    except BaseException:
        print("still missing:", missing(), "graph:", sorted(node_names(node)))
        for p in procs:
            print(p.log_path.read_text(errors="replace")[-2000:])
        raise
    topics = dict(node.get_topic_names_and_types())
    several = {t: types for t, types in topics.items() if len(types) != 1}
    assert not several, f"{mode}: topics with more than one type: {several}"
    assert topics["/clock"] == ["rosgraph_msgs/msg/Clock"], topics["/clock"]
    for t in ("/feed/joint_states", "/feed/command", "/feed/controller_state", "/rosout", "/parameter_events"):
        assert t in topics, f"{mode}: {t} missing from {sorted(topics)}"
    types = {info.topic_type for info in node.get_subscriptions_info_by_topic("/clock")}
    assert types == {"rosgraph_msgs/msg/Clock"}, types


@pytest.mark.parametrize("mode", ["realtime", "lockstep"])
def test_every_topic_has_exactly_one_type(graph, tmp_path, mode):
    controller = start("feed_controller", tmp_path)
    plant = start("feed_plant_sim", tmp_path, f"mode:={mode}")
    recorder = start("feed_recorder", tmp_path, f"output:={tmp_path / 'bag'}")
    procs = (controller, plant, recorder)
    try:
        assert_one_type_per_topic(graph, procs, mode)
        if mode == "lockstep":
            # The plant's own /clock writer is in the graph too, with the same single type.
            spin_until(graph, lambda: graph.count_publishers("/clock") >= 1, TIMEOUT, "the lockstep plant's /clock writer")
            assert dict(graph.get_topic_names_and_types())["/clock"] == ["rosgraph_msgs/msg/Clock"]
    finally:
        stop(recorder, plant, controller)


# An endpoint each node creates after installing its SIGINT/SIGTERM handlers: until it is in the
# graph a signal would still kill the process the default way.
AFTER_HANDLERS = {"feed_controller": ("pub", "/feed/controller_state"),
                  "feed_plant_sim": ("pub", "/feed/joint_states"),
                  "feed_recorder": ("sub", "/feed/joint_states")}


def has_endpoint(node, name):
    kind, topic = AFTER_HANDLERS[name]
    get = node.get_publisher_names_and_types_by_node if kind == "pub" else node.get_subscriber_names_and_types_by_node
    try:
        return any(t == topic for t, _ in get(name, "/"))
    except rclpy.node.NodeNameNonExistentError:
        return False


def endpoints_of(node, fq_name):
    ns, name = fq_name.rsplit("/", 1)
    ns = ns or "/"
    try:
        return (len(node.get_publisher_names_and_types_by_node(name, ns))
                + len(node.get_subscriber_names_and_types_by_node(name, ns)))
    except rclpy.node.NodeNameNonExistentError:
        return 0


def rustdds_endpoints(node):
    """Every topic endpoint in rclpy's graph that a RustDDS participant (vendor 01.12) owns, as DDS
    discovery reports it (`ros2 topic info -v`), whether or not a node claims it."""
    out = []
    for topic, _ in node.get_topic_names_and_types():
        for info in node.get_publishers_info_by_topic(topic) + node.get_subscriptions_info_by_topic(topic):
            if bytes(info.endpoint_gid[:2]) == b"\x01\x12":
                out.append((topic, bytes(info.endpoint_gid).hex()))
    return out


ROUNDS = 3


@pytest.mark.parametrize("name", NODES)
def test_a_stopped_node_leaves_the_graph_within_1_s(graph, tmp_path, name):
    fq = f"/{name}"
    gone_after = []
    for round_ in range(ROUNDS):
        sig = signal.SIGINT if round_ % 2 == 0 else signal.SIGTERM
        tag = f"_{round_}"
        proc = start(name, tmp_path, *node_params(name, tmp_path, tag), tag=tag)
        try:
            spin_until(graph, lambda: fq in node_names(graph) and has_endpoint(graph, name), TIMEOUT,
                       f"{fq} in the graph (round {round_})")
            proc.send_signal(sig)
            code = proc.wait(timeout=10)
        except BaseException:
            stop(proc)
            print(proc.log_path.read_text(errors="replace")[-2000:])
            raise
        exited = time.monotonic()
        assert code == 0, proc.log_path.read_text(errors="replace")[-2000:]
        # The topic endpoints too: RustDDS's disposals carried no PID_KEY_HASH, which Fast DDS needs
        # to tell which endpoint a disposal is about, so `ros2 topic info` kept them for the 50 s
        # lease although the node was gone (third_party/README.md).
        spin_until(graph, lambda: (fq not in node_names(graph) and endpoints_of(graph, fq) == 0
                                   and not rustdds_endpoints(graph)), 5.0,
                   f"{fq} gone from the graph after {sig.name} (round {round_})")
        gone_after.append(time.monotonic() - exited)
    print(f"{name}: gone from rclpy's graph {', '.join(f'{g * 1e3:.0f}' for g in gone_after)} ms after exit")
    assert max(gone_after) <= 1.0, gone_after


SIMULTANEOUS_DOMAIN = 66
SIMULTANEOUS_ROUNDS = 6


def test_simultaneous_start_is_fully_discovered(tmp_path):
    """A fresh rclpy participant and the three nodes started at the same moment (a launch file
    with an rclpy checker in it): every round, rclpy lists the three nodes and all seven /clock
    readers within 10 s. RustDDS pushed its SEDP samples before answering the new participant's
    SPDP; Fast DDS dropped them, acknowledged their repair and never reported those endpoints
    (third_party/README.md)."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(SIMULTANEOUS_DOMAIN))
    for round_ in range(SIMULTANEOUS_ROUNDS):
        context = rclpy.context.Context()
        rclpy.init(context=context, domain_id=SIMULTANEOUS_DOMAIN)
        node = rclpy.create_node(f"simultaneous_probe_{round_}", context=context)
        executor = rclpy.executors.SingleThreadedExecutor(context=context)
        executor.add_node(node)
        node.test_executor = executor
        tag = f"_sim{round_}"
        procs = []
        for name in NODES:
            args = [binary(name), "--ros-args", "--params-file", str(PAPER)]
            for p in node_params(name, tmp_path, tag):
                args += ["-p", p]
            log_path = tmp_path / f"{name}{tag}.log"
            proc = subprocess.Popen(args, env=env, stdout=open(log_path, "w"), stderr=subprocess.STDOUT)
            proc.log_path = log_path
            procs.append(proc)
        try:
            spin_until(node, lambda: (all(f"/{n}" in node_names(node) for n in NODES)
                                      and len(node.get_subscriptions_info_by_topic("/clock")) >= CLOCK_READERS),
                       10.0, f"round {round_}: the three nodes and their {CLOCK_READERS} /clock readers")
        except BaseException:
            print("round", round_, "graph:", sorted(node_names(node)), "endpoints:", rustdds_endpoints(node))
            raise
        finally:
            stop(*procs)
            node.destroy_node()
            rclpy.shutdown(context=context)
