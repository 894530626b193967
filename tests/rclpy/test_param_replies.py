"""`ros2 param get` against feed_controller while our discovery lags: every call is answered.

A client calls as soon as it has matched our request reader and response writer. Our discovery,
on a loaded machine, may learn of the client's response reader only later, and a reply written
before our response writer matched that reader is never delivered (the topic is Volatile): the
client waits forever. The parameter task and the drill action's goal reply now wait for the
match before they reply (`feed_ros::replies`; third_party/README.md, the ros2-client row on lost
service replies).

CLIENTS fresh rclpy processes (a new interpreter and participant each, as the CLI is), AT_ONCE at
a time, each wait for the service, call get_parameters once and must get the answer within
ANSWER_TIMEOUT_S, with the controller's discovery thread starved as in test_oneshot_publish.py
(SCHED_IDLE on a CPU that a busy process takes half of). Before the change 11-13 of 40 calls went
unanswered.

The drill action's goal reply waits the same way, but is not asserted here: 40 fresh rclpy
send_goal_async calls (no plant, so each goal is refused) went 2 of 40 unanswered without the wait
and 0 and 1 of 40 with it, in one run each. The request itself is a one-shot sample of a fresh
participant, the path on which test_oneshot_publish.py still lost 1 of 80 once; which of the two
was lost is not known yet.

Domain 63. Binaries as in test_user_tracking.py (FEED_BIN_DIR, else target/release).
"""
import os
import subprocess
import sys
import time

import rclpy
import rclpy.executors
from rcl_interfaces.srv import GetParameters

from test_oneshot_publish import controller_running

DOMAIN = 63
CLIENTS = int(os.environ.get("FEED_PARAM_CLIENTS", "40"))
AT_ONCE = 8
MATCH_TIMEOUT_S = 30.0
ANSWER_TIMEOUT_S = 10.0


def get_once(i):
    """The body of one `ros2 param get /feed_controller controller` process: 0 when answered
    with the right value, 2 when the service never appeared, 3 when no answer came."""
    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=DOMAIN)
    node = rclpy.create_node(f"param_get_{i}", context=context)
    client = node.create_client(GetParameters, "/feed_controller/get_parameters")
    if not client.wait_for_service(timeout_sec=MATCH_TIMEOUT_S):
        return 2
    future = client.call_async(GetParameters.Request(names=["controller"]))
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(node)
    deadline = time.monotonic() + ANSWER_TIMEOUT_S
    while not future.done() and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    answered = future.done() and future.result().values[0].string_value == "pole_placement"
    node.destroy_node()
    rclpy.shutdown(context=context)
    return 0 if answered else 3


def test_parameter_replies_reach_clients_while_our_discovery_lags(tmp_path):
    with controller_running(tmp_path / "feed_controller.log", DOMAIN, lagging_discovery=True):
        codes, running = {}, []

        def reap(block):
            for p in list(running):
                if p.poll() is None and not block:
                    continue
                try:
                    rc = p.wait(timeout=MATCH_TIMEOUT_S + ANSWER_TIMEOUT_S + 10)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait()
                    rc = "hung"
                codes[int(p.args[2])] = rc
                running.remove(p)

        for i in range(CLIENTS):
            while len(running) >= AT_ONCE:
                reap(block=False)
                time.sleep(0.005)
            running.append(subprocess.Popen([sys.executable, __file__, str(i)], env=dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN))))
        reap(block=True)
        unanswered = sorted(i for i, rc in codes.items() if rc == 3)
        never_found = sorted(i for i, rc in codes.items() if rc == 2)
        # One that crashed or hung inside rclpy (9.1.2 / Fast DDS: about one process in several
        # hundred, seen in CI) is the peer's defect: reported, not counted against us.
        other = sorted((i, rc) for i, rc in codes.items() if rc not in (0, 2, 3))
        print(f"{CLIENTS} get_parameters clients: {sum(rc == 0 for rc in codes.values())} answered; other exits {other}")
        assert not never_found, f"clients that never found the server: {never_found}"
        assert not unanswered, f"{len(unanswered)} of {CLIENTS} get_parameters calls unanswered within {ANSWER_TIMEOUT_S} s: {unanswered}"
        assert len(other) <= 1, f"too many rclpy processes failed: {other}"


if __name__ == "__main__":
    status = get_once(int(sys.argv[1]))
    sys.stdout.flush()
    # skip the interpreter's teardown (see test_oneshot_publish.py)
    os._exit(status)
