#!/usr/bin/env python3
"""A user-space network impairment relay between two TUN interfaces (this kernel has no netem).

    netrelay.py --tun-a fa0 --tun-b fb0 [--loss 0.05] [--delay-ms 2] [--jitter-ms 1] [--seed 1]
                [--stats FILE]

Creates two TUN devices (IFF_TUN | IFF_NO_PI, raw IP packets) in the current network namespace;
the caller moves each into its own namespace (`ip link set fa0 netns A`) and addresses them as
one point-to-point subnet. Every packet read from one is written to the other (both directions,
multicast included, so DDS discovery works) after:
  - loss: dropped with probability --loss;
  - delay: held --delay-ms, plus a uniform jitter in [-jitter, +jitter] ms (so 2 +- 1 ms is
    --delay-ms 2 --jitter-ms 1); with jitter, packets overtake each other: reordering as a
    shared network gives it.
The decisions come from one random.Random(seed) in packet order: the same packets get the same
fate run after run (timing itself is real time). SIGTERM/SIGINT end it; --stats gets a JSON
line of counters (packets per direction, dropped, delayed, reordered).
"""

import argparse
import fcntl
import heapq
import json
import os
import random
import select
import signal
import struct
import sys
import time

TUNSETIFF = 0x400454CA
IFF_TUN = 0x0001
IFF_NO_PI = 0x1000


def open_tun(name):
    fd = os.open("/dev/net/tun", os.O_RDWR | os.O_NONBLOCK)
    fcntl.ioctl(fd, TUNSETIFF, struct.pack("16sH", name.encode(), IFF_TUN | IFF_NO_PI))
    return fd


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--tun-a", required=True)
    ap.add_argument("--tun-b", required=True)
    ap.add_argument("--loss", type=float, default=0.0)
    ap.add_argument("--delay-ms", type=float, default=0.0)
    ap.add_argument("--jitter-ms", type=float, default=0.0)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--stats", default="")
    ap.add_argument("--ready", default="", help="file created once both devices exist")
    a = ap.parse_args()
    if not (0.0 <= a.loss < 1.0) or a.delay_ms < 0 or a.jitter_ms < 0 or a.jitter_ms > a.delay_ms:
        sys.exit("netrelay: need 0 <= loss < 1 and 0 <= jitter <= delay")

    fds = {"a": open_tun(a.tun_a), "b": open_tun(a.tun_b)}
    other = {"a": "b", "b": "a"}
    by_fd = {fd: side for side, fd in fds.items()}
    rng = random.Random(a.seed)
    stats = {"a_to_b": 0, "b_to_a": 0, "dropped": 0, "reordered": 0, "write_errors": 0}
    last_due = {"a": 0.0, "b": 0.0}
    queue = []  # (due, seq, destination side, packet)
    seq = 0
    running = True

    def stop(*_):
        nonlocal running
        running = False

    signal.signal(signal.SIGTERM, stop)
    signal.signal(signal.SIGINT, stop)
    if a.ready:
        open(a.ready, "w").close()
    while running:
        now = time.monotonic()
        while queue and queue[0][0] <= now:
            _, _, dest, pkt = heapq.heappop(queue)
            try:
                os.write(fds[dest], pkt)
            except OSError:
                stats["write_errors"] += 1  # the device is down (link-down tests), or not up yet
        timeout = max(0.0, queue[0][0] - now) if queue else 0.05
        try:
            ready, _, _ = select.select(list(by_fd), [], [], timeout)
        except InterruptedError:
            continue
        for fd in ready:
            src = by_fd[fd]
            while True:
                try:
                    pkt = os.read(fd, 65536)
                except (BlockingIOError, OSError):
                    break
                dest = other[src]
                stats["a_to_b" if src == "a" else "b_to_a"] += 1
                # Both draws every packet, so a packet's fate depends only on its place in the stream.
                lose = rng.random() < a.loss
                jitter = rng.uniform(-a.jitter_ms, a.jitter_ms) if a.jitter_ms > 0 else 0.0
                if lose:
                    stats["dropped"] += 1
                    continue
                due = time.monotonic() + (a.delay_ms + jitter) * 1e-3
                if due < last_due[dest]:
                    stats["reordered"] += 1
                last_due[dest] = max(last_due[dest], due)
                seq += 1
                heapq.heappush(queue, (due, seq, dest, pkt))
    if a.stats:
        with open(a.stats, "w") as f:
            f.write(json.dumps(stats) + "\n")


if __name__ == "__main__":
    main()
