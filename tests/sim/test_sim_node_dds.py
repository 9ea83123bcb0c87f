"""The sim node over real DDS, in both engines: /clock advances, odometry is published, use_sim_time follows it."""
import math
import signal
import time

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy

import sqtest

pytestmark = pytest.mark.ros


def _engine_args(engine):
    """--ros-args for the engine: none for the default (pybullet), engine:=mujoco otherwise."""
    return [] if engine == "pybullet" else ["-p", f"engine:={engine}"]


@pytest.mark.parametrize("engine", ["pybullet", "mujoco"])
def test_clock_odom_and_sim_time_follower(ros_domain, rclpy_context, procs, engine):
    from nav_msgs.msg import Odometry
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from std_srvs.srv import Trigger

    from soft_quad_msgs.msg import FootContacts, LimbCurves

    sim = procs.spawn([sqtest.ws_exe("soft_quad_sim", "sim"), "--ros-args", "-p", "real_time_factor:=2.0",
                       *_engine_args(engine)])
    ctx = rclpy_context
    node = rclpy.create_node("sim_probe", context=ctx)
    follower = rclpy.create_node("follower", context=ctx,
                                 parameter_overrides=[Parameter("use_sim_time", Parameter.Type.BOOL, True)])
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    ex.add_node(follower)
    got = {"clock": [], "odom": [], "js": [], "fc": []}
    node.create_subscription(Clock, "/clock", lambda m: got["clock"].append(m.clock.sec + m.clock.nanosec * 1e-9),
                             QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
    node.create_subscription(Odometry, "odom", lambda m: got["odom"].append(m), 10)
    node.create_subscription(JointState, "joint_states", lambda m: got["js"].append(m), 10)
    node.create_subscription(FootContacts, "foot_contacts", lambda m: got["fc"].append(m), 10)
    ticks = []
    follower.create_timer(0.1, lambda: ticks.append(follower.get_clock().now().nanoseconds * 1e-9))
    pub = node.create_publisher(LimbCurves, "limb_curves", 10)
    spin = lambda dt: ex.spin_once(timeout_sec=dt)  # noqa: E731
    try:
        assert sqtest.wait_for(lambda: len(got["clock"]) > 50 and got["odom"], timeout=30, spin=spin), \
            procs.output(sim)
        assert got["clock"][-1] > got["clock"][0]
        o = got["odom"][-1]
        assert o.header.frame_id == "odom" and o.child_frame_id == "base_link"
        assert math.isfinite(o.pose.pose.position.z) and o.pose.pose.position.z > 0.05
        assert sqtest.wait_for(lambda: got["js"] and got["fc"], timeout=10, spin=spin)
        assert len(got["js"][-1].name) == 40
        # the use_sim_time node follows the sim clock
        assert sqtest.wait_for(lambda: len(ticks) >= 3, timeout=20, spin=spin)
        sim_now = got["clock"][-1]
        assert abs(follower.get_clock().now().nanoseconds * 1e-9 - sim_now) < 1.0
        assert sim_now < time.time() - 1e6        # sim time, not wall time
        # bad command rejected, node keeps running
        bad = LimbCurves()
        bad.theta = [float("nan")] * 5
        bad.phi = [0.5] * 5
        pub.publish(bad)
        n0 = len(got["clock"])
        assert sqtest.wait_for(lambda: len(got["clock"]) > n0 + 20, timeout=10, spin=spin)
        assert sim.poll() is None
        # node-private reset service ~/reset -> /sim/reset
        cli = node.create_client(Trigger, "/sim/reset")
        assert cli.wait_for_service(timeout_sec=10)
        fut = cli.call_async(Trigger.Request())
        assert sqtest.wait_for(lambda: fut.done(), timeout=10, spin=spin)
        assert fut.result().success
        t_before = got["clock"][-1]
        assert sqtest.wait_for(lambda: got["clock"][-1] > t_before, timeout=10, spin=spin)
    finally:
        ex.shutdown()
        node.destroy_node()
        follower.destroy_node()
    assert sqtest.Procs.stop(sim) == 0, sqtest.Procs.output(sim)
    assert "rejected limb_curves" in procs.output(sim)
    assert f"sim ready: {engine}" in procs.output(sim)


def test_unknown_engine_refused(ros_domain, procs):
    sim = procs.spawn([sqtest.ws_exe("soft_quad_sim", "sim"), "--ros-args", "-p", "engine:=ode"])
    assert sim.wait(timeout=60) != 0
    assert "engine" in procs.output(sim) and "ode" in procs.output(sim)


@pytest.mark.parametrize("engine", ["pybullet", "mujoco"])
def test_real_time_factor_and_gif(ros_domain, rclpy_context, procs, tmp_path, engine):
    from rosgraph_msgs.msg import Clock
    gif = tmp_path / "run.gif"
    sim = procs.spawn([sqtest.ws_exe("soft_quad_sim", "sim"), "--ros-args", "-p", "real_time_factor:=1.0",
                       "-p", f"record_path:={gif}", "-p", "record_fps:=5.0", "-p", "record_width:=64",
                       "-p", "record_height:=48", *_engine_args(engine)])
    ctx = rclpy_context
    node = rclpy.create_node("rtf_probe", context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    stamps = []
    node.create_subscription(Clock, "/clock",
                             lambda m: stamps.append((time.monotonic(), m.clock.sec + m.clock.nanosec * 1e-9)),
                             QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
    spin = lambda dt: ex.spin_once(timeout_sec=dt)  # noqa: E731
    try:
        assert sqtest.wait_for(lambda: len(stamps) > 10, timeout=30, spin=spin), procs.output(sim)
        t0 = time.monotonic()
        sqtest.wait_for(lambda: time.monotonic() - t0 > 3.0, timeout=5, spin=spin)
        w0, s0 = next(x for x in stamps if x[0] >= t0)
        w1, s1 = stamps[-1]
        rate = (s1 - s0) / (w1 - w0)
        assert 0.8 < rate < 1.2, rate     # loose sanity bound on pacing
    finally:
        ex.shutdown()
        node.destroy_node()
    assert sqtest.Procs.stop(sim, signal.SIGTERM) == 0, procs.output(sim)     # SIGTERM closes the GIF too
    assert gif.exists() and gif.stat().st_size > 100, procs.output(sim)
    from PIL import Image
    with Image.open(gif) as im:
        assert im.info.get("duration") == 200, im.info       # 5 fps: each frame 200 ms of sim time
