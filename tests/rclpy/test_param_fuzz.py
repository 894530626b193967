"""The parameter services under a seeded fuzz (issue #13, "Smaller": before the reply-size fix 117
of 4,000 fuzzed requests got no answer and 12 of those were applied anyway).

1,000 set_parameters requests per node, from rclpy (Kilted, Fast DDS), each of one to three
parameters: a declared name or an unknown one, a value of the right type or another (bool,
integer, double with NaN, ±inf, huge and in-range values, strings up to 4 KB, arrays), sometimes
a start-only parameter. Every request must be answered within the timeout, with one result per
parameter, and after each answer every named parameter must read back as the result says: the new
value where it was accepted, the value before where it was refused (nothing applied unanswered,
nothing refused but applied). Both nodes still answer afterwards.

Domain 68 is this file's own. Binaries as in test_user_tracking.py.
"""
import math
import random

import pytest
from rcl_interfaces.msg import ParameterType
from rclpy.parameter import Parameter, parameter_value_to_python
from rclpy.parameter_client import AsyncParameterClient

from peer_support import probe_node, stop, wait_future
from test_param_tools import start

DOMAIN = 68
TIMEOUT = 10.0
REQUESTS = 1000
NODES = ("feed_controller", "feed_plant_sim")


@pytest.fixture(scope="module")
def nodes(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("param_fuzz")
    procs = {"feed_controller": start("feed_controller", tmp, domain=DOMAIN),
             "feed_plant_sim": start("feed_plant_sim", tmp, "mode:=lockstep", domain=DOMAIN)}
    yield procs
    stop(*procs.values())


@pytest.fixture(scope="module")
def node(nodes):
    yield from probe_node("param_fuzz", DOMAIN)


def values(node, client, names, what):
    """The named parameters' values (Python), one get_parameters request."""
    r = wait_future(node, client.get_parameters(names), what, TIMEOUT)
    assert len(r.values) == len(names), what
    return [parameter_value_to_python(v) if v.type != ParameterType.PARAMETER_NOT_SET else None for v in r.values]


def same(a, b):
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    if isinstance(a, (list, tuple)) or isinstance(b, (list, tuple)):
        return a is not None and b is not None and len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    if isinstance(a, bool) != isinstance(b, bool):
        return False
    return a == b


YAML11_WORDS = {True: ("on", "yes", "y", "true"), False: ("off", "no", "n", "false")}


def reads_as_set(after, sent):
    """Whether an accepted value reads back as the one sent, in the parameter's own type: the
    nodes take an integer for a double (array), and the values rclpy's YAML 1.1 loader makes of
    a params file: a bool for the one choice that YAML reads as it (`off`), `1e-05` as a string
    for a double (feed_ros/src/params.rs from_ros)."""
    if isinstance(sent, bool) and isinstance(after, str):
        return after.lower() in YAML11_WORDS[sent]
    if isinstance(sent, int) and not isinstance(sent, bool) and isinstance(after, (float, list)):
        return same(after, float(sent)) or same(after, [float(sent)])
    if isinstance(sent, float) and isinstance(after, list):
        return same(after, [sent])
    if isinstance(sent, str) and isinstance(after, float):
        return float(sent) == after
    return same(after, sent)


def random_value(rng, current):
    """A value of the parameter's own type (in or out of any range) or of another type."""
    doubles = [math.nan, math.inf, -math.inf, 1e308, -1e308, 0.0, -1.0, 1e-12]
    choice = rng.random()
    if choice < 0.35 and isinstance(current, float) and not isinstance(current, bool):
        # Near the present value: often in range, sometimes beyond it.
        return current * rng.choice([0.5, 0.9, 1.0, 1.1, 2.0, -1.0, 1e6]) if current else rng.uniform(-1.0, 1.0)
    if choice < 0.45:
        return rng.choice(doubles)
    if choice < 0.55:
        return rng.choice([True, False])
    if choice < 0.65:
        return rng.choice([0, 1, -1, 7, 2**62, -(2**62)])
    if choice < 0.8:
        return rng.choice(["", "sine", "mrac", "pole_placement", "extended_state", "1e-05", "2E+3", "1.0", "x" * 1500, "y" * 4096, "\u00e9\u4e2d"])
    if choice < 0.9:
        return [rng.uniform(-2000.0, 10.0) for _ in range(rng.choice([0, 1, 2, 3, 6, 9]))]
    return [rng.choice([True, False])] * rng.choice([1, 3])


@pytest.mark.parametrize("name", NODES)
def test_every_fuzzed_request_is_answered_and_applied_exactly_as_answered(node, name):
    client = AsyncParameterClient(node, name)
    assert client.wait_for_services(timeout_sec=30.0), f"parameter services of /{name} not found"
    declared = sorted(wait_future(node, client.list_parameters(), "list", TIMEOUT).result.names)
    assert len(declared) > 20, declared
    rng = random.Random(f"{name}-13")
    accepted = refused = 0
    for i in range(REQUESTS):
        names = []
        for _ in range(rng.choice([1, 1, 1, 2, 3])):
            n = rng.choice(declared) if rng.random() < 0.9 else rng.choice(["no.such.parameter", "controller.", "", "a" * 300])
            if n not in names:
                names.append(n)
        known = [n for n in names if n in declared]
        before = dict(zip(known, values(node, client, known, f"request {i}: get before"))) if known else {}
        params = [Parameter(n, value=random_value(rng, before.get(n))) for n in names]
        what = f"request {i} to /{name}: {[(p.name, str(p.value)[:40]) for p in params]}"
        response = wait_future(node, client.set_parameters(params), what, TIMEOUT)
        assert len(response.results) == len(params), what
        after = dict(zip(known, values(node, client, known, f"{what}: get after"))) if known else {}
        for p, result in zip(params, response.results):
            if result.successful:
                accepted += 1
                assert p.name in after and reads_as_set(after[p.name], p.value), f"{what}: {p.name} accepted but reads {after.get(p.name)!r}"
            else:
                refused += 1
                assert result.reason, f"{what}: {p.name} refused without a reason"
                if p.name in before:
                    assert same(after[p.name], before[p.name]), \
                        f"{what}: {p.name} refused ({result.reason}) but changed {before[p.name]!r} -> {after[p.name]!r}"
    print(f"/{name}: {REQUESTS} requests answered, {accepted} parameters accepted, {refused} refused")
    assert accepted > 20 and refused > 200, (accepted, refused)
    # Still serving: one more plain read.
    assert values(node, client, declared[:1], "a read after the fuzz")
