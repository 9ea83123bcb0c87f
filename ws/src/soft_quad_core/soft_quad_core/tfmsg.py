"""``tf2_msgs/TFMessage`` of a fixed set of frames, serialised once and refilled per publish.

A TF message of the whole robot has about 50 transforms; building it as
Python message objects costs a few hundred attribute writes per publish.
:class:`TfMessageTemplate` serialises the message once (rclpy's own CDR
serialiser) with a distinct marker in every stamp and pose field, finds each
marker's byte offset, and then writes new stamps and poses into a copy of
those bytes with two numpy assignments. rclpy publishes the bytes as they are
(``Publisher.publish`` takes serialised messages).
"""
from __future__ import annotations

import numpy as np

_POSE_FIELDS = ("translation.x", "translation.y", "translation.z",
                "rotation.x", "rotation.y", "rotation.z", "rotation.w")


class TfMessageTemplate:
    """Serialised TFMessage of the transforms parent[i] -> child[i]; :meth:`serialize` fills it."""

    def __init__(self, parents, children):
        from geometry_msgs.msg import TransformStamped
        from rclpy.serialization import serialize_message
        from tf2_msgs.msg import TFMessage

        parents, children = list(parents), list(children)
        if len(parents) != len(children) or not children:
            raise ValueError("need one parent per child frame, at least one")
        self.parents, self.children = parents, children
        n = len(children)
        msg = TFMessage()
        markers = np.arange(n * 7, dtype=float).reshape(n, 7) * 1e-3 + 12345.678901
        for i, (p, c) in enumerate(zip(parents, children)):
            t = TransformStamped()
            t.header.frame_id = p
            t.child_frame_id = c
            t.header.stamp.sec = 0x5A000000 + i
            t.header.stamp.nanosec = 0x3B000000 + i
            for name, v in zip(_POSE_FIELDS, markers[i]):
                obj, attr = name.split(".")
                setattr(getattr(t.transform, obj), attr, float(v))
            msg.transforms.append(t)
        raw = serialize_message(msg)
        self._buf = bytearray(raw)

        def find(pattern: bytes) -> int:
            at = raw.find(pattern)
            if at < 0 or raw.find(pattern, at + 1) >= 0:
                raise RuntimeError("TFMessage template: a marker is not unique in the CDR bytes")
            return at

        f64 = np.array([[find(np.float64(v).tobytes()) for v in row] for row in markers])
        sec = np.array([find(np.uint32(0x5A000000 + i).tobytes()) for i in range(n)])
        nsec = np.array([find(np.uint32(0x3B000000 + i).tobytes()) for i in range(n)])
        # CDR aligns float64 to 8 and (u)int32 to 4 bytes counted after the 4-byte encapsulation header
        if ((f64 - 4) % 8).any() or (sec % 4).any() or (nsec % 4).any() or raw[:2] != b"\x00\x01":
            raise RuntimeError("TFMessage template: unexpected CDR layout (not little-endian CDR)")
        self._f64_index = (f64 - 4) // 8
        self._sec_index = sec // 4
        self._nsec_index = nsec // 4

    def __len__(self) -> int:
        return len(self.children)

    def serialize(self, stamp_ns: int, pos, quat) -> bytes:
        """CDR bytes of the message with every transform stamped ``stamp_ns`` [ns], poses (N, 3), (N, 4) xyzw."""
        pose = np.concatenate([np.asarray(pos, dtype=float), np.asarray(quat, dtype=float)], axis=1)
        if pose.shape != self._f64_index.shape:
            raise ValueError(f"need ({len(self)}, 3) positions and ({len(self)}, 4) quaternions")
        if not np.isfinite(pose).all():
            raise ValueError("a transform is not finite")
        buf = self._buf
        np.frombuffer(buf, dtype="<f8", offset=4, count=(len(buf) - 4) // 8)[self._f64_index] = pose
        u32 = np.frombuffer(buf, dtype="<u4", count=len(buf) // 4)
        sec, nsec = divmod(int(stamp_ns), 1_000_000_000)
        u32[self._sec_index] = np.uint32(sec & 0xFFFFFFFF)
        u32[self._nsec_index] = nsec
        return bytes(buf)
