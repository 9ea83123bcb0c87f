"""The sim node's robot model over DDS: robot_description is transient-local (a subscriber that
joins later still gets it, once) and /tf carries odom -> base_link and every URDF link at
tf_period_s of sim time, at the stamps of odom."""
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

import sqtest

pytestmark = pytest.mark.ros


def test_robot_description_and_tf(ros_domain, rclpy_context, procs):
    from nav_msgs.msg import Odometry
    from std_msgs.msg import String
    from tf2_msgs.msg import TFMessage

    from soft_quad_sim import model as M
    from soft_quad_sim.config import SimConfig

    sim = procs.spawn([sqtest.ws_exe("soft_quad_sim", "sim"), "--ros-args", "-p", "real_time_factor:=2.0"])
    ctx = rclpy_context
    node = rclpy.create_node("tf_probe", context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    spin = lambda dt: ex.spin_once(timeout_sec=dt)  # noqa: E731
    tf, odom, desc = [], [], []
    node.create_subscription(TFMessage, "/tf", tf.append, 1000)
    node.create_subscription(Odometry, "odom", odom.append, 1000)     # deep queues: a slow probe loses none
    try:
        assert sqtest.wait_for(lambda: len(tf) >= 20, timeout=90, spin=spin), procs.output(sim)
        # joins late: the description was published once, at start-up
        qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        node.create_subscription(String, "robot_description", desc.append, qos)
        assert sqtest.wait_for(lambda: desc, timeout=30, spin=spin), procs.output(sim)
        sqtest.wait_for(lambda: False, timeout=0.5, spin=spin)
        assert len(desc) == 1
        assert desc[0].data.strip() == M.build_urdf(SimConfig()).strip()
        info = node.get_publishers_info_by_topic("/robot_description")
        assert info and info[0].qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
        cfg = SimConfig()
        tree = M.link_tree(cfg)
        m = tf[-1]
        assert [(t.child_frame_id, t.header.frame_id) for t in m.transforms] == \
            [("base_link", "odom")] + [(c, p) for c, p in tree[1:]]
        stamps = sorted({t.header.stamp.sec * 10**9 + t.header.stamp.nanosec for t in m.transforms})
        assert len(stamps) == 1
        # 30 Hz of sim time, at odometry stamps
        ts = [x.transforms[0].header.stamp.sec + 1e-9 * x.transforms[0].header.stamp.nanosec for x in tf]
        gaps = [b - a for a, b in zip(ts, ts[1:])]
        assert all(abs(g - 1 / 30) < 1e-6 for g in gaps[1:]), gaps
        odom_stamps = {o.header.stamp.sec * 10**9 + o.header.stamp.nanosec for o in odom}
        tf_stamps = [x.transforms[0].header.stamp.sec * 10**9 + x.transforms[0].header.stamp.nanosec for x in tf]
        # every /tf stamp within the odometry received so far is an odometry stamp (a probe that lags
        # takes one message per topic and turn, so its /tf, at half odom's rate, runs ahead of its odom)
        seen = [t for t in tf_stamps if min(odom_stamps) <= t <= max(odom_stamps)]
        assert len(seen) >= 10, (len(seen), len(tf_stamps))
        assert set(seen) <= odom_stamps
        # odom -> base_link is the odometry pose
        last = tf[tf_stamps.index(seen[-1])]
        o = next(o for o in odom if o.header.stamp == last.transforms[0].header.stamp)
        tr = last.transforms[0].transform.translation
        assert abs(tr.x - o.pose.pose.position.x) < 1e-12 and abs(tr.z - o.pose.pose.position.z) < 1e-12
        # a disc's transform in its parent's frame is one disc length long
        d = next(t for t in m.transforms if t.child_frame_id == "FR_disc3").transform.translation
        seg = cfg.module_length_m / cfg.discs_per_module
        assert abs((d.x ** 2 + d.y ** 2 + d.z ** 2) ** 0.5 - seg) < 1e-4
    finally:
        node.destroy_node()
        assert procs.stop(sim) == 0, procs.output(sim)
