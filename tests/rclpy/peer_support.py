"""What the rclpy tests share: a probe node on its own context, waiting on a future, stopping
the node processes a test started."""

import subprocess

import rclpy


def probe_node(name, domain):
    """A generator for a module fixture: an rclpy node on a context of its own in `domain`, with its
    executor as `node.test_executor`; shut down when the fixture ends."""
    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=domain)
    node = rclpy.create_node(name, context=context)
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(node)
    node.test_executor = executor
    yield node
    node.destroy_node()
    rclpy.shutdown(context=context)


def wait_future(node, future, what, timeout):
    """Spins `node` until `future` is done; fails the test naming `what` after `timeout` s."""
    node.test_executor.spin_until_future_complete(future, timeout_sec=timeout)
    assert future.done(), f"{what}: no answer within {timeout} s"
    return future.result()


def stop(*procs, timeout=10):
    """SIGTERM to every process still running, then wait; SIGKILL whatever has not left in time."""
    for p in procs:
        if p.poll() is None:
            p.terminate()
    for p in procs:
        try:
            p.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()
