"""Geometry of the PyBullet soft-quadruped model, generated from :class:`SimConfig`.

ROS-free, numpy only (plus the URDF text). Conventions:

Robot frame {O_R} (eq. 10): x forward, y left, z up (REP-103); the origin is
the centre of the front coupler, i.e. the front end of the body module. The
``base_link`` of the simulator is this front coupler.

Module frames {O_j} (eq. 10, module order FR, FL, BL, BR, B): +Z_j along the
unbent module, +X_j towards PMA 1. From eq. (10a)-(10c):

* FR (10a, R_X(pi/2) R_Z(-pi/2)):  X_j = -z (down), Y_j = +x (forward), Z_j = -y.
* FL (10b, R_X(-pi/2) R_Z(pi/2)):  X_j = -z (down), Y_j = -x (backward), Z_j = +y.
* B  (10c, R_Y(-pi/2) R_Z(pi)):    X_j = -z (down), Y_j = -y (right),   Z_j = -x.

Eqs. (10d)/(10e) taken literally (T_Limb5 times the front-limb rotations,
with T_Limb5's rotation applied on top) would put limb 3 on the *right*
and give the back limbs X_j = forward. We therefore use the consistent
choice (documented, tested): each back limb has the same orientation,
relative to the back end of the body module, as its front counterpart has
relative to the front end, i.e. ``T_BL = T_B(q_B, xi=1) R_B^T R_FL`` and
``T_BR = T_B(q_B, xi=1) R_B^T R_FR``; with a straight body BL is mounted like
FL (pointing +y) and BR like FR (pointing -y).

Couplers: Table II's body is 32 cm long and 54 cm wide, the modules 24 cm, so
each coupler is a box (L_M - L)/2 = 4 cm long, W_M - 2L = 6 cm wide and h =
4 cm high, with mass (M - 5m)/2 = 0.05 kg. The limb bases sit on the coupler's
side faces (+-3 cm in y), the body module starts at its back face; eq. (5)
holds in each module's own base frame, the couplers only offset the bases.

Discretisation (Sec. IV-B): each module is ``n`` = 8 rigid discs of length
l = L/n. One revolute joint per disc (at the disc's proximal end, s = k l),
axes alternating X_j (k even) and Y_j (k odd) as in SoMo, so 8 joints per
module, 40 in all. A constant-curvature bend (theta, phi) is a rotation by phi
about the in-plane axis a = (-sin theta, cos theta, 0) (eq. 4), spread over the
joints with weights w_k:

    q_k = w_k * phi * a_axis(k),   a_x = -sin(theta), a_y = cos(theta)
    w_k = 2/n for the Y joints; 1/n for the first X joint (k = 0, at the base,
          which only covers half a 2l-segment) and 2/n for the other X joints.

This mid-point rule puts the heel within a few mm of eq. (5) (see
:func:`heel_position_error`; the tests bound it).

Stiffness and damping: the bending torque of eq. (9), M = K_b phi, is
distributed over the joints so that each joint is a torsion spring of
stiffness k_k = K_b / w_k and damping c_k = C_b / w_k (C_b the module
bending damping, ``SimConfig.module_damping_nms_per_rad``). A pure moment M
then deflects joint k by w_k M / K_b, i.e. the deflection has the same shape
as a commanded bend and phi = M / K_b (eq. 9); for the paper's module that is
4 K_b = 4.72 N*m/rad per joint (9.44 at the first X joint).
"""
from __future__ import annotations

import math

import numpy as np
from scipy.spatial.transform import Rotation

from soft_quad_core.constants import BL, BR, FL, FR, LIMBS, MODULE_NAMES, B  # noqa: F401 (LIMBS: M.LIMBS)

from .config import SimConfig


def _rx(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _ry(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


# Mount rotations of eq. (10a)-(10c) (module frame -> robot frame).
R_FR = _rx(math.pi / 2) @ _rz(-math.pi / 2)
R_FL = _rx(-math.pi / 2) @ _rz(math.pi / 2)
R_B = _ry(-math.pi / 2) @ _rz(math.pi)


def coupler_size(cfg: SimConfig) -> tuple[float, float, float]:
    """(length x, width y, height z) of each coupler box [m]."""
    return ((cfg.body_length_m - cfg.module_length_m) / 2.0,
            cfg.body_width_m - 2.0 * cfg.module_length_m,
            cfg.body_height_m)


def joint_axes(n: int) -> list[str]:
    """Axis ('x' or 'y') of joint k = 0..n-1 of a module."""
    return ["x" if k % 2 == 0 else "y" for k in range(n)]


def joint_weights(n: int) -> np.ndarray:
    """Share w_k of the bend phi taken by joint k (see module docstring)."""
    w = np.full(n, 2.0 / n)
    w[0] = 1.0 / n
    return w


def curves_to_joint_angles(theta, phi, n: int) -> np.ndarray:
    """Joint angles (..., n) of one module for curve parameters (theta, phi) (eq. 4)."""
    theta = np.asarray(theta, dtype=float)
    phi = np.asarray(phi, dtype=float)
    w = joint_weights(n)
    is_x = np.array([a == "x" for a in joint_axes(n)])
    ax = np.where(is_x, -np.sin(theta)[..., None], np.cos(theta)[..., None])
    return w * phi[..., None] * ax


def module_chain_fk(q: np.ndarray, length: float) -> tuple[np.ndarray, np.ndarray]:
    """Tip position and rotation of one module chain (joint angles q, (n,)) in {O_j}."""
    n = len(q)
    seg = length / n
    R = np.eye(3)
    p = np.zeros(3)
    for k, (qk, a) in enumerate(zip(q, joint_axes(n))):
        if k > 0:
            p = p + R @ np.array([0.0, 0.0, seg])
        R = R @ (_rx(qk) if a == "x" else _ry(qk))
    p = p + R @ np.array([0.0, 0.0, seg])
    return p, R


def cc_point(theta: float, phi: float, length: float, xi: float = 1.0) -> np.ndarray:
    """Constant-curvature point of eq. (5) in {O_j} (phi -> 0 limit handled)."""
    if abs(phi) < 1e-9:
        return np.array([0.0, 0.0, xi * length])
    k = length / phi
    return np.array([k * math.cos(theta) * (1 - math.cos(xi * phi)),
                     k * math.sin(theta) * (1 - math.cos(xi * phi)),
                     k * math.sin(xi * phi)])


def heel_position_error(theta: float, phi: float, cfg: SimConfig | None = None) -> float:
    """|chain tip - eq. (5) heel| [m] of the discretised module (kinematics only)."""
    cfg = cfg or SimConfig()
    q = curves_to_joint_angles(theta, phi, cfg.discs_per_module)
    p, _ = module_chain_fk(q, cfg.module_length_m)
    return float(np.linalg.norm(p - cc_point(theta, phi, cfg.module_length_m)))


def cc_transform(theta: float, phi: float, length: float) -> np.ndarray:
    """4x4 HTM of eq. (4) at xi = 1."""
    T = np.eye(4)
    axis = np.array([-math.sin(theta), math.cos(theta), 0.0])
    T[:3, :3] = Rotation.from_rotvec(axis * phi).as_matrix()
    T[:3, 3] = cc_point(theta, phi, length)
    return T


def module_base_frames(cfg: SimConfig, theta_b: float = 0.0, phi_b: float = 0.0) -> np.ndarray:
    """(5, 4, 4) base frames {O_j} of FR, FL, BL, BR, B in the robot frame, with the couplers.

    Ideal constant-curvature body (eq. 4) with curve (theta_b, phi_b); see the
    module docstring for the back-limb choice.
    """
    cx, cy, _ = coupler_size(cfg)
    T = np.zeros((5, 4, 4))
    for j in range(5):
        T[j] = np.eye(4)
    T[FR, :3, :3] = R_FR
    T[FR, :3, 3] = [0.0, -cy / 2, 0.0]
    T[FL, :3, :3] = R_FL
    T[FL, :3, 3] = [0.0, cy / 2, 0.0]
    T[B, :3, :3] = R_B
    T[B, :3, 3] = [-cx / 2, 0.0, 0.0]
    # back coupler centre: body tip + cx/2 along the tip's Z, oriented R_B^T w.r.t. the tip
    tip = T[B] @ cc_transform(theta_b, phi_b, cfg.module_length_m)
    back = np.eye(4)
    back[:3, 3] = [0.0, 0.0, cx / 2]
    back[:3, :3] = R_B.T
    C = tip @ back
    for j, R, y in ((BL, R_FL, cy / 2), (BR, R_FR, -cy / 2)):
        M = np.eye(4)
        M[:3, :3] = R
        M[:3, 3] = [0.0, y, 0.0]
        T[j] = C @ M
    return T


# ---------------------------------------------------------------------------
# URDF
# ---------------------------------------------------------------------------
def _fmt(v) -> str:
    return " ".join(f"{float(x):.9g}" for x in v)


def _rpy(R: np.ndarray) -> np.ndarray:
    """URDF fixed-axis roll-pitch-yaw of R = R_z(yaw) R_y(pitch) R_x(roll) (gimbal lock handled)."""
    pitch = math.asin(max(-1.0, min(1.0, -R[2, 0])))
    if abs(R[2, 0]) < 1.0 - 1e-9:
        roll = math.atan2(R[2, 1], R[2, 2])
        yaw = math.atan2(R[1, 0], R[0, 0])
    else:  # pitch = +-pi/2: only roll -+ yaw is defined; put it all in roll
        yaw = 0.0
        roll = math.atan2(-R[1, 2], R[1, 1])
    return np.array([roll, pitch, yaw])


def _inertial(mass, com, ixx, iyy, izz) -> str:
    return (f'<inertial><origin xyz="{_fmt(com)}" rpy="0 0 0"/><mass value="{mass:.9g}"/>'
            f'<inertia ixx="{ixx:.9g}" ixy="0" ixz="0" iyy="{iyy:.9g}" iyz="0" izz="{izz:.9g}"/></inertial>')


def joint_names(cfg: SimConfig) -> list[str]:
    """Names of the 40 revolute joints, module-major (FR, FL, BL, BR, B), k = 0..n-1."""
    n = cfg.discs_per_module
    return [f"{MODULE_NAMES[j]}_j{k}_{a}" for j in range(5) for k, a in enumerate(joint_axes(n))]


def colliding_discs(cfg: SimConfig, module: int) -> list[int]:
    """Disc indices of a module that get a collision shape (can touch the ground).

    Limbs: the two distal discs (the heel, incl. strongly curled poses); the
    body module: every disc (a falling robot lands on its belly). The upper
    limb discs never reach the floor before the body does, so they have none.
    """
    n = cfg.discs_per_module
    if module == B:
        return list(range(n))
    return [n - 2, n - 1]


def link_tree(cfg: SimConfig) -> list[tuple[str, str]]:
    """(link, parent link) of every link of :func:`build_urdf`, in its order; the root's parent is ''.

    Root ``base_link`` (front coupler), then FR, FL and B's discs, ``back_coupler``
    (fixed to B's last disc), BL's and BR's discs.
    """
    n = cfg.discs_per_module
    out = [("base_link", "")]

    def chain(j, parent):
        name = MODULE_NAMES[j]
        for k in range(n):
            out.append((f"{name}_disc{k}", parent if k == 0 else f"{name}_disc{k - 1}"))

    chain(FR, "base_link")
    chain(FL, "base_link")
    chain(B, "base_link")
    out.append(("back_coupler", f"B_disc{n - 1}"))
    chain(BL, "back_coupler")
    chain(BR, "back_coupler")
    return out


def build_urdf(cfg: SimConfig) -> str:
    """URDF text of the quadruped (root link ``base_link`` = front coupler)."""
    cfg.validate()
    n = cfg.discs_per_module
    L, r = cfg.module_length_m, cfg.module_radius_m
    seg = L / n
    md = cfg.module_mass_kg / n
    cx, cy, cz = coupler_size(cfg)
    mc = cfg.coupler_mass_kg
    s = cfg.disc_inertia_scale
    cs = cfg.coupler_inertia_scale
    i_t = s * md * (3 * r * r + seg * seg) / 12.0
    i_a = s * md * r * r / 2.0
    out = ['<?xml version="1.0"?>', '<robot name="soft_quad">']

    def box_link(name):
        ib = (cs * mc * (cy * cy + cz * cz) / 12, cs * mc * (cx * cx + cz * cz) / 12,
              cs * mc * (cx * cx + cy * cy) / 12)
        return (f'<link name="{name}">{_inertial(mc, (0, 0, 0), *ib)}'
                f'<visual><geometry><box size="{_fmt((cx, cy, cz))}"/></geometry>'
                f'<material name="coupler"><color rgba="0.3 0.3 0.35 1"/></material></visual>'
                f'<collision><geometry><box size="{_fmt((cx, cy, cz))}"/></geometry></collision></link>')

    out.append(box_link("base_link"))

    def chain(j, parent, xyz, rpy):
        name = MODULE_NAMES[j]
        coll = set(colliding_discs(cfg, j))
        prev = parent
        for k, a in enumerate(joint_axes(n)):
            link = f"{name}_disc{k}"
            vis = (f'<visual><origin xyz="0 0 {seg / 2:.9g}"/><geometry><cylinder radius="{r:.9g}" '
                   f'length="{seg * 0.95:.9g}"/></geometry><material name="m{name}"><color '
                   f'rgba="{"0.9 0.5 0.2 1" if j != B else "0.2 0.5 0.9 1"}"/></material></visual>')
            col = ""
            if k in coll:
                zc = seg - r if (k == n - 1 and j != B) else seg / 2
                col = (f'<collision><origin xyz="0 0 {zc:.9g}"/><geometry><sphere radius="{r:.9g}"/>'
                       f'</geometry></collision>')
            out.append(f'<link name="{link}">{_inertial(md, (0, 0, seg / 2), i_t, i_t, i_a)}{vis}{col}</link>')
            o_xyz, o_rpy = (xyz, rpy) if k == 0 else ((0, 0, seg), (0, 0, 0))
            axis = "1 0 0" if a == "x" else "0 1 0"
            out.append(f'<joint name="{name}_j{k}_{a}" type="continuous"><parent link="{prev}"/>'
                       f'<child link="{link}"/><origin xyz="{_fmt(o_xyz)}" rpy="{_fmt(o_rpy)}"/>'
                       f'<axis xyz="{axis}"/><dynamics damping="0" friction="0"/></joint>')
            prev = link
        return prev

    frames = module_base_frames(cfg)
    for j in (FR, FL, B):
        chain(j, "base_link", frames[j, :3, 3], _rpy(frames[j, :3, :3]))
    last_body = f"B_disc{n - 1}"
    out.append(box_link("back_coupler"))
    out.append(f'<joint name="back_coupler_fixed" type="fixed"><parent link="{last_body}"/>'
               f'<child link="back_coupler"/><origin xyz="0 0 {seg + cx / 2:.9g}" '
               f'rpy="{_fmt(_rpy(R_B.T))}"/></joint>')
    chain(BL, "back_coupler", (0, cy / 2, 0), _rpy(R_FL))
    chain(BR, "back_coupler", (0, -cy / 2, 0), _rpy(R_FR))
    out.append("</robot>")
    return "\n".join(out)
