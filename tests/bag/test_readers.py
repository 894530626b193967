"""Independent readers open feed_bag's bags and decode every message from the embedded schemas.

The bags come from feed_bag/examples/write_sample_bag.rs, whose values follow formulas that
`expected()` repeats here. Binaries: $FEED_BAG_EXAMPLE / $FEED_BAG_BIN, else $FEED_BIN_DIR
(tests/run.sh's release build), else built with cargo.
"""

from __future__ import annotations

import math
import os
import re
import subprocess
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.rosbag2 import Reader as RosbagsReader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

ROOT = Path(__file__).resolve().parents[2]
T0 = 1_700_000_000_000_000_000
ROUNDS = 200
SEPARATOR = "=" * 80


def _binary(env: str, rel: str, cargo_args: list[str]) -> str:
    if os.environ.get(env):
        return os.environ[env]
    bin_dir = os.environ.get("FEED_BIN_DIR")
    if bin_dir and (Path(bin_dir) / rel).is_file():
        return str(Path(bin_dir) / rel)
    target = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    subprocess.run(
        ["cargo", "build", "-q", "-p", "feed_bag", "--no-default-features", *cargo_args],
        cwd=ROOT,
        check=True,
    )
    return str(target / "debug" / rel)


@pytest.fixture(scope="session")
def example() -> str:
    return _binary("FEED_BAG_EXAMPLE", "examples/write_sample_bag", ["--example", "write_sample_bag"])


@pytest.fixture(scope="session")
def feed_bag_bin() -> str:
    return _binary("FEED_BAG_BIN", "feed_bag", ["--bin", "feed_bag"])


def _make(example: str, path: Path, *args: str) -> Path:
    subprocess.run([example, str(path), *args], check=True, capture_output=True)
    return path


@pytest.fixture(scope="session")
def bags(example: str, feed_bag_bin: str, tmp_path_factory) -> dict[str, Path]:
    base = tmp_path_factory.mktemp("bags")
    plain = _make(example, base / "plain")
    split = _make(example, base / "split", "--split-bytes", "6000")
    killed = _make(example, base / "killed", "--kill")
    subprocess.run([feed_bag_bin, "repair", str(killed)], check=True, capture_output=True)
    return {"plain": plain, "split": split, "repaired": killed}


def expected(rounds: int = ROUNDS) -> list[tuple[str, int, dict]]:
    """(topic, log_time_ns, fields) in write order, as write_sample_bag.rs writes them."""
    out = []
    for i in range(rounds):
        t = T0 + i * 1_000_000
        stamp = (t // 1_000_000_000, t % 1_000_000_000)
        out.append(("/feed/joint_states", t, {"stamp": stamp, "frame_id": "", "name": ["feed_joint"],
                                               "position": [i * 1e-4], "velocity": [i * 0.5], "effort": []}))
        if i % 2 == 0:
            out.append(("/feed/command", t, {"stamp": stamp, "frame_id": "feed", "voltage": 0.05 * i - 3.0}))
        if i % 4 == 0:
            out.append(("/feed/setpoint", t, {"data": 0.001 * i}))
        if i % 10 == 0:
            out.append(("/test/sample", t, {"stamp": stamp, "values": [float(i), i + 0.5], "label": f"s{i}"}))
    return out


def fields(topic: str, msg) -> dict:
    """The checked fields of a decoded message (either reader's objects)."""
    if topic == "/feed/setpoint":
        return {"data": msg.data}
    stamp_of = msg.header.stamp if hasattr(msg, "header") else msg.stamp
    f = {"stamp": (stamp_of.sec, stamp_of.nanosec)}
    if topic == "/feed/joint_states":
        f.update(frame_id=msg.header.frame_id, name=list(msg.name), position=list(msg.position),
                 velocity=list(msg.velocity), effort=list(msg.effort))
    elif topic == "/feed/command":
        f.update(frame_id=msg.header.frame_id, voltage=msg.voltage)
    elif topic == "/test/sample":
        f.update(values=list(msg.values), label=msg.label)
    return f


def check(got: list[tuple[str, int, dict]], want: list[tuple[str, int, dict]]) -> None:
    assert len(got) == len(want)
    # Same-time messages may come in any topic order; compare per time stamp, sorted by topic.
    key = lambda m: (m[1], m[0])  # noqa: E731
    for g, w in zip(sorted(got, key=key), sorted(want, key=key)):
        assert g[0] == w[0] and g[1] == w[1]
        for k, v in w[2].items():
            if isinstance(v, float):
                assert math.isclose(g[2][k], v, rel_tol=0, abs_tol=1e-12), (g, w)
            elif isinstance(v, list) and v and isinstance(v[0], float):
                assert g[2][k] == pytest.approx(v, abs=1e-12), (g, w)
            else:
                assert g[2][k] == v, (g, w)


def mcap_files(bag: Path) -> list[Path]:
    if bag.is_file():
        return [bag]
    files = sorted(bag.glob("*.mcap"), key=lambda p: int(re.search(r"_(\d+)\.mcap$", p.name).group(1)))
    assert files
    return files


def read_with_mcap(bag: Path) -> list[tuple[str, int, dict]]:
    out = []
    for path in mcap_files(bag):
        with path.open("rb") as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            header = reader.get_header()
            assert header.profile == "ros2"
            summary = reader.get_summary()
            assert summary is not None and summary.statistics is not None
            for schema, channel, message, decoded in reader.iter_decoded_messages(log_time_order=True):
                assert schema.encoding == "ros2msg" and channel.message_encoding == "cdr"
                assert "offered_qos_profiles" in channel.metadata
                assert message.publish_time == message.log_time and message.sequence == 0
                out.append((channel.topic, message.log_time, fields(channel.topic, decoded)))
    return out


def register_schemas(typestore, connections) -> None:
    """Register every type from the embedded ros2msg schemas (top type + its MSG: blocks)."""
    types = {}
    for c in connections:
        blocks = c.msgdef.data.split(SEPARATOR + "\n")
        types.update(get_types_from_msg(blocks[0], c.msgtype))
        for block in blocks[1:]:
            first, _, text = block.partition("\n")
            assert first.startswith("MSG: "), first
            pkg, name = first[5:].strip().split("/")
            types.update(get_types_from_msg(text, f"{pkg}/msg/{name}"))
    # Only what the store lacks: the standard types stay as the store defines them.
    typestore.register({k: v for k, v in types.items() if k not in typestore.fielddefs})


def read_with_rosbags(bag: Path) -> list[tuple[str, int, dict]]:
    typestore = get_typestore(Stores.EMPTY)
    out = []
    with RosbagsReader(bag) as reader:
        register_schemas(typestore, reader.connections)
        assert {c.topic for c in reader.connections} == {
            "/feed/joint_states", "/feed/command", "/feed/setpoint", "/test/sample"}
        for c in reader.connections:
            assert c.ext.offered_qos_profiles, c.topic
            qos = c.ext.offered_qos_profiles[0]
            assert qos.depth == 10 and qos.reliability.name == "RELIABLE"
            assert qos.durability.name == "VOLATILE" and qos.history.name == "KEEP_LAST"
        for conn, timestamp, raw in reader.messages():
            out.append((conn.topic, timestamp, fields(conn.topic, typestore.deserialize_cdr(raw, conn.msgtype))))
        if bag.is_dir():
            assert reader.message_count == len(out)
    return out


@pytest.mark.parametrize("kind", ["plain", "split"])
@pytest.mark.parametrize("bare", [False, True], ids=["dir", "file"])
def test_mcap_reader_decodes_every_message(bags, kind, bare):
    bag = bags[kind]
    if bare:
        for f in mcap_files(bag):
            assert read_with_mcap(f)  # every split file stands alone
        bag = mcap_files(bag)[0] if kind == "plain" else bag
    check(read_with_mcap(bag), expected())


@pytest.mark.parametrize("kind", ["plain", "split"])
def test_rosbags_reads_the_directory(bags, kind):
    check(read_with_rosbags(bags[kind]), expected())


def test_rosbags_reads_the_bare_file(bags):
    check(read_with_rosbags(mcap_files(bags["plain"])[0]), expected())


def test_split_bag_has_several_files(bags):
    assert len(mcap_files(bags["split"])) >= 3


def test_repaired_bag_keeps_the_closed_chunks(bags):
    # 50 ms chunks over 200 ms: the chunk from 150 ms on was open when the writer was killed.
    want = [m for m in expected() if m[1] < T0 + 150_000_000]
    check(read_with_mcap(bags["repaired"]), want)
    check(read_with_rosbags(bags["repaired"]), want)
