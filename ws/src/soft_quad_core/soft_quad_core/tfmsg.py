"""``tf2_msgs/TFMessage`` of a fixed set of frames, serialised once and refilled per publish.

A TF message of the whole robot has about 50 transforms; building it as
Python message objects costs a few hundred attribute writes per publish.
:class:`TfMessageTemplate` serialises the message once (rclpy's own CDR
serialiser) with a distinct marker in every stamp and pose field, computes
each field's byte offset from the CDR alignment rules and checks that the
marker is there, and then writes new stamps and poses into a copy of those
bytes with numpy assignments. rclpy publishes the bytes as they are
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
        if raw[:2] != b"\x00\x01":
            raise RuntimeError("TFMessage template: not little-endian CDR")
        # the field offsets of XCDR1 (alignment counted from the end of the 4-byte encapsulation header)
        def align(at: int, n: int) -> int:
            return at + (-(at - 4)) % n
        at = 8                                   # header + the transforms' sequence length
        sec, nsec, f64 = [], [], []
        for p, c in zip(parents, children):
            at = align(at, 4)
            sec.append(at)
            nsec.append(at + 4)
            at += 8
            for text in (p, c):
                at = align(at, 4) + 4 + len(text.encode("utf-8")) + 1
            at = align(at, 8)
            f64.append([at + 8 * k for k in range(7)])
            at += 56
        f64, sec, nsec = np.array(f64), np.array(sec), np.array(nsec)
        # check the offsets against the markers written (padding bytes are not read)
        ok = (len(raw) >= at
              and all(np.frombuffer(raw, "<f8", 1, o)[0] == v for o, v in zip(f64.ravel(), markers.ravel()))
              and all(np.frombuffer(raw, "<u4", 1, o)[0] == 0x5A000000 + i for i, o in enumerate(sec))
              and all(np.frombuffer(raw, "<u4", 1, o)[0] == 0x3B000000 + i for i, o in enumerate(nsec)))
        if not ok:
            raise RuntimeError("TFMessage template: unexpected CDR layout")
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
