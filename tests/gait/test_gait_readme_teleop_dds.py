"""The README's teleop example session, run as written: sim and gait_generator started with the
README's command lines, gait_teleop_keyboard on a pseudo-terminal given the keys of the README's
comments, every figure those comments show found in the teleop's window, and the robot measured
on odom walking the commanded speed and radius (the issue's tolerances: speed within 20 %, yaw
rate within 30 % and of the commanded sign).

Only the README's ``export ROS_DOMAIN_ID=42`` is replaced by the test's own domain.
"""
import math
import os
import pty
import re
import shlex
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

import sqtest

pytestmark = [pytest.mark.ros, pytest.mark.slow]

REPO = Path(__file__).resolve().parents[2]


def readme_session():
    """(command lines, comment lines) of the README's Teleop example block."""
    text = (REPO / "README.md").read_text()
    section = text.split("\n## Teleop\n", 1)[1].split("\n## ", 1)[0]
    block = next(b for b in re.findall(r"```bash\n(.*?)```", section, re.S) if "gait_teleop_keyboard" in b)
    block = block.replace("\\\n", " ")
    cmds = [ln.split("#", 1)[0].strip() for ln in block.splitlines() if not ln.lstrip().startswith("#")]
    comments = [ln.strip()[1:].strip() for ln in block.splitlines() if ln.lstrip().startswith("#")]
    return [c for c in cmds if c], comments


def keys_of(comments):
    """The keys the comments press: '<key> -> ...' lines, and '<key> x <n>' inside them."""
    keys = []
    for c in comments:
        m = re.match(r"(\S+)\s+->", c)
        if not m:
            continue
        keys.append(m.group(1))
        keys += [k * int(n) for k, n in re.findall(r"then (\w) x (\d+)", c)]
    return keys


def shown_figures(comments):
    """What the comments say the window shows."""
    pat = (r"sent linear\.x = [+-]\d+\.\d+ m/s|gait_generator walks for linear\.x = [+-]\d+\.\d+ m/s, "
           r"angular\.z = [+-]\d+\.\d+ rad/s|angular\.z = [+-]\d+\.\d+ rad/s, radius [+-]\d+\.\d+ m")
    return [f for c in comments for f in re.findall(pat, c)]


def test_readme_teleop_session_as_written(ros_domain, rclpy_context, procs, tmp_path):
    import rclpy
    from nav_msgs.msg import Odometry
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile

    from soft_quad_core import measures
    from soft_quad_gait.gait_map import GaitMap

    cmds, comments = readme_session()
    assert cmds[0] == "source scripts/env.sh"
    assert cmds[1].startswith("export ROS_DOMAIN_ID=") and "ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST" in cmds[1]
    nodes = [shlex.split(c) for c in cmds[2:]]
    assert [Path(n[0]).name for n in nodes] == ["sim", "gait_generator", "gait_teleop_keyboard"], cmds
    keys = keys_of(comments)
    figures = shown_figures(comments)
    assert keys == ["w", "w", "aaaa", "s"] and len(figures) >= 4, (keys, figures)

    sim = procs.spawn(nodes[0], name="sim", cwd=REPO)
    gen = procs.spawn(nodes[1], name="gait_generator", cwd=REPO)
    node = rclpy.create_node("readme_teleop_probe", context=rclpy_context)
    ex = SingleThreadedExecutor(context=rclpy_context)
    ex.add_node(node)
    odom = []

    def on_odom(m):
        q = m.pose.pose.orientation
        odom.append((m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec, m.pose.pose.position.x,
                     m.pose.pose.position.y, math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z))))
    node.create_subscription(Odometry, "odom", on_odom, QoSProfile(depth=100))

    def spin(seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            ex.spin_once(timeout_sec=0.01)

    master, slave = pty.openpty()
    log = open(tmp_path / "teleop.log", "wb")
    teleop = subprocess.Popen(nodes[2], cwd=REPO, stdin=slave, stdout=log, stderr=subprocess.STDOUT,
                              start_new_session=True)
    out = lambda: (tmp_path / "teleop.log").read_text(errors="replace")  # noqa: E731
    everything = lambda: out() + procs.output(sim) + procs.output(gen)  # noqa: E731
    try:
        assert sqtest.wait_for(lambda: "envelope received" in out() and len(odom) > 10, 90, spin=spin), everything()
        for k in keys[:3]:
            n = out().count("sent linear.x")
            os.write(master, k.encode())
            want = n + len(k)
            assert sqtest.wait_for(lambda w=want: out().count("sent linear.x") >= w, 10, spin=spin), out()
        # the robot walks the turn of the README's session: settle, then whole cycles of odometry
        t0 = odom[-1][0]
        assert sqtest.wait_for(lambda: odom[-1][0] >= t0 + 14.0, 180, spin=spin), everything()
        v, w = (float(x) for x in re.findall(r"sent linear\.x = ([+-][\d.]+) m/s, angular\.z = ([+-][\d.]+)",
                                             out())[-1])
        assert v > 0 and w > 0, out()
        period = 1.0 / GaitMap.default("pybullet").inverse(v, w)[0].frequency_hz
        t1 = odom[-1][0]
        n = math.floor((t1 - t0 - 6.0) / period)
        a = np.array([o for o in sorted(odom) if o[0] >= t1 - n * period - 1e-6])
        traj = measures.trajectory(a[:, 0], a[:, 1], a[:, 2], a[:, 3])
        sp, yr = measures.mean_forward_speed(traj), measures.mean_yaw_rate(traj)
        print(f"README session: cmd {100 * v:.2f} cm/s {w:+.3f} rad/s -> {100 * sp:.2f} cm/s {yr:+.3f} rad/s, "
              f"radius {sp / yr:+.2f} m over {n} cycles")
        assert sp == pytest.approx(v, rel=0.2) and yr > 0 and yr == pytest.approx(w, rel=0.3), (sp, yr)
        os.write(master, keys[3].encode())          # s: stand
        assert sqtest.wait_for(lambda: "walks for linear.x = +0.000 m/s, angular.z = +0.000" in out(), 20,
                               spin=spin), out()
        for f in figures:                           # what the README says the window shows
            assert f in out(), (f, out())
        os.write(master, b"q")
        assert teleop.wait(15) == 0, out()
    finally:
        if teleop.poll() is None:
            os.killpg(teleop.pid, signal.SIGKILL)
            teleop.wait(5)
        log.close()
        os.close(master)
        os.close(slave)
        ex.remove_node(node)
        node.destroy_node()
