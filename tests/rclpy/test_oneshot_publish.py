"""`ros2 topic pub --once` against the running feed_controller: no one-shot sample may be lost.

The verb waits until its writer has matched one subscription, publishes once, stays 0.1 s and
exits. Our reliable reader may match the new writer only after the sample arrived (discovery
is processed on its own thread), so it must get the sample re-sent before the writer leaves
(third_party/README.md, rustdds row 1). Here ONESHOTS fresh Python processes (this file run as
a script: a new interpreter and participant each, as the CLI is), AT_ONCE at a time, each
publish one ReferenceProfile `hold` with an offset of its own, alternating in sign; the
controller logs every profile it accepts, and every one of the offsets must be in its log.

The second test repeats it with our discovery thread made to lag seconds behind (SCHED_IDLE on
a CPU that a busy process takes half of): the writer is then matched after its sample arrived,
and often after its participant said goodbye (third_party/README.md, rustdds rows 2 and 3).

Domain 61. Binaries as in test_user_tracking.py (FEED_BIN_DIR, else target/release).
"""
import contextlib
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
LAGGING_ONESHOTS = int(os.environ.get("FEED_LAGGING_ONESHOTS", "80"))
AT_ONCE = 8
MATCH_TIMEOUT_S = 30.0
ACCEPTED = re.compile(r"following reference profile hold \(.*offset (\S+) m,")


def offset_of(i):
    """Distinct for every process, alternating in sign, well inside the stroke [m]."""
    return (i + 1) * 1e-6 * (1 if i % 2 == 0 else -1)


def publish_once(i, published_dir):
    """The body of one `ros2 topic pub --once feed/reference_profile ...` process. It leaves a
    file named i in published_dir once its sample is handed to rclpy."""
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
    open(os.path.join(published_dir, str(i)), "w").close()
    time.sleep(0.1)
    # leave as the CLI does: node and context shut down, so the participant says goodbye
    node.destroy_node()
    rclpy.shutdown(context=context)
    return 0


def start_publisher(i, published_dir):
    return subprocess.Popen([sys.executable, __file__, str(i), str(published_dir)],
                            env=dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN)))


def accepted_offsets(log_path):
    return [float(m.group(1)) for m in ACCEPTED.finditer(log_path.read_text(errors="replace"))]


def discovery_thread(pid, timeout_s=10.0):
    """The thread id of RustDDS's discovery thread in process `pid` (named "RustDDS discove")."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        for task in os.listdir(f"/proc/{pid}/task"):
            try:
                with open(f"/proc/{pid}/task/{task}/comm") as f:
                    if f.read().strip() == "RustDDS discove":
                        return int(task)
            except FileNotFoundError:
                pass
        time.sleep(0.05)
    raise AssertionError("the controller has no RustDDS discovery thread")


def starve_in_bursts(on_s, off_s):
    """Body of a process that keeps CPU 0 busy for on_s, then leaves it free for off_s, forever."""
    os.sched_setaffinity(0, {0})
    while True:
        end = time.monotonic() + on_s
        while time.monotonic() < end:
            pass
        time.sleep(off_s)


def start_controller(log_path, domain):
    """feed_controller with the paper's design on `domain`, its output to `log_path`."""
    with open(log_path, "w") as log:
        return subprocess.Popen(
            [binary("feed_controller"), "--ros-args", "--params-file", str(PAPER)],
            env=dict(os.environ, ROS_DOMAIN_ID=str(domain)), stdout=log, stderr=subprocess.STDOUT)


def starve_discovery(pid):
    """Makes the discovery thread of process `pid` fall behind, as on a loaded cell PC: it runs
    SCHED_IDLE on CPU 0, where a busy process takes 0.3 s of every 0.6 s. It then learns of a new
    peer's endpoints seconds late. Returns the busy process (kill it after)."""
    tid = discovery_thread(pid)
    os.sched_setaffinity(tid, {0})
    os.sched_setscheduler(tid, os.SCHED_IDLE, os.sched_param(0))
    return subprocess.Popen([sys.executable, os.path.abspath(__file__), "--starve"])


@contextlib.contextmanager
def controller_running(log_path, domain, lagging_discovery):
    """feed_controller (see start_controller) for the `with` block, its discovery starved if
    `lagging_discovery`; stopped after."""
    controller = start_controller(log_path, domain)
    hog = None
    try:
        if lagging_discovery:
            hog = starve_discovery(controller.pid)
        yield controller
    finally:
        if hog is not None:
            hog.kill()
            hog.wait()
        controller.terminate()
        controller.wait(timeout=20)


def run_oneshots(tmp_path, count, lagging_discovery=False):
    log_path = tmp_path / "feed_controller.log"
    published_dir = tmp_path / "published"
    published_dir.mkdir()
    # With lagging discovery a publisher's sample arrives before we know the publisher, often
    # after it left.
    with controller_running(log_path, DOMAIN, lagging_discovery):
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
                    failed.append((int(p.args[2]), rc))
                running.remove(p)

        for i in range(count):
            while len(running) >= AT_ONCE:
                reap(block=False)
                time.sleep(0.005)
            running.append(start_publisher(i, published_dir))
        reap(block=True)
        # A publisher that never matched (exit 2) fails the test. One that hung or crashed inside
        # rclpy (9.1.2 / Fast DDS: about one process in several hundred, SIGSEGV or a hang in its
        # shutdown, seen in CI) is the peer's defect: reported, and if that happened before its
        # publish, there is no sample to wait for.
        unmatched = [i for i, rc in failed if rc == 2]
        assert not unmatched, f"publishers that never matched the controller's subscription: {unmatched}"
        published = sorted(int(f.name) for f in published_dir.iterdir())
        peer_failed = [(i, rc) for i, rc in failed if i not in published]
        if failed:
            print(f"publisher processes that exited non-zero: {failed}; before publishing: {peer_failed}")
        assert len(peer_failed) <= max(1, count // 100), f"too many rclpy processes failed: {peer_failed}"
        # every publisher waited for the match and stayed 0.1 s: the controller had them by now,
        # but its log line may still be on its way to the file
        expected = sorted(offset_of(i) for i in published)
        deadline = time.monotonic() + 5.0
        while sorted(accepted_offsets(log_path)) != expected and time.monotonic() < deadline:
            time.sleep(0.1)
        got = accepted_offsets(log_path)
        missing = sorted(set(expected) - set(got))
        print(f"{count} one-shot publishers in {time.monotonic() - t0:.1f} s, {len(published)} published, {len(got)} received")
        assert not missing, f"{len(missing)} of {len(published)} published one-shot samples lost, offsets {missing[:10]}..."
        assert len(got) == len(set(got)), "a sample arrived twice"
        assert set(got) <= {offset_of(i) for i in range(count)}, "an unexpected sample arrived"


def test_every_oneshot_publication_arrives(tmp_path):
    run_oneshots(tmp_path, ONESHOTS)


def test_oneshot_publications_arrive_while_our_discovery_lags(tmp_path):
    """Without the third row's two changes, 4 of 80 were lost in each of two runs (7-13 of 200)."""
    run_oneshots(tmp_path, LAGGING_ONESHOTS, lagging_discovery=True)


if __name__ == "__main__":
    if sys.argv[1] == "--starve":
        starve_in_bursts(0.3, 0.3)
    status = publish_once(int(sys.argv[1]), sys.argv[2])
    sys.stdout.flush()
    # skip the interpreter's teardown: when the node and context were left to it, one process
    # in 200 died of SIGSEGV (rclpy 9.1.2 / Fast DDS); they are shut down explicitly above
    os._exit(status)
