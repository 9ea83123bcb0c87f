"""The commanded shape as URDF link transforms (soft_quad_gait.limb_shape): each disc lies on the
constant-curvature arc of eq. (4)/(5), the back limbs' mounts follow the bent body as the sim
model's frames say (an independent computation), and the limb_tf node publishes it over DDS with
the URDF on robot_description (transient-local)."""
import numpy as np
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

import sqtest
from soft_quad_core.frames import compose_to_root, parent_indices
from soft_quad_gait.kinematics import limb_point, limb_transform
from soft_quad_gait.limb_shape import CurveShape
from soft_quad_sim import model as M
from soft_quad_sim.config import SimConfig

TH = np.array([0.4, -2.0, 1.2, -0.7, 1.3])
PH = np.array([1.1, 0.6, 2.2, 0.0, 0.5])


def _world(shape, pos, quat):
    names = ["base_link"] + shape.links
    idx = parent_indices(names, [""] + shape.parents)
    p = np.vstack([np.zeros(3), pos])
    q = np.vstack([[0, 0, 0, 1.0], quat])
    wp, wq = compose_to_root(p, q, idx)
    return dict(zip(names, wp)), dict(zip(names, wq))


def _R(q):
    from scipy.spatial.transform import Rotation
    return Rotation.from_quat(q).as_matrix()


def test_discs_on_the_arcs_and_back_mounts_follow_the_body():
    cfg = SimConfig()
    shape = CurveShape(M.build_urdf(cfg))
    n, L = cfg.discs_per_module, cfg.module_length_m
    assert shape.n == n and shape.module_length_m == pytest.approx(L)
    assert sorted(shape.links + ["base_link"]) == sorted(name for name, _ in M.link_tree(cfg))
    pos, quat = shape.transforms(TH, PH)
    wp, wq = _world(shape, pos, quat)
    frames = M.module_base_frames(cfg, TH[M.B], PH[M.B])      # the sim model's eq. (10) with couplers
    for j, name in enumerate(M.MODULE_NAMES):
        F = frames[j]
        for k in range(n):
            T = F @ limb_transform(TH[j], PH[j], k / n, L)
            assert np.allclose(wp[f"{name}_disc{k}"], T[:3, 3], atol=1e-7), (name, k)
            assert np.allclose(_R(wq[f"{name}_disc{k}"]), T[:3, :3], atol=1e-7), (name, k)   # the URDF prints 9 digits
        # the centreline points of eq. (5), in the module frame
        last = np.linalg.inv(F) @ np.append(wp[f"{name}_disc{n - 1}"], 1.0)
        assert np.allclose(last[:3], limb_point(TH[j], PH[j], (n - 1) / n, L), atol=1e-7)
    # straight: the URDF's zero pose
    pos0, quat0 = shape.transforms(np.zeros(5), np.zeros(5))
    import io

    import yourdfpy
    u = yourdfpy.URDF.load(io.StringIO(M.build_urdf(cfg)), load_meshes=False)
    wp0, _ = _world(shape, pos0, quat0)
    for link in shape.links:
        assert np.allclose(wp0[link], u.get_transform(link, "base_link")[:3, 3], atol=1e-7), link


def test_bad_input():
    shape = CurveShape(M.build_urdf(SimConfig()))
    with pytest.raises(ValueError):
        shape.transforms([np.nan, 0, 0, 0, 0], np.zeros(5))
    with pytest.raises(ValueError):
        shape.transforms(np.zeros(4), np.zeros(4))
    with pytest.raises(ValueError, match="XML"):
        CurveShape("<robot")
    with pytest.raises(ValueError, match="module chains"):
        CurveShape('<robot name="x"><link name="base_link"/></robot>')


@pytest.mark.ros
def test_limb_tf_node(ros_domain, rclpy_context, procs, tmp_path):
    from std_msgs.msg import String
    from tf2_msgs.msg import TFMessage

    from soft_quad_msgs.msg import LimbCurves

    urdf = tmp_path / "robot.urdf"
    urdf.write_text(M.build_urdf(SimConfig()))
    p = procs.spawn([sqtest.ws_exe("soft_quad_gait", "limb_tf"), "--ros-args", "-p", f"urdf_file:={urdf}"])
    node = rclpy.create_node("limb_tf_probe", context=rclpy_context)
    ex = SingleThreadedExecutor(context=rclpy_context)
    ex.add_node(node)
    spin = lambda dt: ex.spin_once(timeout_sec=dt)  # noqa: E731
    tf, desc = [], []
    node.create_subscription(TFMessage, "/tf", tf.append, 100)
    node.create_subscription(String, "robot_description", desc.append,
                             QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                                        durability=DurabilityPolicy.TRANSIENT_LOCAL))
    pub = node.create_publisher(LimbCurves, "limb_curves", 100)
    try:
        assert sqtest.wait_for(lambda: desc and pub.get_subscription_count() > 0, timeout=30, spin=spin), \
            procs.output(p)
        assert desc[0].data == urdf.read_text()
        for i in range(30):          # 10 ms apart: 0.00 .. 0.29 s -> /tf at the multiples of 1/30 s
            m = LimbCurves()
            m.header.stamp.sec, m.header.stamp.nanosec = 0, i * 10_000_000
            m.theta, m.phi = TH.tolist(), PH.tolist()
            if i == 20:
                m.phi = [float("nan")] * 5          # dropped (the next one is shown), the node keeps serving
            pub.publish(m)
        assert sqtest.wait_for(lambda: len(tf) >= 9, timeout=20, spin=spin), procs.output(p)
        sqtest.wait_for(lambda: False, timeout=0.5, spin=spin)
        stamps = [x.transforms[0].header.stamp.nanosec for x in tf]
        assert stamps == [0, 40_000_000, 70_000_000, 100_000_000, 140_000_000, 170_000_000, 210_000_000,
                          240_000_000, 270_000_000], stamps
        shape = CurveShape(urdf.read_text())
        pos, _ = shape.transforms(TH, PH)
        got = {t.child_frame_id: t for t in tf[-1].transforms}
        assert set(got) == set(shape.links) and got["FR_disc1"].header.frame_id == "FR_disc0"
        tr = got["BL_disc4"].transform.translation
        assert np.allclose([tr.x, tr.y, tr.z], pos[shape.links.index("BL_disc4")])
    finally:
        node.destroy_node()
        assert procs.stop(p) == 0, procs.output(p)
    assert "limb_curves not shown (1 so far)" in procs.output(p)
