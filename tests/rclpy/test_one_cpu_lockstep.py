"""The README's one-CPU setup against real rclpy: feed_plant_sim in lockstep with
ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and cpu_affinity:=0, and an rclpy controller
(echo_controller.py, Fast DDS) in the same range on the same CPU. Every sample must be answered
by its stamp: the plant reads feed/command best-effort, rclpy publishes it with its default
reliable QoS, and Fast DDS on loopback must find RustDDS on loopback.

Domain 16. Binaries as in test_user_tracking.py (FEED_BIN_DIR, else target/release).
"""
import json
import os
import pathlib
import subprocess
import sys

from test_user_tracking import PAPER, binary

HERE = pathlib.Path(__file__).resolve().parent
DOMAIN = 16
STEPS = 2000


def test_lockstep_with_rclpy_on_one_cpu_and_localhost(tmp_path):
    env = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    echo_log = open(tmp_path / "echo.log", "w")
    echo = subprocess.Popen([sys.executable, str(HERE / "echo_controller.py")], env=env, stdout=echo_log,
                            stderr=subprocess.STDOUT, preexec_fn=lambda: os.sched_setaffinity(0, {0}))
    stats = tmp_path / "stats.json"
    try:
        plant = subprocess.run(
            [binary("feed_plant_sim"), "--ros-args", "--params-file", str(PAPER), "-p", "mode:=lockstep",
             "-p", f"duration_s:={STEPS / 1000}", "-p", f"stats_file:={stats}", "-p", "cpu_affinity:=0"],
            env=env, capture_output=True, text=True, timeout=120)
    finally:
        echo.terminate()
        echo.wait(timeout=20)
    log = plant.stderr + plant.stdout
    assert plant.returncode == 0, log[-3000:]
    assert "discovery range LOCALHOST" in log and "pinned to CPU 0" in log, log[-3000:]
    s = json.loads(stats.read_text())
    assert s["cycles"] == STEPS, s
    assert s["commands_received"] >= STEPS, s
    assert s["refused_commands"] == 0, s
    print(f"one CPU + LOCALHOST with rclpy: {s['steps_per_s']:.0f} steps/s, "
          f"round trip p50 {s['latency_s']['p50'] * 1e6:.0f} us, p99 {s['latency_s']['p99'] * 1e6:.0f} us")
