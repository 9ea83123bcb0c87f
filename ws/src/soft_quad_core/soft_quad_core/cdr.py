"""Serialised (CDR) messages of a fixed layout, written and read without message objects.

A node that publishes the same message type at a high rate pays for
building the Python message and converting it for the middleware on every
publish; one that subscribes pays for the conversion back. When the layout
is fixed (the strings and array lengths do not change between messages),
neither is needed:

* :class:`CdrTemplate` serialises a message once (rclpy's own CDR
  serialiser) with a distinct marker in every field that changes, finds
  each field's byte offset from the markers, and then writes new values
  into a copy of those bytes with numpy assignments. rclpy publishes bytes
  as they are (``Publisher.publish`` takes serialised messages).
* :func:`read_stamped_f64` reads the header stamp and the first float64
  fields after the header of a serialised message (a subscription with
  ``raw=True`` hands over the bytes), e.g. the pose of a nav_msgs/Odometry or
  the value of a sensor_msgs/FluidPressure.

Both follow the CDR (XCDR1) encoding that ROS 2 middlewares use: a 4-byte
encapsulation header (byte 1: 1 = little-endian), then the fields, each
aligned to its size counted from the end of that header.
"""
from __future__ import annotations

import struct
from collections.abc import Sequence

import numpy as np

#: the marker stamp of a template: sec and nanosec values no real message of the template carries
_SEC_MARK, _NSEC_MARK = 0x5A3C1E01, 0x3B2A1902


def _get(obj, path: str):
    for part in path.split("."):
        obj = getattr(obj, part)
    return obj


def _set(obj, path: str, value) -> None:
    *head, last = path.split(".")
    for part in head:
        obj = getattr(obj, part)
    setattr(obj, last, value)


def _find_one(raw: bytes, pattern: bytes, what: str) -> int:
    at = raw.find(pattern)
    if at < 0 or raw.find(pattern, at + 1) >= 0:
        raise RuntimeError(f"CDR template: the marker of {what} is not found exactly once")
    return at


class CdrTemplate:
    """A message of a fixed layout as CDR bytes; :meth:`serialize` writes a stamp and the changing fields.

    ``msg``: a message with every fixed part set (frame ids, names, the
    lengths of the arrays); it is used as a scratch object. ``f64_fields``:
    attribute paths (``"pose.pose.position.x"``, ``"position"``) of float64
    fields or float64 arrays (of the length they have in ``msg``), in the order
    their values are given to :meth:`serialize`. ``u8_fields``: the same for
    bool or uint8 fields and fixed-size arrays. ``stamp``: the path of the
    builtin_interfaces/Time to write (None: no stamp).
    """

    def __init__(self, msg, f64_fields: Sequence[str] = (), u8_fields: Sequence[str] = (),
                 stamp: str | None = "header.stamp"):
        from rclpy.serialization import serialize_message

        sizes = []
        for path in f64_fields:
            v = _get(msg, path)
            sizes.append(None if isinstance(v, float) else len(v))
        n = sum(1 if s is None else s for s in sizes)
        markers = 12345.678901 + np.arange(n, dtype=float) * 1.0009765625   # exact in binary, distinct
        k = 0
        for path, s in zip(f64_fields, sizes):
            if s is None:
                _set(msg, path, float(markers[k]))
                k += 1
            else:
                _set(msg, path, [float(x) for x in markers[k:k + s]])
                k += s
        if stamp is not None:
            _set(msg, stamp + ".sec", _SEC_MARK)
            _set(msg, stamp + ".nanosec", _NSEC_MARK)
        u8_sizes = []
        for path in u8_fields:
            v = _get(msg, path)
            u8_sizes.append(None if isinstance(v, (bool, int)) else len(v))
            _set(msg, path, False if u8_sizes[-1] is None else [False] * u8_sizes[-1])
        raw = self._exact(serialize_message(msg), type(msg))
        if raw[:2] != b"\x00\x01":
            raise RuntimeError("CDR template: not little-endian CDR")
        f64 = [_find_one(raw, struct.pack("<d", m), f"float64 value {i}") for i, m in enumerate(markers)]
        if any((o - 4) % 8 for o in f64):
            raise RuntimeError("CDR template: a float64 field is not 8-byte aligned")
        self._f64_index = (np.array(f64, dtype=np.intp) - 4) // 8
        self._sec_at = self._nsec_at = None
        if stamp is not None:
            self._sec_at = _find_one(raw, struct.pack("<I", _SEC_MARK), "the stamp's sec")
            self._nsec_at = _find_one(raw, struct.pack("<I", _NSEC_MARK), "the stamp's nanosec")
        u8 = []
        for path, s in zip(u8_fields, u8_sizes):
            for i in range(1 if s is None else s):
                u8.append(self._locate_u8(msg, path, s, i, serialize_message))
        self._u8_index = np.array(u8, dtype=np.intp)
        self.n_f64, self.n_u8 = n, len(u8)
        self._buf = bytearray(raw)
        self._f64 = np.frombuffer(self._buf, dtype="<f8", offset=4, count=(len(raw) - 4) // 8)
        self._u8 = np.frombuffer(self._buf, dtype=np.uint8)

    @staticmethod
    def _exact(raw: bytes, msg_type) -> bytes:
        """The message's own bytes: rclpy's serialiser may return a few bytes more than the message
        (a sensor_msgs/JointState of 40 joints came with 4 extra), which a strict reader such as
        rosbags refuses; the message ends where the shortest prefix still deserialises."""
        from rclpy.serialization import deserialize_message

        n = len(raw)
        while n > 4 and len(raw) - n < 8:
            try:
                deserialize_message(raw[:n - 1], msg_type)
            except Exception:  # noqa: BLE001 - rclpy raises its RMWError: the message needs byte n - 1
                break
            n -= 1
        return raw[:n]

    @staticmethod
    def _locate_u8(msg, path, size, i, serialize_message) -> int:
        """The byte of element ``i`` of a bool/uint8 field: 1 when only it is set, 0 when none is.

        The padding bytes of rclpy's serialisation are not initialised, so a
        byte that merely differs between two serialisations may be padding:
        only the byte that follows the field in several pairs counts.
        """
        off = False if size is None else [False] * size
        on = True if size is None else [j == i for j in range(size)]
        found = None
        for _ in range(4):
            _set(msg, path, off)
            a = np.frombuffer(serialize_message(msg), dtype=np.uint8)
            _set(msg, path, on)
            b = np.frombuffer(serialize_message(msg), dtype=np.uint8)
            if len(a) != len(b):
                raise RuntimeError(f"CDR template: {path} changes the layout")
            hits = set(np.flatnonzero((a == 0) & (b == 1)).tolist())
            found = hits if found is None else found & hits
        _set(msg, path, off)
        if len(found) != 1:
            raise RuntimeError(f"CDR template: cannot locate {path}[{i}]")
        return found.pop()

    def __len__(self) -> int:
        """Size of the serialised message [bytes]."""
        return len(self._buf)

    def serialize(self, stamp_ns: int | None = None, f64=None, u8=None) -> bytes:
        """The CDR bytes with the stamp [ns], the float64 values (``n_f64``, in field order) and the
        bool/uint8 values (``n_u8``) written; a value not given keeps the last one written."""
        if f64 is not None:
            v = np.asarray(f64, dtype=np.float64).reshape(-1)
            if v.size != self.n_f64:
                raise ValueError(f"need {self.n_f64} float64 values, got {v.size}")
            self._f64[self._f64_index] = v
        if u8 is not None:
            b = np.asarray(u8).reshape(-1)
            if b.size != self.n_u8:
                raise ValueError(f"need {self.n_u8} bool/uint8 values, got {b.size}")
            self._u8[self._u8_index] = b.astype(np.uint8)
        if stamp_ns is not None:
            if self._sec_at is None:
                raise ValueError("this template has no stamp")
            sec, nsec = divmod(int(stamp_ns), 1_000_000_000)
            struct.pack_into("<i", self._buf, self._sec_at, sec)
            struct.pack_into("<I", self._buf, self._nsec_at, nsec)
        return bytes(self._buf)


def read_stamped_f64(raw: bytes, count: int, strings_after_header: int = 0) -> tuple[int, tuple]:
    """(header stamp [ns], the first ``count`` float64 values after the header) of serialised bytes.

    For a message that starts with a std_msgs/Header, followed by
    ``strings_after_header`` strings (nav_msgs/Odometry: 1, its
    child_frame_id) and then float64 fields: Odometry with ``count=7`` gives
    the pose (position x, y, z, orientation x, y, z, w); FluidPressure and
    SupplyFlow with ``count=1`` their value. Raises ValueError on bytes too
    short for that.
    """
    if len(raw) < 16:
        raise ValueError("not a serialised message with a header: too short")
    e = "<" if raw[1] == 1 else ">"
    sec, nsec = struct.unpack_from(e + "iI", raw, 4)
    at = 12
    for _ in range(1 + strings_after_header):       # header.frame_id, then the strings after the header
        at += (-(at - 4)) % 4
        (n,) = struct.unpack_from(e + "I", raw, at)
        at += 4 + n
    at += (-(at - 4)) % 8
    if at + 8 * count > len(raw):
        raise ValueError("serialised message too short for the fields asked for")
    return sec * 1_000_000_000 + nsec, struct.unpack_from(f"{e}{count}d", raw, at)
