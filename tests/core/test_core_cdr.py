"""soft_quad_core.cdr: templates serialise what rclpy would, and the raw readers read what rclpy wrote."""
import array
import math

import numpy as np
import pytest

from soft_quad_core.cdr import CdrTemplate, read_stamped_f64


def _odometry(frame="odom", child="base_link"):
    from nav_msgs.msg import Odometry
    m = Odometry()
    m.header.frame_id, m.child_frame_id = frame, child
    return m


POSE_TWIST = ["pose.pose.position.x", "pose.pose.position.y", "pose.pose.position.z",
              "pose.pose.orientation.x", "pose.pose.orientation.y", "pose.pose.orientation.z",
              "pose.pose.orientation.w", "twist.twist.linear.x", "twist.twist.linear.y", "twist.twist.linear.z",
              "twist.twist.angular.x", "twist.twist.angular.y", "twist.twist.angular.z"]


@pytest.mark.parametrize("frame,child", [("odom", "base_link"), ("o", "b"), ("world_frame", "x"), ("", "")])
def test_odometry_template_and_reader_match_rclpy(frame, child):
    from nav_msgs.msg import Odometry
    from rclpy.serialization import deserialize_message, serialize_message

    t = CdrTemplate(_odometry(frame, child), POSE_TWIST)
    rng = np.random.default_rng(3)
    for stamp in (0, 1_500_000_001, 123 * 10**9 + 999_999_999):
        v = rng.normal(size=13)
        raw = t.serialize(stamp, v)
        m = deserialize_message(raw, Odometry)
        assert (m.header.frame_id, m.child_frame_id) == (frame, child)
        assert m.header.stamp.sec * 10**9 + m.header.stamp.nanosec == stamp
        p, o = m.pose.pose.position, m.pose.pose.orientation
        tl, ta = m.twist.twist.linear, m.twist.twist.angular
        assert [p.x, p.y, p.z, o.x, o.y, o.z, o.w, tl.x, tl.y, tl.z, ta.x, ta.y, ta.z] == v.tolist()
        assert list(m.pose.covariance) == [0.0] * 36
        # the reader on the template's bytes and on rclpy's own bytes of the same message (the
        # padding bytes may differ: CDR leaves them unspecified)
        assert read_stamped_f64(raw, 7, strings_after_header=1) == (stamp, tuple(v[:7]))
        assert read_stamped_f64(serialize_message(m), 7, strings_after_header=1) == (stamp, tuple(v[:7]))


def test_joint_state_and_foot_contacts_templates():
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState

    from soft_quad_msgs.msg import FootContacts

    js = JointState()
    js.header.frame_id = "base_link"
    js.name = [f"joint_{i}" for i in range(7)]
    js.position = array.array("d", [0.0] * 7)
    js.velocity = array.array("d", [0.0] * 7)
    t = CdrTemplate(js, ["position", "velocity"])
    q, v = np.linspace(-1, 1, 7), np.linspace(3, 4, 7)
    m = deserialize_message(t.serialize(42, np.concatenate([q, v])), JointState)
    assert list(m.name) == js.name and list(m.position) == q.tolist() and list(m.velocity) == v.tolist()
    assert list(m.effort) == [] and m.header.stamp.nanosec == 42

    # the bytes are exactly the message (rclpy's serialiser returned 4 bytes more for these 40 joints),
    # so a strict reader (rosbags, as the analysis tools read the bag) takes them
    from rosbags.typesys import Stores, get_typestore
    ts = get_typestore(Stores.ROS2_JAZZY)
    js.name = [f"{m}_j{i}_{'xy'[i % 2]}" for m in ("FR", "FL", "B", "BL", "BR") for i in range(8)]
    js.position, js.velocity = [0.0] * 40, [0.0] * 40
    t = CdrTemplate(js, ["position", "velocity"])
    raw = t.serialize(5, np.arange(80.0))
    r = ts.deserialize_cdr(raw, "sensor_msgs/msg/JointState")
    assert list(r.position) == list(range(40)) and list(r.velocity) == list(range(40, 80))
    assert r.name == js.name and r.header.stamp.nanosec == 5

    fc = FootContacts()
    fc.header.frame_id = "base_link"
    t = CdrTemplate(fc, ["normal_force"], ["in_contact"])
    for c in ([True, False, False, True], [False] * 4, [True] * 4):
        f = np.array([1.5, 0.0, 2.25, 9.0])
        raw = t.serialize(7 * 10**9, f, c)
        m = deserialize_message(raw, FootContacts)
        assert list(m.in_contact) == c and list(m.normal_force) == f.tolist()
    with pytest.raises(ValueError, match="4 float64"):
        t.serialize(0, [1.0, 2.0])
    with pytest.raises(ValueError, match="bool"):
        t.serialize(0, None, [True])


def test_reader_on_supply_messages():
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import FluidPressure

    from soft_quad_msgs.msg import SupplyFlow

    for frame in ("", "b", "base_link", "abc"):
        p = FluidPressure(fluid_pressure=123456.75, variance=2.0)
        p.header.frame_id = frame
        p.header.stamp.sec, p.header.stamp.nanosec = 12, 340_000_000
        assert read_stamped_f64(serialize_message(p), 1) == (12_340_000_000, (123456.75,))
        q = SupplyFlow(flow=1.25e-4)
        q.header.frame_id = frame
        assert read_stamped_f64(serialize_message(q), 1) == (0, (1.25e-4,))
    with pytest.raises(ValueError):
        read_stamped_f64(b"\x00\x01\x00\x00" + bytes(8), 1)
    with pytest.raises(ValueError):
        read_stamped_f64(serialize_message(FluidPressure()), 5)


def test_reader_on_limb_curves():
    # theta[5] and phi[5] of LimbCurves are the first ten float64 after the header (curves.limb_curves_from_cdr)
    from rclpy.serialization import serialize_message

    from soft_quad_msgs.msg import LimbCurves

    for frame in ("", "base_link", "abcdefg"):
        m = LimbCurves(theta=[0.1, -0.2, 3.0, -3.1, 0.5], phi=[0.0, 0.25, 1.5, 3.1, 0.7], phase=0.5,
                       stance=[True, False, True, False])
        m.header.frame_id = frame
        m.header.stamp.sec, m.header.stamp.nanosec = 3, 10_000_000
        stamp, v = read_stamped_f64(serialize_message(m), 11)
        assert stamp == 3_010_000_000 and list(v) == list(m.theta) + list(m.phi) + [0.5]


def test_limb_curves_from_cdr_reads_and_validates():
    """soft_quad_core.curves.limb_curves_from_cdr: what the sim and the pneumatics node take from limb_curves."""
    from rclpy.serialization import serialize_message

    from soft_quad_core.curves import limb_curves_from_cdr, validate_limb_curves
    from soft_quad_msgs.msg import LimbCurves

    m = LimbCurves(theta=[0.1, -0.2, 3.5, -3.1, 0.5], phi=[0.0, 0.25, 1.5, 3.1, 0.7])
    m.header.frame_id = "base_link"
    m.header.stamp.sec, m.header.stamp.nanosec = 2, 5
    stamp, th, ph = limb_curves_from_cdr(serialize_message(m), 1.2)
    want_th, want_ph = validate_limb_curves(m.theta, m.phi, 1.2)
    assert stamp == 2_000_000_005 and th.tolist() == want_th.tolist() and ph.tolist() == want_ph.tolist()
    for bad in ([0.0, 0.0, 0.0, 0.0, math.nan], [0.0, 0.0, 0.0, 0.0, -0.5]):
        m.phi = bad
        with pytest.raises(ValueError):
            limb_curves_from_cdr(serialize_message(m))
    with pytest.raises(ValueError):
        limb_curves_from_cdr(b"\x00\x01\x00\x00")
