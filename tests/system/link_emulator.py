#!/usr/bin/env python3
"""A lossy, delayed link between two network namespaces, in user space (what `tc netem delay D
loss L` does, for kernels built without sch_netem):

    link_emulator.py --ns-a NS_A --addr-a 10.231.0.1/24 --ns-b NS_B --addr-b 10.231.0.2/24 \
                     [--delay-ms 20] [--loss 0.02] [--seed 1] [--stats FILE]

Creates a TUN device in each namespace (address, link up), then forwards every IP packet that
one side sends to the other after a constant delay, dropping each with probability --loss
(independently, seeded: the same seed drops the same packet sequence). Runs until SIGTERM /
SIGINT; then writes {"forwarded", "dropped", "bytes_a_to_b", "bytes_b_to_a"} to --stats.
Prints "LINK UP" once both devices are configured.

SIGUSR1 cuts the link (every packet, also those in flight, is dropped and counted as
"cut_dropped") and prints "LINK CUT"; the next SIGUSR1 restores it ("LINK RESTORED"): the
robot and the workstation losing each other, e.g. out of WiFi range.
"""
import argparse
import ctypes
import fcntl
import heapq
import json
import os
import random
import select
import signal
import struct
import subprocess
import sys
import time

TUNSETIFF = 0x400454CA
IFF_TUN = 0x0001
IFF_NO_PI = 0x1000
CLONE_NEWNET = 0x40000000
LIBC = ctypes.CDLL("libc.so.6", use_errno=True)


def setns(name):
    fd = os.open(f"/run/netns/{name}", os.O_RDONLY)
    try:
        if LIBC.setns(fd, CLONE_NEWNET) != 0:
            raise OSError(ctypes.get_errno(), f"setns({name}) failed")
    finally:
        os.close(fd)


def make_tun(namespace, device, address):
    """Opens a TUN device inside `namespace` (the device lives in the netns current at TUNSETIFF)."""
    setns(namespace)
    fd = os.open("/dev/net/tun", os.O_RDWR | os.O_NONBLOCK)
    fcntl.ioctl(fd, TUNSETIFF, struct.pack("16sH", device.encode(), IFF_TUN | IFF_NO_PI))
    subprocess.run(["ip", "-n", namespace, "addr", "add", address, "dev", device], check=True)
    subprocess.run(["ip", "-n", namespace, "link", "set", device, "up"], check=True)
    return fd


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--ns-a", required=True)
    p.add_argument("--addr-a", required=True)
    p.add_argument("--ns-b", required=True)
    p.add_argument("--addr-b", required=True)
    p.add_argument("--delay-ms", type=float, default=20.0, help="one-way delay [ms]")
    p.add_argument("--loss", type=float, default=0.02, help="drop probability per packet, 0..1")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--stats", default="")
    args = p.parse_args()
    if not 0.0 <= args.loss < 1.0 or args.delay_ms < 0:
        print("link_emulator: --loss must be in [0, 1) and --delay-ms >= 0", file=sys.stderr)
        return 2
    original = os.open("/proc/self/ns/net", os.O_RDONLY)
    fd_a = make_tun(args.ns_a, "tlink_a", args.addr_a)
    fd_b = make_tun(args.ns_b, "tlink_b", args.addr_b)
    LIBC.setns(original, CLONE_NEWNET)
    rng = random.Random(args.seed)
    delay = args.delay_ms / 1000.0
    stats = {"forwarded": 0, "dropped": 0, "bytes_a_to_b": 0, "bytes_b_to_a": 0,
             "delay_ms": args.delay_ms, "loss": args.loss, "cuts": 0, "cut_dropped": 0,
             "cut_seconds": 0.0}
    queue = []  # (due time, sequence, destination fd, packet)
    sequence = 0
    stopping = []
    signal.signal(signal.SIGTERM, lambda *_: stopping.append(1))
    signal.signal(signal.SIGINT, lambda *_: stopping.append(1))
    toggles = []
    signal.signal(signal.SIGUSR1, lambda *_: toggles.append(1))
    cut_since = None  # time.monotonic() of the cut while the link is cut
    print("LINK UP", flush=True)
    while not stopping:
        while toggles:
            toggles.pop()
            if cut_since is None:
                cut_since = time.monotonic()
                stats["cuts"] += 1
                stats["cut_dropped"] += len(queue)
                queue.clear()
                print(f"LINK CUT at {time.time():.3f}", flush=True)
            else:
                stats["cut_seconds"] += time.monotonic() - cut_since
                cut_since = None
                print(f"LINK RESTORED at {time.time():.3f}", flush=True)
        timeout = max(0.0, queue[0][0] - time.monotonic()) if queue else 0.1
        try:
            readable, _, _ = select.select([fd_a, fd_b], [], [], min(timeout, 0.1))
        except InterruptedError:
            continue
        now = time.monotonic()
        for fd in readable:
            while True:
                try:
                    packet = os.read(fd, 65536)
                except BlockingIOError:
                    break
                if cut_since is not None:
                    stats["cut_dropped"] += 1
                    continue
                if rng.random() < args.loss:
                    stats["dropped"] += 1
                    continue
                to = fd_b if fd == fd_a else fd_a
                stats["bytes_a_to_b" if fd == fd_a else "bytes_b_to_a"] += len(packet)
                heapq.heappush(queue, (now + delay, sequence, to, packet))
                sequence += 1
        now = time.monotonic()
        while queue and queue[0][0] <= now:
            _, _, to, packet = heapq.heappop(queue)
            try:
                os.write(to, packet)
                stats["forwarded"] += 1
            except (BlockingIOError, OSError):
                stats["dropped"] += 1  # the device's queue is full: a real link drops too
    if args.stats:
        with open(args.stats, "w") as f:
            json.dump(stats, f)
    return 0


if __name__ == "__main__":
    sys.exit(main())
