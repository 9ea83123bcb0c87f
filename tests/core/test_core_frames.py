"""Frame-tree arithmetic (soft_quad_core.frames) and the pre-serialised TFMessage
(soft_quad_core.tfmsg): the bytes deserialise to the stamps and poses written."""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from soft_quad_core import frames as F


def _random_poses(n, seed=0):
    rng = np.random.default_rng(seed)
    return rng.normal(size=(n, 3)), Rotation.random(n, random_state=seed).as_quat()


def test_quaternion_ops_match_scipy():
    p, q = _random_poses(20)
    _, r = _random_poses(20, seed=1)
    prod = F.quat_mul(q, r)
    ref = (Rotation.from_quat(q) * Rotation.from_quat(r)).as_quat()
    assert np.allclose(np.abs(np.sum(prod * ref, axis=1)), 1.0)
    assert np.allclose(F.quat_rotate(q, p), Rotation.from_quat(q).apply(p))
    m = Rotation.from_quat(q).as_matrix()
    back = F.quat_from_matrix(m)
    assert np.allclose(np.abs(np.sum(back * q, axis=1)), 1.0)
    assert np.allclose(F.quat_from_matrix(np.eye(3)), [0, 0, 0, 1])


def test_relative_and_back():
    names = ["base", "a", "b", "c", "d"]
    parents = ["", "base", "a", "base", "c"]
    idx = F.parent_indices(names, parents)
    assert idx.tolist() == [-1, 0, 1, 0, 3]
    p, q = _random_poses(5, seed=3)
    rp, rq = F.relative_to_parents(p, q, idx)
    assert np.allclose(rp[0], p[0]) and np.allclose(rq[0], q[0])
    # b in a's frame, by matrices
    Ta, Tb = np.eye(4), np.eye(4)
    Ta[:3, :3], Ta[:3, 3] = Rotation.from_quat(q[1]).as_matrix(), p[1]
    Tb[:3, :3], Tb[:3, 3] = Rotation.from_quat(q[2]).as_matrix(), p[2]
    rel = np.linalg.inv(Ta) @ Tb
    assert np.allclose(rp[2], rel[:3, 3])
    assert np.allclose(Rotation.from_quat(rq[2]).as_matrix(), rel[:3, :3])
    bp, bq = F.compose_to_root(rp, rq, idx)
    assert np.allclose(bp, p) and np.allclose(np.abs(np.sum(bq * q, axis=1)), 1.0)
    with pytest.raises(ValueError):
        F.compose_to_root(rp, rq, [1, -1, 0, 0, 0])


def test_tf_template_roundtrip():
    from rclpy.serialization import deserialize_message
    from tf2_msgs.msg import TFMessage

    from soft_quad_core.tfmsg import TfMessageTemplate

    parents = ["odom", "base_link", "FR_disc0", "base_link"]
    children = ["base_link", "FR_disc0", "FR_disc1", "back_coupler_with_a_long_name"]
    t = TfMessageTemplate(parents, children)
    for k, stamp in enumerate((0, 1_500_000_001, 123 * 10**9 + 999_999_999)):
        p, q = _random_poses(4, seed=k)
        m = deserialize_message(t.serialize(stamp, p, q), TFMessage)
        assert [x.header.frame_id for x in m.transforms] == parents
        assert [x.child_frame_id for x in m.transforms] == children
        for i, x in enumerate(m.transforms):
            assert x.header.stamp.sec * 10**9 + x.header.stamp.nanosec == stamp
            tr, r = x.transform.translation, x.transform.rotation
            assert [tr.x, tr.y, tr.z] == p[i].tolist()
            assert [r.x, r.y, r.z, r.w] == q[i].tolist()
    with pytest.raises(ValueError, match="finite"):
        t.serialize(0, np.full((4, 3), np.nan), q)
    with pytest.raises(ValueError):
        t.serialize(0, p[:3], q[:3])
    with pytest.raises(ValueError):
        TfMessageTemplate(["a"], ["b", "c"])
