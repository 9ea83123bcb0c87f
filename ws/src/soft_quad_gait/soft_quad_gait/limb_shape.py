"""The commanded constant-curvature shape of the robot as URDF link transforms (ROS-free).

On the real robot nothing measures the limbs' shape, but the commanded one is
known: module j bends along a constant-curvature arc (theta_j, phi_j), eq. (4),
with its centreline points at eq. (5). :class:`CurveShape` places the links of
the soft_quad URDF (``soft_quad_sim urdf``; links ``<M>_disc<k>``, k = 0..n-1,
for the modules FR, FL, BL, BR, B, the couplers ``base_link`` and
``back_coupler``) on those arcs, so that RViz or Foxglove shows the commanded
shape with the same model as the simulation:

* disc k of a module is the frame T_j(q, xi = k/n) of eq. (4)
  (:func:`soft_quad_gait.kinematics.limb_transform`) in the module's base
  frame {O_j}; each disc is published in its URDF parent's frame, disc 0 at
  the URDF mount (the module's first joint origin);
* ``back_coupler`` follows the body module's tip T_B(q_B, xi = 1) with the
  URDF's fixed mount beyond the last disc (the URDF puts it one disc length
  along that disc's axis, here the tip frame takes that disc length).

The geometry (discs per module n, disc length, mounts) is read from the URDF
text, so the shape fits whatever SimConfig built it.
"""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np

from soft_quad_core.constants import MODULE_NAMES, B
from soft_quad_core.curves import validate_limb_curves
from soft_quad_core.frames import quat_from_matrix

from .kinematics import limb_transform, rot_x, rot_y, rot_z


def _origin(joint: ET.Element) -> np.ndarray:
    """4x4 transform of a URDF joint's <origin xyz rpy> (fixed-axis roll, pitch, yaw)."""
    o = joint.find("origin")
    xyz = [float(v) for v in (o.get("xyz", "0 0 0") if o is not None else "0 0 0").split()]
    rpy = [float(v) for v in (o.get("rpy", "0 0 0") if o is not None else "0 0 0").split()]
    T = rot_z(rpy[2]) @ rot_y(rpy[1]) @ rot_x(rpy[0])
    T[:3, 3] = xyz
    return T


def _inv(T: np.ndarray) -> np.ndarray:
    """Inverse of rigid transforms (..., 4, 4)."""
    R = np.swapaxes(T[..., :3, :3], -1, -2)
    out = np.zeros_like(T)
    out[..., :3, :3] = R
    out[..., :3, 3] = -np.einsum("...ij,...j->...i", R, T[..., :3, 3])
    out[..., 3, 3] = 1.0
    return out


class CurveShape:
    """Link transforms of the commanded shape, from the URDF of the robot.

    ``links``/``parents``: every non-root URDF link (URDF order) and its parent;
    :meth:`transforms` gives their poses in the parents' frames.
    """

    def __init__(self, urdf_text: str):
        try:
            root = ET.fromstring(urdf_text)
        except ET.ParseError as e:
            raise ValueError(f"robot description is not valid XML: {e}") from None
        joints = {}
        for j in root.findall("joint"):
            if j.find("child") is None or j.find("parent") is None:
                raise ValueError(f"robot description: joint {j.get('name')!r} lacks its parent or child")
            joints[j.find("child").get("link")] = j
        n = 0
        while f"FR_disc{n}" in joints:
            n += 1
        if n < 2:
            raise ValueError("robot description has no soft_quad module chains (links FR_disc0, FR_disc1, ...)")
        self.n = n
        for m in MODULE_NAMES:
            for k in range(n):
                if f"{m}_disc{k}" not in joints:
                    raise ValueError(f"robot description lacks link {m}_disc{k}")
        if "back_coupler" not in joints:
            raise ValueError("robot description lacks link back_coupler")
        self.disc_length_m = float(_origin(joints["FR_disc1"])[2, 3])
        if not (math.isfinite(self.disc_length_m) and self.disc_length_m > 0):
            raise ValueError("robot description: the discs' joint origins are not along +z")
        self.module_length_m = n * self.disc_length_m
        self.links, self.parents, mounts = [], [], []
        for j in joints.values():
            child = j.find("child").get("link")
            self.links.append(child)
            self.parents.append(j.find("parent").get("link"))
            mounts.append(_origin(j))
        self._mounts = np.array(mounts)
        self._row = {name: i for i, name in enumerate(self.links)}
        # the back coupler's mount seen from B's tip frame (the URDF's is seen from B's last disc frame)
        to_tip = np.eye(4)
        to_tip[2, 3] = -self.disc_length_m
        self._back_from_tip = to_tip @ self._mounts[self._row["back_coupler"]]
        self._xi = np.arange(n + 1) / n

    def transforms(self, theta, phi) -> tuple[np.ndarray, np.ndarray]:
        """Positions (N, 3) and quaternions (N, 4; x, y, z, w) of :attr:`links` in their parents' frames.

        theta, phi: the five modules' curves (FR, FL, BL, BR, B), checked as
        the LimbCurves contract requires (ValueError otherwise).
        """
        th, ph = validate_limb_curves(theta, phi)
        # T[j, k]: disc k's frame (k = n: the tip) in module j's base frame, eq. (4)
        T = limb_transform(th[:, None], ph[:, None], self._xi[None, :], self.module_length_m)
        step = _inv(T[:, :-1]) @ T[:, 1:]          # disc k-1 -> disc k (k = 1..n; n = the tip)
        out = self._mounts.copy()
        n = self.n
        for j, m in enumerate(MODULE_NAMES):
            rows = [self._row[f"{m}_disc{k}"] for k in range(1, n)]
            out[rows] = step[j, :-1]
        out[self._row["back_coupler"]] = step[B, -1] @ self._back_from_tip
        return out[:, :3, 3].copy(), quat_from_matrix(out[:, :3, :3])
