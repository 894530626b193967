"""CDR of the Rust feed_msgs crate against real rclpy (serialize_message / deserialize_message).

For each type: a value with non-trivial fields is built in Python; its rclpy bytes must equal
the Rust serialisation of the same values (via feed_msgs' `cdr_tool` example) byte for byte, and
Rust must decode rclpy's bytes back to the same values.

Two facts of rclpy's output (rmw_fastrtps, Fast CDR 2) shape the comparison: alignment padding
bytes are left uninitialised (junk such as "astrtps_"), and the output is sized by an estimate,
so a few unwritten bytes follow the message. So the comparison is: the Rust bytes have exactly
the length of the CDR layout computed here independently from the message's field types, equal
rclpy's bytes at every data position, and are zero at every padding position. Also: the Rust type hashes equal the
rosidl-generated ones, Rust rejects malformed bytes, and the Rust ros2msg schemas decode the
bytes with an independent reader (mcap_ros2).

Needs `source build/env.sh` (tests/setup_python.sh). The tool's path comes from FEED_CDR_TOOL,
else it is built with cargo.
"""
import array
import json
import math
import os
import pathlib
import re
import subprocess

import pytest
from rclpy.serialization import deserialize_message, serialize_message

from builtin_interfaces.msg import Time
from feed_msgs.action import DrillCycle
from feed_msgs.msg import ControllerState, DriveCommand, ReferenceProfile
from rcl_interfaces.msg import Log, Parameter, ParameterEvent, ParameterValue
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Header

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def cdr_tool():
    path = os.environ.get("FEED_CDR_TOOL")
    if path:
        assert os.access(path, os.X_OK), f"FEED_CDR_TOOL={path} is not executable"
        return path
    out = subprocess.run(
        ["cargo", "build", "-q", "-p", "feed_msgs", "--example", "cdr_tool", "--message-format=json"],
        cwd=ROOT, check=True, stdout=subprocess.PIPE, text=True).stdout
    for line in out.splitlines():
        m = json.loads(line)
        if m.get("reason") == "compiler-artifact" and m.get("target", {}).get("name") == "cdr_tool" \
                and m.get("executable"):
            return m["executable"]
    raise AssertionError("cargo built no cdr_tool executable")


def tool(cdr_tool, cmd, type_name, stdin=""):
    p = subprocess.run([cdr_tool, cmd, type_name], input=stdin, capture_output=True, text=True)
    assert p.returncode == 0, f"cdr_tool {cmd} {type_name}: {p.stderr}"
    return p.stdout


def tool_fails(cdr_tool, cmd, type_name, stdin):
    p = subprocess.run([cdr_tool, cmd, type_name], input=stdin, capture_output=True, text=True)
    return p.returncode, p.stderr


def type_name(msg):
    """`pkg/msg/Type`, or `pkg/action/Name_Goal` for an action's goal, result and feedback."""
    pkg, kind = type(msg).__module__.split(".")[:2]
    return f"{pkg}/{kind}/{type(msg).__name__}"


def to_plain(msg):
    """An rclpy message as JSON-able values, with the .msg field names."""
    if hasattr(msg, "get_fields_and_field_types"):
        return {f: to_plain(getattr(msg, f)) for f in msg.get_fields_and_field_types()}
    if isinstance(msg, (list, tuple, array.array)) or type(msg).__name__ == "ndarray":
        return [to_plain(v) for v in msg]
    if isinstance(msg, bytes):  # byte[] elements
        return msg[0]
    if hasattr(msg, "item"):  # numpy scalars
        return msg.item()
    return msg


def stamp(sec, nanosec):
    return Time(sec=sec, nanosec=nanosec)


def header(frame="feed_base"):
    return Header(stamp=stamp(1_700_000_123, 456_789_012), frame_id=frame)


CASES = {
    "ReferenceProfile": ReferenceProfile(
        header=header("drill"), waveform="sine", amplitude=0.05, frequency=2.0, offset=-0.0125,
        phase=math.pi / 3, duration=1.5),
    "DriveCommand": DriveCommand(header=header("a"), voltage=-3.25e-3, planned_voltage=[-3.5e-3]),
    "DriveCommand, no plan": DriveCommand(header=header("a"), voltage=1.0),
    "ControllerState": ControllerState(
        header=header("feed"), controller="mrac", mrac_structure="relative_degree_3",
        reference=0.031, reference_velocity=-0.2, position=0.0309, velocity_estimate=-0.19,
        acceleration_estimate=12.5, tracking_error=1e-4, reference_model_output=0.03095,
        model_error=-5e-5, command=10.0, command_unsaturated=12.75, saturated=True,
        theta=[1.5, -2.25, 3e-7, 4.0e3], rho=0.875, adaptation_enabled=True,
        measurement_timed_out=False, rejected_references=3, cycle=2**40 + 7,
        compute_time=2.5e-6, loop_latency=3.1e-4, drill_phase="peck_retract"),
    "JointState": JointState(
        header=header("j"), name=["feed_joint", "spindle"], position=[0.0123, -1.0],
        velocity=[0.5], effort=[]),
    "DrillCycle.Goal": DrillCycle.Goal(
        surface_position=0.02, depth=0.01, feed_rate=0.002, approach_clearance=0.0015,
        rapid_velocity=0.05, dwell_time=0.2, retract_position=-0.001, peck_depth=0.0025),
    "DrillCycle.Result": DrillCycle.Result(
        success=False, message="aborted: thrust estimate 3.2 V beyond drill.max_thrust_v = 3 V ✓",
        depth_reached=0.00998, depth_error=-2e-5, max_overshoot=1.5e-5, feed_rate_ripple=3e-4,
        cycle_time=7.125),
    "DrillCycle.Feedback": DrillCycle.Feedback(
        phase="peck_return", position=0.0251, depth_remaining=0.0049, tracking_error=-1.25e-6,
        feed_rate=0.0019, thrust_estimate=1.5),
    "Float64": Float64(data=-1234.5678e-9),
    "Clock": Clock(clock=stamp(42, 999_999_999)),
    "Log": Log(stamp=stamp(5, 6), level=Log.WARN, name="feed_controller", msg="saturated ✓",
               file="node.rs", function="update", line=321),
    "ParameterEvent": ParameterEvent(
        stamp=stamp(7, 8), node="/feed_controller",
        new_parameters=[Parameter(name="rate_hz", value=ParameterValue(type=3, double_value=1000.0))],
        changed_parameters=[Parameter(name="controller", value=ParameterValue(type=4, string_value="mrac")),
                            Parameter(name="blob", value=ParameterValue(
                                type=5, byte_array_value=[b"\x01", b"\xff"], bool_array_value=[True, False],
                                integer_array_value=[-1, 2**62], double_array_value=[0.5],
                                string_array_value=["a", ""]))],
        deleted_parameters=[]),
}


PRIMITIVE_SIZES = {"boolean": 1, "octet": 1, "char": 1, "uint8": 1, "int8": 1, "int16": 2, "uint16": 2,
                   "int32": 4, "uint32": 4, "int64": 8, "uint64": 8, "float": 4, "double": 8}


def cdr_layout(msg):
    """(length, padding positions) of msg's XCDR1 encoding, header included, from its field types."""
    padding = set()

    def align(pos, n):
        while (pos - 4) % n:
            padding.add(pos)
            pos += 1
        return pos

    def value(v, t, pos):
        m = re.fullmatch(r"sequence<(.+?)(, \d+)?>", t)
        if m:
            pos = align(pos, 4) + 4
            for e in v:
                pos = value(e, m.group(1), pos)
            return pos
        m = re.fullmatch(r"(.+)\[(\d+)\]", t)
        if m:
            for e in v:
                pos = value(e, m.group(1), pos)
            return pos
        if re.fullmatch(r"string(<=\d+)?", t):
            return align(pos, 4) + 4 + len(v.encode()) + 1
        if t in PRIMITIVE_SIZES:
            n = PRIMITIVE_SIZES[t]
            return align(pos, n) + n
        return struct(v, pos)

    def struct(m, pos):
        for f, t in m.get_fields_and_field_types().items():
            pos = value(getattr(m, f), t, pos)
        return pos

    return struct(msg, 4), padding


def rust_encode(cdr_tool, msg):
    return bytes.fromhex(tool(cdr_tool, "encode", type_name(msg), json.dumps(to_plain(msg))))


def assert_same_cdr(rust, rclpy_bytes, msg):
    length, padding = cdr_layout(msg)
    assert rclpy_bytes[:4] == b"\x00\x01\x00\x00"
    assert len(rust) == length, f"Rust wrote {len(rust)} bytes, the layout has {length}"
    assert len(rclpy_bytes) >= length
    for i in range(length):
        if i in padding:
            assert rust[i] == 0, f"padding byte {i} is {rust[i]:#x}"
        else:
            assert rust[i] == rclpy_bytes[i], f"byte {i}: Rust {rust[i]:#04x}, rclpy {rclpy_bytes[i]:#04x}"


@pytest.mark.parametrize("name", list(CASES))
def test_rust_bytes_equal_rclpy_bytes(cdr_tool, name):
    msg = CASES[name]
    assert_same_cdr(rust_encode(cdr_tool, msg), serialize_message(msg), msg)


@pytest.mark.parametrize("name", list(CASES))
def test_rust_decodes_rclpy_bytes(cdr_tool, name):
    msg = CASES[name]
    rclpy_bytes = serialize_message(msg)
    decoded = json.loads(tool(cdr_tool, "decode", type_name(msg), rclpy_bytes.hex()))
    assert decoded == to_plain(msg)
    # and rclpy reads Rust's bytes back to the same message
    rust_bytes = bytes.fromhex(tool(cdr_tool, "encode", type_name(msg), json.dumps(decoded)))
    assert deserialize_message(rust_bytes, type(msg)) == msg


def test_nan_and_infinities_survive(cdr_tool):
    """JSON has no NaN: check the pole-placement state (NaN model error) through CDR only."""
    msg = ControllerState(header=header(), controller="pole_placement", mrac_structure="paper",
                          reference_model_output=math.nan, model_error=math.nan, rho=math.nan,
                          command=math.inf, command_unsaturated=-math.inf, theta=[])
    b = serialize_message(msg)
    assert_same_cdr(bytes.fromhex(tool(cdr_tool, "reencode", type_name(msg), b.hex())), b, msg)


def test_empty_strings_and_sequences(cdr_tool):
    msg = JointState()
    b = serialize_message(msg)
    assert_same_cdr(rust_encode(cdr_tool, msg), b, msg)
    assert json.loads(tool(cdr_tool, "decode", type_name(msg), b.hex())) == to_plain(msg)


@pytest.mark.parametrize("cut", [0, 3, 4, 9, -1])
def test_rust_rejects_truncated_bytes(cdr_tool, cut):
    msg = CASES["ControllerState"]
    length, _ = cdr_layout(msg)
    b = serialize_message(msg)[:length]
    rc, err = tool_fails(cdr_tool, "decode", "feed_msgs/msg/ControllerState", b[:cut].hex())
    assert rc == 1, err
    assert ("truncated" in err) or ("shorter than the 4-byte" in err), err


def test_rust_rejects_bad_header_and_trailing_garbage(cdr_tool):
    b = serialize_message(CASES["DriveCommand"])
    rc, err = tool_fails(cdr_tool, "decode", "feed_msgs/msg/DriveCommand", ("0007" + b[2:].hex()))
    assert rc == 1 and "unsupported CDR encapsulation" in err, err
    exact = rust_encode(cdr_tool, CASES["DriveCommand"])
    tool(cdr_tool, "decode-exact", "feed_msgs/msg/DriveCommand", exact.hex())
    rc, err = tool_fails(cdr_tool, "decode-exact", "feed_msgs/msg/DriveCommand", (exact + b"\x01\x02").hex())
    assert rc == 1 and "unexpected bytes" in err, err
    # the lenient decoder ignores them, as it must for rclpy's own output
    assert json.loads(tool(cdr_tool, "decode", "feed_msgs/msg/DriveCommand", (exact + b"\x01\x02").hex())) \
        == to_plain(CASES["DriveCommand"])


def generated_json(type_name):
    pkg, kind, name = type_name.split("/")
    if kind == "action":  # one .json per .action file, with the hashes of all its types
        name = name.rsplit("_", 1)[0]
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        p = pathlib.Path(prefix) / "share" / pkg / kind / f"{name}.json"
        if p.is_file():
            return json.loads(p.read_text())
    raise AssertionError(f"no rosidl-generated {name}.json for {pkg} on AMENT_PREFIX_PATH (source build/env.sh)")


ALL_TYPES = [type_name(m) for m in CASES.values()] + [
    "std_msgs/msg/Header", "builtin_interfaces/msg/Time", "rcl_interfaces/msg/Parameter",
    "rcl_interfaces/msg/ParameterValue"]


@pytest.mark.parametrize("tn", ALL_TYPES)
def test_type_hash_matches_rosidl(cdr_tool, tn):
    expected = {h["type_name"]: h["hash_string"] for h in generated_json(tn)["type_hashes"]}[tn]
    assert tool(cdr_tool, "hash", tn) == expected


@pytest.mark.parametrize("name", list(CASES))
def test_schema_decodes_with_independent_reader(cdr_tool, name):
    """mcap_ros2 builds a decoder from the Rust ros2msg schema text and reads rclpy's bytes."""
    from mcap_ros2._dynamic import generate_dynamic
    msg = CASES[name]
    tn = type_name(msg)
    pkg, kind, t = tn.split("/")
    schema = tool(cdr_tool, "schema", tn)
    if pkg == "feed_msgs" and kind == "msg":
        assert schema.startswith((ROOT / "feed_msgs" / "msg" / f"{t}.msg").read_text())
    elif kind == "action":  # the goal, result or feedback section of the .action file
        name, section = t.rsplit("_", 1)
        text = (ROOT / "feed_msgs" / "action" / f"{name}.action").read_text()
        assert schema == text.split("---\n")[["Goal", "Result", "Feedback"].index(section)]
    decoders = generate_dynamic(f"{pkg}/{t}", schema)
    decoded = decoders[f"{pkg}/{t}"](serialize_message(msg))
    def plain(v):
        if hasattr(v, "__slots__"):
            return {k: plain(getattr(v, k)) for k in v.__slots__}
        if isinstance(v, (list, tuple)):
            return [plain(x) for x in v]
        if isinstance(v, (bytes, bytearray)):
            return list(v)
        return v
    assert plain(decoded) == to_plain(msg)
