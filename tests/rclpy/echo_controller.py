#!/usr/bin/env python3
"""A minimal rclpy controller for the lockstep latency benchmark (tests/system/benches/dds_lockstep.rs).

It takes feed_controller's place: subscribes feed/joint_states, and for each sample publishes a
feed_msgs/DriveCommand on feed/command with the SAME header stamp (so the lockstep plant steps) and a
P-law voltage u = kp * (setpoint - y), clamped to +-limit. rclpy's default QoS (reliable, keep last
10, volatile) on both topics, as any user script would have.

Usage: echo_controller.py [--kp V_PER_M] [--setpoint M] [--limit V]; ROS_DOMAIN_ID selects the domain.
Needs the Python environment of tests/setup_python.sh (`source build/env.sh`). Exits 0 on SIGINT/SIGTERM.
"""
import argparse
import sys

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from feed_msgs.msg import DriveCommand
from sensor_msgs.msg import JointState


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--kp", type=float, default=200.0, help="proportional gain [V/m] (default 200 = 0.2 V/mm)")
    ap.add_argument("--setpoint", type=float, default=0.01, help="position setpoint [m] (default 0.01)")
    ap.add_argument("--limit", type=float, default=10.0, help="command saturation [V] (default 10)")
    args = ap.parse_args()

    # rclpy's own handlers (SIGINT and SIGTERM) wake the executor's wait set; a Python handler would
    # only run once a sample arrived, so after the plant had gone the echo never left.
    rclpy.init(signal_handler_options=rclpy.signals.SignalHandlerOptions.ALL)
    node = rclpy.create_node("echo_controller")
    pub = node.create_publisher(DriveCommand, "feed/command", 10)
    answered = [0]

    def on_sample(msg):
        y = msg.position[0] if msg.position else 0.0
        u = max(-args.limit, min(args.limit, args.kp * (args.setpoint - y)))
        cmd = DriveCommand()
        cmd.header.stamp = msg.header.stamp
        cmd.header.frame_id = msg.header.frame_id
        cmd.voltage = u
        pub.publish(cmd)
        answered[0] += 1

    node.create_subscription(JointState, "feed/joint_states", on_sample, 10)
    executor = SingleThreadedExecutor()
    executor.add_node(node)

    print("echo_controller ready", flush=True)
    try:
        executor.spin()
    except (ExternalShutdownException, KeyboardInterrupt):
        pass
    finally:
        print(f"echo_controller: answered {answered[0]} samples", flush=True)
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
