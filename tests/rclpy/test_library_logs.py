"""What ros2-client and RustDDS say is heard (issue #14, point 7), seen from rclpy (Kilted).

A RustDDS warning is provoked on purpose: datagrams that are not RTPS, sent to the domain's
discovery multicast group, make RustDDS's receiver warn "Received message with unknown start of
header". Two controllers hear them:
- one with the default levels: the warning is on its stderr and on /rosout, under the logger name
  `rustdds.rtps.message_receiver` at WARN; a burst of 300 such datagrams puts all 300 on stderr
  but no more than the forwarding budget (20 at once, then 5/s) on /rosout, plus one note of how
  many were left out;
- one with `--log-level rustdds:=error` (a per-name level, rcl's syntax): not a line of it on its
  stderr (/rosout records name the logger, not the node, so stderr is where the two differ).

Domain 64 is this file's own. Binaries as in test_user_tracking.py.
"""
import os
import socket
import subprocess
import time

import pytest
import rclpy
from rcl_interfaces.msg import Log
from rclpy.qos import QoSDurabilityPolicy, QoSProfile, QoSReliabilityPolicy

from test_user_tracking import binary

DOMAIN = 64
TIMEOUT = 30.0
SPDP_MULTICAST = ("239.255.0.1", 7400 + 250 * DOMAIN)
WARNING = "unknown start of header"
LOGGER = "rustdds.rtps.message_receiver"
BURST = 300


def start(tmp, name, *ros_args):
    log_path = tmp / f"{name}.log"
    proc = subprocess.Popen([binary("feed_controller"), "--ros-args", "-r", f"__node:={name}", *ros_args],
                            env=dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN)), stdout=subprocess.DEVNULL,
                            stderr=open(log_path, "w"))
    proc.log_path = log_path
    return proc


def not_rtps(n):
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, 0)
    sock.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_LOOP, 1)
    for i in range(n):
        sock.sendto(b"XRTP" + bytes(28) + i.to_bytes(4, "little"), SPDP_MULTICAST)
    sock.close()


def test_a_provoked_rustdds_warning_reaches_stderr_and_rosout_within_budget(tmp_path):
    loud = start(tmp_path, "logs_default")
    quiet = start(tmp_path, "logs_quiet", "--log-level", "rustdds:=error")
    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=DOMAIN)
    node = rclpy.create_node("log_probe", context=context)
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(node)
    logs = []
    qos = QoSProfile(depth=1000, reliability=QoSReliabilityPolicy.RELIABLE,
                     durability=QoSDurabilityPolicy.VOLATILE)
    node.create_subscription(Log, "/rosout", logs.append, qos)

    def spin_until(condition, what, timeout=TIMEOUT):
        deadline = time.monotonic() + timeout
        while not condition():
            assert time.monotonic() < deadline, f"timed out waiting for {what}"
            executor.spin_once(timeout_sec=0.02)

    def stderr(p):
        return p.log_path.read_text(errors="replace")

    try:
        # both nodes up (their start-up line on /rosout) and rclpy's /rosout reader matched
        spin_until(lambda: {"logs_default", "logs_quiet"} <= {l.name for l in logs}, "both nodes' start-up on /rosout")
        ours = lambda: [l for l in logs if l.name == LOGGER and WARNING in l.msg]  # noqa: E731

        # One datagram, again every 0.5 s until heard: a single one can come before the node's
        # multicast socket has joined the group (the full suite lost it once in 30 s).
        resend = [time.monotonic()]
        not_rtps(1)

        def heard():
            if not ours() and time.monotonic() - resend[0] > 0.5:
                not_rtps(1)
                resend[0] = time.monotonic()
            return bool(ours())

        spin_until(heard, f"the {LOGGER} warning on /rosout")
        first = ours()[0]
        assert first.level == Log.WARN, first
        spin_until(lambda: WARNING in stderr(loud), "the warning on the node's stderr")
        line = next(l for l in stderr(loud).splitlines() if WARNING in l)
        assert line.startswith("[WARN] [") and f"[{LOGGER}]" in line, line

        # a burst: all on stderr, /rosout within budget, and the note of what was left out
        logs.clear()
        t0 = time.monotonic()
        before = stderr(loud).count(WARNING)
        not_rtps(BURST)
        spin_until(lambda: stderr(loud).count(WARNING) >= before + BURST, f"{BURST} more warnings on stderr")
        spin_until(lambda: any("not forwarded to /rosout" in l.msg for l in logs), "the left-out note", timeout=10)
        elapsed = time.monotonic() - t0
        forwarded = len(ours())
        assert 1 <= forwarded <= 20 + 5 * elapsed + 1, (forwarded, elapsed)

        # the per-name level: the quiet node heard the same datagrams and printed none of it
        assert WARNING not in stderr(quiet), stderr(quiet)[-2000:]
        assert "[INFO]" in stderr(quiet)
    finally:
        for p in (loud, quiet):
            p.terminate()
        for p in (loud, quiet):
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
        node.destroy_node()
        rclpy.shutdown(context=context)
