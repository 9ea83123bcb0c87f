"""Frame trees as arrays (ROS-free, numpy only): what a ``/tf`` publisher needs.

A tree of L frames is given as a list of parent names (or indices); poses are
arrays of positions (L, 3) and unit quaternions (L, 4) in ROS order
(x, y, z, w). Everything is vectorised over the frames: one TF message of the
whole robot costs a few numpy calls, not a Python loop over links.
"""
from __future__ import annotations

import numpy as np


def quat_conj(q) -> np.ndarray:
    """Conjugate (the inverse of a unit quaternion), (..., 4) x, y, z, w."""
    q = np.asarray(q, dtype=float)
    return q * np.array([-1.0, -1.0, -1.0, 1.0])


def quat_mul(a, b) -> np.ndarray:
    """Hamilton product a * b of quaternions (..., 4) in x, y, z, w order."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    ax, ay, az, aw = np.moveaxis(a, -1, 0)
    bx, by, bz, bw = np.moveaxis(b, -1, 0)
    return np.stack([aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw,
                     aw * bw - ax * bx - ay * by - az * bz], axis=-1)


def quat_rotate(q, v) -> np.ndarray:
    """Rotate vectors v (..., 3) by unit quaternions q (..., 4)."""
    q = np.asarray(q, dtype=float)
    v = np.asarray(v, dtype=float)
    u, w = q[..., :3], q[..., 3:4]
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def quat_from_matrix(R) -> np.ndarray:
    """Unit quaternion(s) (..., 4; x, y, z, w, w >= 0) of rotation matrices (..., 3, 3)."""
    R = np.asarray(R, dtype=float)
    m00, m11, m22 = R[..., 0, 0], R[..., 1, 1], R[..., 2, 2]
    q = np.stack([np.sqrt(np.maximum(0.0, 1 + m00 - m11 - m22)),
                  np.sqrt(np.maximum(0.0, 1 - m00 + m11 - m22)),
                  np.sqrt(np.maximum(0.0, 1 - m00 - m11 + m22)),
                  np.sqrt(np.maximum(0.0, 1 + m00 + m11 + m22))], axis=-1) / 2.0
    q[..., 0] = np.copysign(q[..., 0], R[..., 2, 1] - R[..., 1, 2])
    q[..., 1] = np.copysign(q[..., 1], R[..., 0, 2] - R[..., 2, 0])
    q[..., 2] = np.copysign(q[..., 2], R[..., 1, 0] - R[..., 0, 1])
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def parent_indices(names, parents) -> np.ndarray:
    """Index of each frame's parent in ``names`` (-1 for a parent outside the list, e.g. the root's)."""
    index = {n: i for i, n in enumerate(names)}
    return np.array([index.get(p, -1) for p in parents], dtype=int)


def relative_to_parents(pos, quat, parent_idx) -> tuple[np.ndarray, np.ndarray]:
    """Poses of each frame in its parent's frame, from poses in a common frame.

    ``pos`` (L, 3), ``quat`` (L, 4) in the common (world) frame; ``parent_idx``
    (L,) from :func:`parent_indices`. Frames whose parent index is -1 keep
    their common-frame pose (e.g. ``base_link`` in ``odom``). Written out
    component by component (R(q_p)^T (p - p_p) and conj(q_p) q): about half
    the numpy calls of the general quaternion functions, for the sim's /tf.
    """
    pos = np.asarray(pos, dtype=float)
    quat = np.asarray(quat, dtype=float)
    pi = np.asarray(parent_idx, dtype=int)
    root = pi < 0
    j = np.where(root, 0, pi)
    qp = quat[j]
    qp[root] = (0.0, 0.0, 0.0, 1.0)
    d = pos - pos[j]
    d[root] = pos[root]
    x, y, z, w = qp.T
    dx, dy, dz = d.T
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz, wx, wy, wz = x * y, x * z, y * z, w * x, w * y, w * z
    rel_p = np.empty_like(d)
    rel_p[:, 0] = (1 - 2 * (yy + zz)) * dx + 2 * (xy + wz) * dy + 2 * (xz - wy) * dz
    rel_p[:, 1] = 2 * (xy - wz) * dx + (1 - 2 * (xx + zz)) * dy + 2 * (yz + wx) * dz
    rel_p[:, 2] = 2 * (xz + wy) * dx + 2 * (yz - wx) * dy + (1 - 2 * (xx + yy)) * dz
    bx, by, bz, bw = quat.T
    rel_q = np.empty_like(quat)          # conj(qp) * quat
    rel_q[:, 0] = w * bx - x * bw - y * bz + z * by
    rel_q[:, 1] = w * by + x * bz - y * bw - z * bx
    rel_q[:, 2] = w * bz - x * by + y * bx - z * bw
    rel_q[:, 3] = w * bw + x * bx + y * by + z * bz
    return rel_p, rel_q


def compose_to_root(rel_pos, rel_quat, parent_idx) -> tuple[np.ndarray, np.ndarray]:
    """The inverse of :func:`relative_to_parents`: parent-relative poses -> poses in the root's frame.

    Parents must come before their children (as in a URDF link list).
    """
    rel_pos = np.asarray(rel_pos, dtype=float)
    rel_quat = np.asarray(rel_quat, dtype=float)
    pos = rel_pos.copy()
    quat = rel_quat.copy()
    for i, p in enumerate(np.asarray(parent_idx, dtype=int)):
        if p >= 0:
            if p >= i:
                raise ValueError(f"frame {i}'s parent {p} comes after it")
            pos[i] = pos[p] + quat_rotate(quat[p], rel_pos[i])
            quat[i] = quat_mul(quat[p], rel_quat[i])
    return pos, quat
