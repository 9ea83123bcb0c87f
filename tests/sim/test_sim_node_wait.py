"""wait_for_subscribers: the sim holds t = 0 (no /clock, no stepping) until
odom has enough subscribers, so a recorder started beside it misses nothing."""
import time

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy

import sqtest

pytestmark = pytest.mark.ros


def test_sim_holds_until_odom_is_subscribed(ros_domain, rclpy_context, procs):
    from nav_msgs.msg import Odometry
    from rosgraph_msgs.msg import Clock

    sim = procs.spawn([sqtest.ws_exe("soft_quad_sim", "sim"), "--ros-args", "-p", "wait_for_subscribers:=1"])
    node = rclpy.create_node("wait_probe", context=rclpy_context)
    ex = SingleThreadedExecutor(context=rclpy_context)
    ex.add_node(node)
    clock = []
    node.create_subscription(Clock, "/clock", lambda m: clock.append(m.clock.sec + 1e-9 * m.clock.nanosec),
                             QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
    spin = lambda dt: ex.spin_once(timeout_sec=dt)  # noqa: E731
    assert sqtest.wait_for(lambda: "holding at t = 0" in procs.output(sim), timeout=30, spin=spin), \
        procs.output(sim)
    end = time.monotonic() + 3.0
    while time.monotonic() < end:
        spin(0.1)
    assert clock == [], f"the sim stepped while waiting: {clock[:3]}"
    odom = []
    node.create_subscription(Odometry, "odom", odom.append, 10)
    assert sqtest.wait_for(lambda: odom and len(clock) > 20, timeout=30, spin=spin), procs.output(sim)
    # the first odometry sample is from the start of the run
    first = odom[0].header.stamp.sec + 1e-9 * odom[0].header.stamp.nanosec
    assert first < 0.1, first
    assert "starting" in procs.output(sim)
    ex.shutdown()
    node.destroy_node()
