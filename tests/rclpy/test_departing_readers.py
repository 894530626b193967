"""Readers that come and go (a laptop's `ros2 topic echo`) cost the remaining readers no sample.

A lockstep run (plant, controller, recorder) while SUBSCRIBERS rclpy processes, one started per
second, each subscribe feed/controller_state, take a few samples and leave: cleanly, or every
third by SIGKILL (no goodbye, its participant lease outlives the run). RustDDS counted a reader
that had not acknowledged yet as owing the whole history, and a killed one as owing everything
since it died, so the controller's reliable send window closed and its publishes failed
(third_party/README.md, rustdds row 4). Now: the controller reports no failed publish, and the
bag holds the controller_state of every cycle the controller ran (its `cycle` numbers 0..N-1,
each once) and the command of each.

Domain 63. Binaries as in test_user_tracking.py (FEED_BIN_DIR, else target/release).
"""
import os
import re
import signal
import subprocess
import sys
import time

import rclpy
from feed_msgs.msg import ControllerState
from mcap.reader import make_reader
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader
from mcap_ros2.decoder import DecoderFactory

from test_user_tracking import PAPER, binary

DOMAIN = 63
SUBSCRIBERS = 20
TIMEOUT = 60.0


def subscriber(kill):
    """One short-lived `ros2 topic echo feed/controller_state`: a few samples, then away."""
    rclpy.init(domain_id=DOMAIN)
    node = rclpy.create_node(f"echo_{os.getpid()}")
    got = []
    node.create_subscription(ControllerState, "feed/controller_state", got.append, 10)
    deadline = time.monotonic() + TIMEOUT
    while len(got) < 20 and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    if kill:
        os.kill(os.getpid(), signal.SIGKILL)
    node.destroy_node()
    rclpy.shutdown()
    return 0 if got else 2


def bag_messages(bag_dir, topic):
    out = []
    for path in sorted(bag_dir.glob("*.mcap")):
        with open(path, "rb") as f:
            for _, _, _, msg in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages(topics=[topic]):
                out.append(msg)
    return out


def recorded_a_timeout_cycle(bag_dir):
    """True once the recorder has written (in a closed chunk of its open bag) a controller_state
    that reports the measurement timeout and the command sent with it (the controller stamps both
    alike). The controller sends those only after the plant has stopped, after every cycle's state
    and command on the same two reliable writers, so the recorder has all of those too."""
    decoders, channels, timeout_stamps, command_stamps = DecoderFactory(), {}, set(), set()
    for path in sorted(bag_dir.glob("*.mcap")):
        with open(path, "rb") as f:
            schemas = {}
            try:
                for record in StreamReader(f, skip_magic=False).records:
                    if isinstance(record, Schema):
                        schemas[record.id] = record
                    elif isinstance(record, Channel) and record.topic in ("/feed/controller_state", "/feed/command"):
                        channels[record.id] = (record.topic, decoders.decoder_for(record.message_encoding, schemas[record.schema_id]))
                    elif isinstance(record, Message) and record.channel_id in channels:
                        topic, decode = channels[record.channel_id]
                        msg = decode(record.data)
                        if topic == "/feed/command":
                            command_stamps.add(stamp_ns(msg))
                        elif msg.measurement_timed_out:
                            timeout_stamps.add(stamp_ns(msg))
            except Exception:  # the open end of a bag being written
                pass
    return bool(timeout_stamps & command_stamps)


def stamp_ns(msg):
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def wait_for(what, condition, procs):
    deadline = time.monotonic() + TIMEOUT
    while not condition():
        for p in procs:
            assert p.poll() is None, f"{p.args[0]} exited early while waiting for {what}"
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.05)


def test_departing_readers_cost_no_sample(tmp_path):
    env = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN))
    bag = tmp_path / "bag"
    logs = {name: tmp_path / f"{name}.log" for name in ("feed_recorder", "feed_controller", "feed_plant_sim")}

    def start(name, *args):
        return subprocess.Popen([binary(name), "--ros-args", *args], env=env,
                                stdout=open(logs[name], "w"), stderr=subprocess.STDOUT)

    recorder = start("feed_recorder", "-p", f"output:={bag}")
    controller = start("feed_controller", "--params-file", str(PAPER))
    procs = [recorder, controller]
    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=DOMAIN)
    graph = rclpy.create_node("departing_readers_graph", context=context)
    try:
        # the recorder subscribes both topics and the controller publishes them before the run
        wait_for("the recorder and the controller in the graph",
                 lambda: graph.count_subscribers("/feed/controller_state") >= 1
                 and graph.count_subscribers("/feed/command") >= 1
                 and graph.count_publishers("/feed/controller_state") >= 1
                 and graph.count_publishers("/feed/command") >= 1, procs)
        plant = start("feed_plant_sim", "--params-file", str(PAPER), "-p", "mode:=lockstep", "-p", "duration_s:=100000.0")
        procs.append(plant)
        echoes = []
        for i in range(SUBSCRIBERS):
            echoes.append(subprocess.Popen([sys.executable, __file__, "kill" if i % 3 == 2 else "exit"], env=env))
            time.sleep(1.0)  # the load pattern itself: one reader joins every second
        for e in echoes:
            status = e.wait(timeout=TIMEOUT)
            assert status in (0, -signal.SIGKILL), f"an echo subscriber failed: {status}"
        plant.send_signal(signal.SIGINT)
        assert plant.wait(timeout=30) == 0, logs
        # the recorder may be behind the controller by a second's worth of samples on a loaded
        # machine; stopping the controller earlier would lose those in transit (not this test's
        # subject): wait until the recorder has a timeout cycle's state and command
        wait_for("the recorder to catch up", lambda: recorded_a_timeout_cycle(bag), [controller, recorder])
        for p in (controller, recorder):
            p.send_signal(signal.SIGINT)
            assert p.wait(timeout=30) == 0, logs
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
                p.wait()
        graph.destroy_node()
        rclpy.shutdown(context=context)

    controller_log = logs["feed_controller"].read_text(errors="replace")
    assert "publish feed/" not in controller_log, re.findall(r".*publish feed/.*", controller_log)[:5]
    cycles = int(re.search(r"shutting down after (\d+) cycles", controller_log).group(1))
    assert cycles > 1000, cycles

    states = [m for m in bag_messages(bag, "/feed/controller_state") if not m.measurement_timed_out]
    numbers = [m.cycle for m in states]
    missing = sorted(set(range(cycles)) - set(numbers))
    print(f"{cycles} controller cycles, {len(states)} states in the bag")
    assert not missing, f"{len(missing)} of {cycles} controller_state samples missing from the bag, e.g. {missing[:10]}"
    assert len(numbers) == len(set(numbers)) == cycles, (len(numbers), len(set(numbers)), cycles)
    command_stamps = {stamp_ns(m) for m in bag_messages(bag, "/feed/command")}
    lacking = [s for s in states if stamp_ns(s) not in command_stamps]
    assert not lacking, f"{len(lacking)} cycles without their command in the bag"


if __name__ == "__main__":
    sys.exit(subscriber(kill=sys.argv[1] == "kill"))
