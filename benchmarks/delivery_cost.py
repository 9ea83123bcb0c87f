"""CPU per message of a publisher and a subscriber process: message objects against serialised bytes.

    source scripts/env.sh
    flock /tmp/soft_quad_cpu.lock python benchmarks/delivery_cost.py [--rate 500] [--seconds 8]

One publisher process sends nav_msgs/Odometry (the sim's odom) to one
subscriber process over DDS on localhost, at ``--rate`` messages per second,
either one at a time or in bursts of five (the sim's state messages held for
``/clock``), either as a message object or as CDR bytes (``raw``: the sim's
templates, ``soft_quad_core.cdr``); the subscriber spins rclpy's
EventsExecutor and takes either message objects or the bytes (``raw=True``,
reading the pose with ``soft_quad_core.cdr.read_stamped_f64``, as the
energy monitor and the gait generator do). Printed: CPU time per message in
each process (``getrusage``, start-up excluded), with Fast DDS's synchronous
publication as in the graph. ROS_DOMAIN_ID defaults to 39, discovery to
localhost.
"""
from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import time

TOPIC = "delivery_cost_odom"


def _cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def subscriber(raw: bool, seconds: float) -> None:
    import rclpy
    from nav_msgs.msg import Odometry

    from soft_quad_core.cdr import read_stamped_f64
    from soft_quad_core.rosnode import make_executor

    rclpy.init()
    node = rclpy.create_node(f"delivery_cost_sub_{os.getpid()}")
    state = {"n": 0, "cpu0": None, "x": 0.0}

    def cb(m):
        if state["cpu0"] is None:
            state["cpu0"] = _cpu()
        state["n"] += 1
        if raw:
            state["x"] += read_stamped_f64(m, 7, strings_after_header=1)[1][0]
        else:
            state["x"] += m.pose.pose.position.x

    node.create_subscription(Odometry, TOPIC, cb, 1000, raw=raw)
    ex = make_executor(node.context)
    ex.add_node(node)
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        ex.spin_once(timeout_sec=0.1)
    n = max(state["n"] - 1, 1)
    print(f"{(_cpu() - (state['cpu0'] or _cpu())) / n * 1e6:.0f}", flush=True)


def publisher(raw: bool, rate: float, burst: int, seconds: float) -> float:
    import rclpy
    from nav_msgs.msg import Odometry

    from soft_quad_core.cdr import CdrTemplate

    rclpy.init()
    node = rclpy.create_node("delivery_cost_pub")
    pub = node.create_publisher(Odometry, TOPIC, 1000)
    m = Odometry()
    m.header.frame_id, m.child_frame_id = "odom", "base_link"
    tm = Odometry()
    tm.header.frame_id, tm.child_frame_id = "odom", "base_link"
    t = CdrTemplate(tm, ["pose.pose.position.x", "pose.pose.position.y", "pose.pose.position.z"])
    end = time.monotonic() + 20
    while pub.get_subscription_count() < 1 and time.monotonic() < end:
        time.sleep(0.05)
    time.sleep(1.0)
    n = int(rate * seconds) // burst * burst
    cpu0, t0 = _cpu(), time.monotonic()
    for k in range(0, n, burst):
        for j in range(burst):
            if raw:
                pub.publish(t.serialize((k + j) * 1000, [0.001 * (k + j), 0.0, 0.1]))
            else:
                m.header.stamp.nanosec = (k + j) * 1000
                m.pose.pose.position.x = 0.001 * (k + j)
                pub.publish(m)
        dt = t0 + (k + burst) / rate - time.monotonic()
        if dt > 0:
            time.sleep(dt)
    cost = (_cpu() - cpu0) / n * 1e6
    time.sleep(1.0)
    node.destroy_node()
    rclpy.shutdown()
    return cost


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rate", type=float, default=500.0, help="messages per second")
    ap.add_argument("--seconds", type=float, default=8.0, help="publishing time per case [s]")
    ap.add_argument("--role", choices=("sub", "pub"), help=argparse.SUPPRESS)
    ap.add_argument("--raw", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--burst", type=int, default=1, help=argparse.SUPPRESS)
    args = ap.parse_args()
    os.environ.setdefault("ROS_DOMAIN_ID", "39")
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    os.environ.setdefault("RMW_FASTRTPS_PUBLICATION_MODE", "SYNCHRONOUS")
    if args.role == "sub":
        subscriber(args.raw, args.seconds + 14)
        return 0
    if args.role == "pub":
        print(f"{publisher(args.raw, args.rate, args.burst, args.seconds):.0f}", flush=True)
        return 0
    print(f"delivery_cost: nav_msgs/Odometry, {args.rate:g} messages/s, one publisher and one subscriber "
          f"process (load average {os.getloadavg()[0]:.1f}; 2 cores)")
    print(f"  {'messages':10s} {'sent':14s} {'publisher [us]':>15s} {'subscriber [us]':>16s}")
    me = [sys.executable, __file__, "--rate", str(args.rate), "--seconds", str(args.seconds)]
    for raw in (False, True):
        for burst in (1, 5):
            flag = ["--raw"] if raw else []
            sub = subprocess.Popen(me + ["--role", "sub"] + flag, stdout=subprocess.PIPE, text=True)
            pub = subprocess.run(me + ["--role", "pub", "--burst", str(burst)] + flag, capture_output=True,
                                 text=True)
            out, _ = sub.communicate(timeout=120)
            kind = "CDR bytes" if raw else "objects"
            how = "one at a time" if burst == 1 else f"bursts of {burst}"
            print(f"  {kind:10s} {how:14s} {pub.stdout.strip():>15s} {out.strip():>16s}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
