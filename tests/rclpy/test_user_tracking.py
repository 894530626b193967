"""What a user writes against the feed axis: a plain rclpy script driving the real nodes.

feed_plant_sim (realtime, 1 kHz) and feed_controller (pole placement) run as the built executables;
this rclpy node (Kilted, Fast DDS, default QoS) then
  1. publishes the paper's experiment {waveform: sine, amplitude: 0.05, frequency: 2.0} on
     feed/reference_profile and checks the tracking error peak over a late 2 s window against
     feed_sim's offline run of the same setup (and the paper's ~4.8-5.4 mm, errata);
  2. streams std_msgs/Float64 setpoints on feed/setpoint and checks the axis follows them;
  3. switches `controller` to `mrac` with AsyncParameterClient and sees it on feed/controller_state;
  4. sends invalid values and gets successful=false with a reason, the old value kept.

Binaries: FEED_BIN_DIR, else <workspace>/target/release, else target/debug (build first:
`cargo build --release --workspace --all-targets`). Domain 14 is this file's own.
"""
import json
import os
import pathlib
import subprocess
import time

import pytest
import rclpy
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from feed_msgs.msg import ControllerState, ReferenceProfile
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

ROOT = pathlib.Path(__file__).resolve().parents[2]
DOMAIN = 14
TIMEOUT = 30.0
PAPER = ROOT / "launch_scripts" / "params" / "paper.yaml"


def binary(name):
    dirs = []
    if os.environ.get("FEED_BIN_DIR"):
        dirs.append(pathlib.Path(os.environ["FEED_BIN_DIR"]))
    dirs += [ROOT / "target" / "release", ROOT / "target" / "debug"]
    for d in dirs:
        if (d / name).is_file() and os.access(d / name, os.X_OK):
            return str(d / name)
    pytest.fail(f"executable {name} not found in {', '.join(map(str, dirs))}: build first with "
                "`cargo build --release --workspace --all-targets` (or set FEED_BIN_DIR)")


def start(name, tmp, *params):
    args = [binary(name), "--ros-args", "--params-file", str(PAPER)]
    for p in params:
        args += ["-p", p]
    log = open(tmp / f"{name}.log", "w")
    proc = subprocess.Popen(args, env=dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN)), stdout=log, stderr=subprocess.STDOUT)
    proc.log_path = tmp / f"{name}.log"
    return proc


def log_tail(proc, n=30):
    return "\n".join(proc.log_path.read_text(errors="replace").splitlines()[-n:])


@pytest.fixture(scope="module")
def axis(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("user_tracking")
    controller = start("feed_controller", tmp)
    plant = start("feed_plant_sim", tmp, "mode:=realtime", "rate_hz:=1000.0")
    yield controller, plant, tmp
    for p in (plant, controller):
        if p.poll() is None:
            p.terminate()
    for p in (plant, controller):
        try:
            p.wait(timeout=10)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


class User:
    """The user's rclpy node: publishers, recorded subscriptions, a parameter client."""

    def __init__(self, context):
        self.node = rclpy.create_node("feed_user", context=context)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self.states, self.joints = [], []
        self.node.create_subscription(ControllerState, "feed/controller_state", self.states.append, 1000)
        self.node.create_subscription(JointState, "feed/joint_states", self.joints.append, 100)
        self.profile_pub = self.node.create_publisher(ReferenceProfile, "feed/reference_profile", 10)
        self.setpoint_pub = self.node.create_publisher(Float64, "feed/setpoint", 10)
        self.params = AsyncParameterClient(self.node, "feed_controller")

    def parameter_services(self):
        """Waits for feed_controller's parameter services. Now and then (about 1 run in 10 here) Fast
        DDS never matches a client's endpoints with the RustDDS server's although discovery works;
        a fresh client matches at once, so after a while ask again with a new one."""
        for _ in range(3):
            if self.params.wait_for_services(timeout_sec=TIMEOUT / 3):
                return True
            self.params = AsyncParameterClient(self.node, "feed_controller")
        return False

    def spin_until(self, condition, what, timeout=TIMEOUT):
        deadline = time.monotonic() + timeout
        while not condition():
            assert time.monotonic() < deadline, f"timed out after {timeout} s waiting for {what}"
            self.executor.spin_once(timeout_sec=0.05)

    def spin_for(self, seconds):
        """Keeps receiving for `seconds` of wall time (the experiment runs meanwhile)."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.01)

    def wait(self, future, what):
        self.executor.spin_until_future_complete(future, timeout_sec=TIMEOUT)
        assert future.done(), f"{what}: no answer within {TIMEOUT} s"
        return future.result()

    def states_since(self, t0):
        return [s for s in self.states if stamp(s) >= t0]


def stamp(msg):
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


@pytest.fixture(scope="module")
def user(axis):
    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=DOMAIN)
    u = User(context)
    controller, plant, _ = axis
    try:
        u.spin_until(lambda: len(u.states) > 100 and len(u.joints) > 100, "the loop to run (controller_state, joint_states)")
    except AssertionError:
        pytest.fail(f"the loop does not run\n{log_tail(controller)}\n{log_tail(plant)}")
    yield u
    u.node.destroy_node()
    rclpy.shutdown(context=context)


def feed_sim_final_error(tmp, target):
    """|setpoint − position| at the end of a feed_sim run that ramps to `target` in 0.5 s and holds."""
    out = tmp / "feed_sim_ramp.json"
    subprocess.run([binary("feed_sim"), "--duration", "1.5", "--reference",
                    f"{{waveform: ramp, amplitude: {target}, duration: 0.5}}", "--summary", str(out)],
                   check=True, stdout=subprocess.DEVNULL)
    return abs(json.loads(out.read_text())["final"]["tracking_error_m"])


def feed_sim_summary(tmp, seconds):
    out = tmp / "feed_sim.json"
    subprocess.run([binary("feed_sim"), "--duration", str(seconds), "--reference",
                    "{waveform: sine, amplitude: 0.05, frequency: 2.0}", "--summary", str(out)],
                   check=True, stdout=subprocess.DEVNULL)
    return json.loads(out.read_text())


def feed_sim_peak(tmp, seconds):
    return feed_sim_summary(tmp, seconds)["tracking_error_m"]["peak_last_2s"]


def feed_sim_rms(tmp, seconds):
    return feed_sim_summary(tmp, seconds)["tracking_error_m"]["rms_last_2s"]


def test_tracks_the_paper_sine_like_feed_sim(axis, user):
    _, _, tmp = axis
    user.spin_until(lambda: user.profile_pub.get_subscription_count() > 0, "the controller's reference_profile subscription")
    msg = ReferenceProfile()
    msg.waveform, msg.amplitude, msg.frequency = "sine", 0.05, 2.0
    user.profile_pub.publish(msg)
    # the profile starts when the controller receives it: find the first state that follows it
    user.spin_until(lambda: any(abs(s.reference) > 1e-3 for s in user.states), "the reference to move")
    t0 = min(stamp(s) for s in user.states if abs(s.reference) > 1e-3)
    # A Python subscriber on a 2-core machine does not take all 1000 states/s (keep-last history
    # overwrites; 350 of 2000 were seen): what matters is that no stretch of the judged window is
    # missing. With a sample at least every 20 ms the peak of the 2 Hz error is found to within
    # 1 - cos(2π·2 Hz·10 ms) = 0.8 %. When this process is descheduled long enough for its socket
    # buffer to overflow (a 107 ms hole once in CI), the window moves on by whole periods of the sine
    # (the loop is periodic from 4 s on) to the first one without a hole.
    for n in range(20):
        start = t0 + 4.0 + 0.5 * n
        user.spin_until(lambda: any(stamp(s) >= start + 2.0 for s in user.states[-50:]), f"{start - t0 + 2.0:.1f} s of the sine", timeout=60)
        window = [s for s in user.states if start <= stamp(s) <= start + 2.0]
        gaps = [stamp(b) - stamp(a) for a, b in zip(window, window[1:])]
        if len(window) > 100 and max(gaps) < 0.02:
            break
        print(f"[{start - t0:.1f}, {start - t0 + 2.0:.1f}] s after the start: {len(window)} states, a {max(gaps, default=2.0) * 1e3:.1f} ms hole; the next period")
    assert len(window) > 100, f"only {len(window)} states in the 2 s window"
    assert max(gaps) < 0.02, f"a {max(gaps) * 1e3:.1f} ms hole in the received states, in every window of 20"
    peak = max(abs(s.tracking_error) for s in window)
    sim = feed_sim_peak(tmp, 6.0)
    print(f"tracking error peak over [{start - t0:.1f}, {start - t0 + 2.0:.1f}] s: DDS {peak * 1e3:.3f} mm, feed_sim {sim * 1e3:.3f} mm")
    # Judged by the RMS (one descheduled moment on a 2-core machine can spike the peak): within 25 % of
    # feed_sim's here, where this Python process, busy taking 2 kHz of messages, shares the two cores
    # with the loop (the Rust system test realtime_tracks_like_feed_sim holds the 10 % bar without it);
    # the peak within a factor of two. (Lowering this process's priority starved Fast DDS's discovery
    # of the parameter services in later tests: not done.)
    rms = (sum(s.tracking_error ** 2 for s in window) / len(window)) ** 0.5
    sim_rms = feed_sim_rms(tmp, 6.0)
    print(f"tracking error RMS over [{start - t0:.1f}, {start - t0 + 2.0:.1f}] s: DDS {rms * 1e3:.3f} mm, feed_sim {sim_rms * 1e3:.3f} mm")
    assert 4e-3 < sim < 6e-3, f"feed_sim's peak {sim * 1e3:.3f} mm is not the paper's ~5 mm"
    assert abs(rms / sim_rms - 1.0) < 0.25, f"DDS RMS {rms} m vs feed_sim {sim_rms} m"
    assert peak < 2 * sim, f"DDS peak {peak} m vs feed_sim {sim} m"
    assert all(s.controller == "pole_placement" for s in window)
    assert all(abs(s.tracking_error - (s.reference - s.position)) < 1e-12 for s in window)


def test_follows_streamed_setpoints(axis, user):
    user.spin_until(lambda: user.setpoint_pub.get_subscription_count() > 0, "the controller's setpoint subscription")
    y0 = user.joints[-1].position[0]
    target = 0.02
    # a 0.5 s ramp from where the axis is to 20 mm, streamed at 100 Hz, then 1 s holding it
    n = 50
    for i in range(1, n + 1):
        user.setpoint_pub.publish(Float64(data=y0 + (target - y0) * i / n))
        user.spin_for(0.01)
    for _ in range(100):
        user.setpoint_pub.publish(Float64(data=target))
        user.spin_for(0.01)
    t_end = stamp(user.states[-1])
    user.spin_until(lambda: stamp(user.states[-1]) > t_end + 0.1, "states after the hold")
    late = [s for s in user.states if stamp(s) > t_end - 0.2]
    assert late and all(abs(s.reference - target) < 1e-12 for s in late), "the setpoint did not replace the profile"
    positions = [j.position[0] for j in user.joints[-100:]]
    worst = max(abs(p - target) for p in positions)
    # Pole placement has no integral action and its observer knows no friction: the axis sticks
    # short of a setpoint (≈ 0.58 mm with the default 0.2 V + 0.1 V friction; feed_sim shows the same).
    # So the check is against feed_sim's own steady error for a ramp to the same setpoint.
    expected = feed_sim_final_error(axis[2], target)
    print(f"setpoint {target * 1e3:.1f} mm: last 100 samples within {worst * 1e3:.4f} mm (feed_sim: {expected * 1e3:.4f} mm)")
    assert worst < expected + 0.2e-3, f"the axis is {worst * 1e3:.3f} mm from the streamed setpoint, feed_sim {expected * 1e3:.3f} mm"
    assert all(abs(p - positions[-1]) < 2e-6 for p in positions), "the axis does not hold still at the setpoint"


def test_switch_to_mrac_with_the_parameter_client(user):
    assert user.parameter_services(), "feed_controller's parameter services not found"
    r = user.wait(user.params.set_parameters([Parameter("controller", value="mrac")]), "set controller").results[0]
    assert r.successful, r.reason
    n = len(user.states)
    user.spin_until(lambda: len(user.states) > n + 200, "200 states after the switch")
    assert user.states[-1].controller == "mrac"
    values = user.wait(user.params.get_parameters(["controller"]), "get controller").values
    assert values[0].string_value == "mrac"


def test_invalid_value_is_refused_with_a_reason(user):
    assert user.parameter_services(), "feed_controller's parameter services not found"
    for param in [Parameter("controller", value="pid"), Parameter("rate_hz", value=-1.0),
                  Parameter("command_limit_v", value="fast")]:
        r = user.wait(user.params.set_parameters([param]), f"set {param.name}").results[0]
        assert not r.successful, f"{param.name} = {param.value!r} was accepted"
        assert r.reason.strip(), f"{param.name} = {param.value!r} refused without a reason"
        print(f"{param.name} = {param.value!r} refused: {r.reason}")
    values = user.wait(user.params.get_parameters(["controller", "rate_hz", "command_limit_v"]), "get").values
    assert (values[0].string_value, values[1].double_value, values[2].double_value) == ("mrac", 1000.0, 10.0)
