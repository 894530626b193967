"""What `ros2 param describe`, `ros2 param dump` and `ros2 param load` do, against the real nodes
(issue #14, point 6), with rclpy (Kilted, Fast DDS) doing those tools' calls.

1. describe vs set: every FloatingPointRange / IntegerRange describe_parameters sends is one set
   enforces (inclusive: each bound accepted, the next double or integer outside refused); a range
   open at one end (rate_hz (0, 20000]) sends none, and its rule in additional_constraints is the
   one set applies (0 refused, 20000 accepted).
2. dump -> load: the YAML `ros2 param dump` writes (ros2param's dump verb: the node's absolute
   name, `ros__parameters`, dotted names nested, `yaml.dump(default_flow_style=False)`), read back
   by rclpy.parameter.parameter_dict_from_yaml_file as `ros2 param load` does and sent in one
   set_parameters: every parameter accepted (the empty `mrac.theta_initial: []` arrives as a
   BOOL_ARRAY), and nothing changed (a second dump is identical; no /parameter_events change).
   Also `ros2 param set /feed_controller mrac.theta_initial "[]"`, and the dump as a params file.

Domain 62 is this file's own. Binaries as in test_user_tracking.py.
"""
import math
import os
import subprocess
import time

import pytest
import rclpy
import yaml
from rcl_interfaces.msg import ParameterEvent, ParameterType
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter, parameter_dict_from_yaml_file, parameter_value_to_python
from rclpy.parameter_client import AsyncParameterClient

from peer_support import probe_node, stop, wait_future
from test_user_tracking import PAPER, binary

DOMAIN = 62
TIMEOUT = 30.0


def start(name, tmp, *params, params_file=PAPER, domain=DOMAIN):
    args = [binary(name), "--ros-args", "--params-file", str(params_file)]
    for p in params:
        args += ["-p", p]
    log_path = tmp / f"{name}.log"
    proc = subprocess.Popen(args, env=dict(os.environ, ROS_DOMAIN_ID=str(domain)), stdout=open(log_path, "w"),
                            stderr=subprocess.STDOUT)
    proc.log_path = log_path
    return proc


@pytest.fixture(scope="module")
def nodes(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("param_tools")
    procs = {"feed_controller": start("feed_controller", tmp),
             "feed_plant_sim": start("feed_plant_sim", tmp, "mode:=realtime")}
    yield procs, tmp
    stop(*procs.values())


@pytest.fixture(scope="module")
def node(nodes):
    yield from probe_node("param_tools", DOMAIN)


def wait(node, future, what):
    return wait_future(node, future, what, TIMEOUT)


def client(node, name):
    c = AsyncParameterClient(node, name)
    assert c.wait_for_services(timeout_sec=TIMEOUT), f"parameter services of /{name} not found"
    return c


def names_of(node, c):
    return sorted(wait(node, c.list_parameters(), "list").result.names)


def request(node, names, call, field, what):
    """One request for all `names`, as `ros2 param dump` makes it (replies span several datagrams)."""
    out = getattr(wait(node, call(names), what), field)
    assert len(out) == len(names), what
    return out


def set_one(node, c, name, value):
    return wait(node, c.set_parameters([Parameter(name, value=value)]), f"set {name}").results[0]


def dump(node, c, fq):
    """`ros2 param dump FQ`: ros2param's DumpVerb (insert_dict nesting, yaml.dump block style)."""
    names = names_of(node, c)
    values = request(node, names, c.get_parameters, "values", "get")
    params = {}
    for name, value in zip(names, values):
        d = params
        *parents, leaf = name.split(".")
        for p in parents:
            d = d.setdefault(p, {})
        d[leaf] = parameter_value_to_python(value)
    return yaml.dump({fq: {"ros__parameters": params}}, default_flow_style=False)


@pytest.mark.parametrize("name", ["feed_controller", "feed_plant_sim"])
def test_described_ranges_are_what_set_enforces(node, nodes, name):
    c = client(node, name)
    names = names_of(node, c)
    descriptors = request(node, names, c.describe_parameters, "descriptors", "describe")
    checked = 0
    for d in descriptors:
        if d.read_only:
            continue
        value = parameter_value_to_python(request(node, [d.name], c.get_parameters, "values", "get")[0])
        for r in d.floating_point_range:
            for v, ok in [(r.from_value, True), (r.to_value, True),
                          (math.nextafter(r.from_value, -math.inf), False), (math.nextafter(r.to_value, math.inf), False)]:
                res = set_one(node, c, d.name, v)
                if ok and not res.successful:
                    # inside the range, a refusal may only be the whole configuration's (another
                    # parameter's value forbids it), never the range's
                    assert "range" not in res.reason, (d.name, v, res.reason)
                if not ok:
                    assert not res.successful and "range" in res.reason, (d.name, v, res.reason)
                checked += 1
        for r in d.integer_range:
            for v, ok in [(r.from_value, True), (r.to_value, True), (r.from_value - 1, False), (r.to_value + 1, False)]:
                res = set_one(node, c, d.name, v)
                if not ok:
                    assert not res.successful and "range" in res.reason, (d.name, v, res.reason)
                checked += 1
        # restore
        assert set_one(node, c, d.name, value).successful, d.name
    assert checked > 20, checked
    # An open bound: no range that names it, the exact rule in words, and set agrees.
    if name == "feed_controller":
        (rate,) = request(node, ["rate_hz"], c.describe_parameters, "descriptors", "describe")
        assert not rate.floating_point_range
        assert rate.additional_constraints.startswith("(0.0, 20000.0]"), rate.additional_constraints
        r = set_one(node, c, "rate_hz", 0.0)
        assert not r.successful and "range" in r.reason, r.reason
        assert set_one(node, c, "rate_hz", 20000.0).successful
        assert not set_one(node, c, "rate_hz", 20000.000001).successful
        assert set_one(node, c, "rate_hz", 1000.0).successful


@pytest.mark.parametrize("name", ["feed_controller", "feed_plant_sim"])
def test_dump_then_load_round_trips_and_changes_nothing(node, nodes, tmp_path, name):
    c = client(node, name)
    fq = f"/{name}"
    first = dump(node, c, fq)
    path = tmp_path / f"{name}.yaml"
    path.write_text(first)
    if name == "feed_controller":
        assert "theta_initial: []" in first, first

    events = []
    node.create_subscription(ParameterEvent, "/parameter_events", lambda e: e.node == fq and events.append(e), 100)
    spin_until(node, lambda: node.count_publishers("/parameter_events") >= 2, "the nodes' /parameter_events writers")
    # The writers keep a history a new reader may receive first: a marker change, then only
    # what comes after it counts.
    sentinel = "controller" if name == "feed_controller" else "gain_scale"
    before = request(node, [sentinel], c.get_parameters, "values", "get")[0]
    new = "mrac" if name == "feed_controller" else 1.5
    for v in (new, parameter_value_to_python(before)):
        assert set_one(node, c, sentinel, v).successful
    marker = lambda: sum(p.name == sentinel for e in events for p in e.changed_parameters)  # noqa: E731
    spin_until(node, lambda: marker() >= 2, "the marker's events")
    del events[:]

    # `ros2 param load NODE FILE`: ros2param's load_parameter_file, one set_parameters request.
    loaded = parameter_dict_from_yaml_file(str(path), False, target_nodes=[fq])
    assert sorted(loaded) == names_of(node, c)
    if name == "feed_controller":
        # the empty list carries no element type: rclpy's loader calls it a bool (or byte) array
        assert loaded["mrac.theta_initial"].value.type in (ParameterType.PARAMETER_BOOL_ARRAY,
                                                           ParameterType.PARAMETER_BYTE_ARRAY)
    cli = node.create_client(SetParameters, f"{fq}/set_parameters")
    assert cli.wait_for_service(timeout_sec=TIMEOUT)
    results = wait(node, cli.call_async(SetParameters.Request(parameters=list(loaded.values()))), "load").results
    refused = {n: r.reason for n, r in zip(loaded, results) if not r.successful}
    assert not refused, refused
    assert dump(node, c, fq) == first, "the load changed a value"
    # every change of a parameter would be on /parameter_events; a sentinel change after the
    # load proves we still listen
    assert set_one(node, c, sentinel, new).successful
    spin_until(node, lambda: any(p.name == sentinel for e in events for p in e.changed_parameters), "the sentinel event")
    changed = [p.name for e in events for p in e.changed_parameters]
    assert changed == [sentinel], f"the load announced changes: {changed}"
    assert set_one(node, c, sentinel, parameter_value_to_python(before)).successful


def test_empty_array_set_and_params_file(node, nodes, tmp_path):
    c = client(node, "feed_controller")
    # `ros2 param set /feed_controller mrac.theta_initial "[]"` sends what rclpy's type inference gives.
    for value in ([], [0.0] * 6, []):
        r = set_one(node, c, "mrac.theta_initial", value)
        assert r.successful, (value, r.reason)
        got = request(node, ["mrac.theta_initial"], c.get_parameters, "values", "get")[0]
        assert list(got.double_array_value) == value
    # The dump itself is a params file the nodes start from (in a domain of its own: a second
    # /feed_controller beside the loop would command its plant).
    path = tmp_path / "controller.yaml"
    path.write_text(dump(node, c, "/feed_controller"))
    proc = start("feed_controller", tmp_path, params_file=path, domain=DOMAIN + 1)
    try:
        spin_until(node, lambda: "mrac.theta_initial=[]" in proc.log_path.read_text(errors="replace")
                   or proc.poll() is not None, "the second controller's start-up line")
        assert proc.poll() is None, proc.log_path.read_text(errors="replace")[-2000:]
    finally:
        stop(proc)


def spin_until(node, condition, what):
    deadline = time.monotonic() + TIMEOUT
    while not condition():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        node.test_executor.spin_once(timeout_sec=0.05)
