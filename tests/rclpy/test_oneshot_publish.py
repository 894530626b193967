"""`ros2 topic pub --once` against the running feed_controller: no one-shot sample may be lost.

The verb waits until its writer has matched one subscription, publishes once, stays 0.1 s and
exits. Our reliable reader may match the new writer only after the sample arrived (discovery
is processed on its own thread), so it must get the sample re-sent before the writer leaves
(third_party/README.md, rustdds row 1). Here ONESHOTS fresh Python processes (this file run as
a script: a new interpreter and participant each, as the CLI is), AT_ONCE at a time, each
publish one ReferenceProfile `hold` with an offset of its own, alternating in sign; the
controller logs every profile it accepts, and every one of the offsets must be in its log.

Domain 61. Binaries as in test_user_tracking.py (FEED_BIN_DIR, else target/release).
"""
import os
import re
import subprocess
import sys
import time

import rclpy
from rclpy.qos import QoSProfile
from feed_msgs.msg import ReferenceProfile

from test_user_tracking import PAPER, binary

DOMAIN = 61
ONESHOTS = int(os.environ.get("FEED_ONESHOTS", "200"))
AT_ONCE = 8
MATCH_TIMEOUT_S = 30.0
ACCEPTED = re.compile(r"following reference profile hold \(.*offset (\S+) m,")


def offset_of(i):
    """Distinct for every process, alternating in sign, well inside the stroke [m]."""
    return (i + 1) * 1e-6 * (1 if i % 2 == 0 else -1)


def publish_once(i):
    """The body of one `ros2 topic pub --once feed/reference_profile ...` process."""
    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=DOMAIN)
    node = rclpy.create_node(f"oneshot_{i}", context=context)
    pub = node.create_publisher(ReferenceProfile, "feed/reference_profile", QoSProfile(depth=1))
    deadline = time.monotonic() + MATCH_TIMEOUT_S
    while pub.get_subscription_count() == 0:
        if time.monotonic() > deadline:
            return 2
        time.sleep(0.01)
    pub.publish(ReferenceProfile(waveform="hold", offset=offset_of(i)))
    time.sleep(0.1)
    # leave as the CLI does: node and context shut down, so the participant says goodbye
    node.destroy_node()
    rclpy.shutdown(context=context)
    return 0


def start_publisher(i):
    return subprocess.Popen([sys.executable, __file__, str(i)], env=dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN)))


def accepted_offsets(log_path):
    return [float(m.group(1)) for m in ACCEPTED.finditer(log_path.read_text(errors="replace"))]


def test_every_oneshot_publication_arrives(tmp_path):
    log_path = tmp_path / "feed_controller.log"
    with open(log_path, "w") as log:
        controller = subprocess.Popen(
            [binary("feed_controller"), "--ros-args", "--params-file", str(PAPER)],
            env=dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN)), stdout=log, stderr=subprocess.STDOUT)
    try:
        failed, running = [], []
        t0 = time.monotonic()

        def reap(block):
            for p in list(running):
                if p.poll() is None and not block:
                    continue
                try:
                    rc = p.wait(timeout=MATCH_TIMEOUT_S + 10)
                except subprocess.TimeoutExpired:
                    # It gives up matching after MATCH_TIMEOUT_S: a process still there 10 s
                    # later hangs inside rclpy (seen once in CI, in the peer's shutdown).
                    p.kill()
                    p.wait()
                    rc = "hung"
                if rc != 0:
                    failed.append((p.args[-1], rc))
                running.remove(p)

        for i in range(ONESHOTS):
            while len(running) >= AT_ONCE:
                reap(block=False)
                time.sleep(0.005)
            running.append(start_publisher(i))
        reap(block=True)
        # every publisher waited for the match and stayed 0.1 s: the controller had them by now,
        # but its log line may still be on its way to the file
        expected = sorted(offset_of(i) for i in range(ONESHOTS))
        deadline = time.monotonic() + 5.0
        while sorted(accepted_offsets(log_path)) != expected and time.monotonic() < deadline:
            time.sleep(0.1)
        got = accepted_offsets(log_path)
        missing = sorted(set(expected) - set(got))
        print(f"{ONESHOTS} one-shot publishers in {time.monotonic() - t0:.1f} s, {len(got)} received")
        assert not missing, f"{len(missing)} of {ONESHOTS} one-shot samples lost, offsets {missing[:10]}..."
        assert sorted(got) == expected, "a sample arrived twice or an unexpected one arrived"
        # A publisher that never matched (exit 2) fails the test. One that published (its sample is
        # in the log) and then crashed or hung inside rclpy's own shutdown (rclpy 9.1.2 / Fast DDS: about
        # one process in several hundred, SIGSEGV) is the peer's defect, reported but not ours.
        received = set(got)
        ours = [(i, rc) for i, rc in failed if rc == 2 or offset_of(int(i)) not in received]
        if failed:
            print(f"publisher processes that exited non-zero after their sample arrived: {failed}")
        assert not ours, f"publisher processes that did not match or failed: {ours}"
    finally:
        controller.terminate()
        controller.wait(timeout=20)


if __name__ == "__main__":
    status = publish_once(int(sys.argv[1]))
    sys.stdout.flush()
    # skip the interpreter's teardown: when the node and context were left to it, one process
    # in 200 died of SIGSEGV (rclpy 9.1.2 / Fast DDS); they are shut down explicitly above
    os._exit(status)
