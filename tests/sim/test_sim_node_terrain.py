"""The sim node on non-flat ground over DDS: the ``terrain`` parameter, finite odometry, foot contacts."""
import math

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor

import sqtest

pytestmark = pytest.mark.ros


@pytest.mark.parametrize("engine, terrain", [("pybullet", "slope:0.17"), ("mujoco", "rough:0.01,seed=2"),
                                             ("pybullet", "clutter:0.02")])
def test_sim_node_on_terrain(ros_domain, rclpy_context, procs, engine, terrain):
    from nav_msgs.msg import Odometry

    from soft_quad_msgs.msg import FootContacts

    sim = procs.spawn([sqtest.ws_exe("soft_quad_sim", "sim"), "--ros-args", "-p", "real_time_factor:=0.0",
                       "-p", f"engine:={engine}", "-p", f"terrain:={terrain}"])
    ctx = rclpy_context
    node = rclpy.create_node("terrain_probe", context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    got = {"odom": [], "fc": []}
    node.create_subscription(Odometry, "odom", lambda m: got["odom"].append(m), 1000)
    node.create_subscription(FootContacts, "foot_contacts", lambda m: got["fc"].append(m), 1000)
    spin = lambda dt: ex.spin_once(timeout_sec=dt)  # noqa: E731
    try:
        # 2 s of sim time (odom at 60 Hz): the robot has settled onto the ground
        assert sqtest.wait_for(lambda: len(got["odom"]) > 120 and len(got["fc"]) > 120, timeout=60, spin=spin), \
            procs.output(sim)
    finally:
        ex.shutdown()
        node.destroy_node()
    for o in got["odom"]:
        p, q = o.pose.pose.position, o.pose.pose.orientation
        assert all(math.isfinite(v) for v in (p.x, p.y, p.z, q.x, q.y, q.z, q.w)), o
    assert 0.05 < got["odom"][-1].pose.pose.position.z < 0.3
    last = got["fc"][-1]
    assert sum(bool(c) for c in last.in_contact) >= 3, last
    assert all(math.isfinite(f) for f in last.normal_force) and sum(last.normal_force) > 5.0, last
    if terrain.startswith("slope"):    # standing on the incline: body pitched nose-up by the slope
        q = got["odom"][-1].pose.pose.orientation
        pitch = math.asin(max(-1.0, min(1.0, 2 * (q.w * q.y - q.z * q.x))))
        assert pitch == pytest.approx(-0.17, abs=0.05)
    assert sqtest.Procs.stop(sim) == 0, procs.output(sim)
    assert f"terrain {terrain.split(',')[0]}" in procs.output(sim)


def test_bad_terrain_refused_by_the_node(ros_domain, procs):
    sim = procs.spawn([sqtest.ws_exe("soft_quad_sim", "sim"), "--ros-args", "-p", "terrain:=slope:1.3"])
    assert sim.wait(timeout=60) != 0
    assert "0-60 deg" in procs.output(sim)
