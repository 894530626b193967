"""Service replies larger than one datagram reach rclpy (what `ros2 param dump`, `ros2 param list
--param-type` and a refusal of a long string need).

RustDDS sends a sample larger than the path MTU's budget as DATA_FRAG; each service reply
carries the request's related sample identity as inline QoS, and the DATA_FRAG serializer wrote
one stray byte before it, so Fast DDS dropped every fragment (third_party/README.md, rustdds
row 2). The nodes talk over an interface of MTU 1500 here (the veth or Ethernet of a real
network), so that replies above ~1.4 KB are fragmented: on loopback alone (MTU 64 KiB) they are not.
Both nodes run; for each, rclpy's AsyncParameterClient lists every parameter, gets and describes
all of them in one request each (several KB), asks all their types, and sets a 4 KB string,
whose refusal (with the reason) must come back.

Domain 62. Binaries as in test_user_tracking.py (FEED_BIN_DIR, else target/release).
"""
import os
import subprocess

import pytest
import rclpy
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rcl_interfaces.msg import ParameterType

from peer_support import probe_node, wait_future
from test_user_tracking import PAPER, binary

DOMAIN = 62
TIMEOUT = 30.0
NODES = ["feed_controller", "feed_plant_sim"]
# the string parameter of each node that a 4 KB value must be refused for
STRING_PARAM = {"feed_controller": "controller", "feed_plant_sim": "mode"}


@pytest.fixture(scope="module")
def nodes(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("large_replies")
    env = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN))
    procs = []
    for name in NODES:
        args = [binary(name), "--ros-args", "--params-file", str(PAPER)]
        if name == "feed_plant_sim":
            args += ["-p", "mode:=realtime"]
        procs.append(subprocess.Popen(args, env=env, stdout=open(tmp / f"{name}.log", "w"), stderr=subprocess.STDOUT))
    yield procs
    for p in procs:
        p.terminate()
    for p in procs:
        p.wait(timeout=20)


@pytest.fixture(scope="module")
def peer(nodes):
    yield from probe_node("large_reply_client", DOMAIN)


def answer(node, future, what):
    return wait_future(node, future, what, TIMEOUT)


@pytest.mark.parametrize("target", NODES)
def test_every_parameter_in_one_request(peer, target):
    client = AsyncParameterClient(peer, target)
    assert client.wait_for_services(timeout_sec=TIMEOUT), f"parameter services of /{target} not found"
    names = answer(peer, client.list_parameters(), f"list {target}").result.names
    assert len(names) > 25, names  # more than fit one datagram's reply

    values = answer(peer, client.get_parameters(names), f"get all of {target}").values
    assert len(values) == len(names)
    assert all(v.type != ParameterType.PARAMETER_NOT_SET for v in values)

    descriptors = answer(peer, client.describe_parameters(names), f"describe all of {target}").descriptors
    assert [d.name for d in descriptors] == list(names)
    assert [d.type for d in descriptors] == [v.type for v in values]

    types = answer(peer, client.get_parameter_types(names), f"types of {target}").types
    assert list(types) == [v.type for v in values]

    long_value = "x" * 4096
    param = STRING_PARAM[target]
    r = answer(peer, client.set_parameters([Parameter(param, value=long_value)]), f"set {target} {param}").results[0]
    assert not r.successful and r.reason, r
    kept = answer(peer, client.get_parameters([param]), f"get {target} {param}").values[0].string_value
    assert kept != long_value
