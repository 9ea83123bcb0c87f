"""MJCF of the soft quadruped for the MuJoCo engine, generated from :class:`SimConfig` like the URDF.

The same robot as :func:`soft_quad_sim.model.build_urdf` (geometry in
:mod:`soft_quad_sim.model`): the front coupler ``base_link`` on a free joint;
per module 8 discs of mass m/8 on hinge joints with axes alternating
X_j / Y_j, nested as a chain; the module base frames of eq. (10)
(:func:`soft_quad_sim.model.module_base_frames`); the back coupler welded to
the body module's last disc, the back limbs mounted on it. Masses, centres of
mass and rotational inertias are those of the URDF, including the numerical
inertia scales (``disc_inertia_scale``, ``coupler_inertia_scale``), and the
joints have no damping or friction of their own, as in the URDF.

Collision: only what collides in the PyBullet model
(:func:`soft_quad_sim.model.colliding_discs`): the couplers' boxes, spheres
of the disc radius on the two distal discs of each limb and on every disc of
the body module. PyBullet does not collide the links of one multibody with
each other, so the robot's geoms collide with the floor only (contype 2 /
conaffinity 1 against the floor's 1 / 2). The discs' visual cylinders do not
collide; the engine steps the model without them (``build_mjcf(cfg, visual=False)``)
and draws with the full one.

Ground: the terrain of ``SimConfig.terrain`` (:func:`terrain_geoms`, the
PyBullet engine's ground as MuJoCo geoms: a plane, tilted for a slope; box
geoms for clutter; an hfield for rough ground), all of them with the floor's
collision bits and friction.

Friction: mu_eff = the ground's mu (``SimConfig.ground_mu``) x ``friction_boost`` (the paper's +8 %). PyBullet
multiplies the floor's mu_eff by the links' 1.0; MuJoCo takes the larger of
the two geoms' coefficients unless one geom has priority, so the floor has
``priority`` 1 and its mu_eff is used. Sliding friction only (condim 3; the
PyBullet model has no spinning or rolling friction), elliptic friction cones
(Bullet's default is its implicit cone, not a pyramid).

Actuation (``control_mode``):

* ``position``: the PyBullet motors' constraint, rebuilt from MuJoCo
  elements. Bullet's POSITION_CONTROL motor is a velocity-level constraint row
  that asks for the joint velocity v* = position_gain (u - q) / dt +
  (1 - velocity_gain) qdot (the whole position error in one step at the
  default gains 1 / 1) with a force bounded by the eq. (9) cap K_b phi_max,
  solved together with the contacts. MuJoCo's actuators are forces computed
  before the solve and would need a stiffness that 19 g discs at dt = 1/240 s
  cannot take under a 3.7 N*m clamp (measured: a clamped PD servo with
  kp >= 50 N*m/rad blows up on a step command; one stable at this dt is
  10-20x softer than the motors). So every joint gets a friction loss = the
  eq. (9) cap (``frictionloss``): MuJoCo's friction loss is a velocity-level
  constraint row with a bounded force, solved with the contacts, whose
  reference acceleration is aref = -B qdot (it asks for qdot = 0). Before
  each solve the engine shifts that reference by B v*
  (:meth:`soft_quad_sim.mujoco_engine.MuJoCoSim._advance_servo`, between
  ``mj_step1`` and ``mj_step2``), so each row asks for the joint velocity v*
  with at most K_b phi_max: the motor's row, with no extra degrees of
  freedom. The row's impedance (``mujoco_servo_impedance``, 0.99: the share
  of the velocity error removed per step) and time constant 2 dt (the
  shortest MuJoCo resolves) make it as stiff as the solver allows.
* ``spring``: one ``general`` actuator per joint, tau = k (u - q) - c qdot
  with k = K_b / w_k, c = C_b / w_k and no force limit: eq. (9) distributed
  over the joints, as in the PyBullet spring mode (MuJoCo integrates the
  damping implicitly, PyBullet explicitly). ``actuator_lag_s`` = T > 0 passes
  the target through a first-order filter (``filterexact``, applied before
  the force: ``actearly``), the PyBullet engine's exact discretisation.

Solver: Newton (100 iterations at most, tolerance 1e-8); integration
semi-implicit Euler in position mode (no joint damping and no actuators
there, so ``implicitfast`` would solve the same equations with one more
factorisation) with sparse constraint Jacobians, ``implicitfast`` in spring
mode (implicit damping); soft contacts with time constant
``mujoco_contact_timeconst_s`` and damping ratio 1 (critically damped, no
bounce, so ``restitution`` must be 0 for this engine).
"""
from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from . import model as M
from .config import SimConfig

#: collision bits: robot geoms (contype 2, conaffinity 1) touch the floor (1, 2), not each other
ROBOT_CONTYPE, ROBOT_CONAFFINITY = 2, 1
FLOOR_CONTYPE, FLOOR_CONAFFINITY = 1, 2
#: Newton solver settings
SOLVER_ITERATIONS = 100
SOLVER_TOLERANCE = 1e-8
#: order of the modules in the body tree (depth first); the joints' dofs are in this order
TREE_ORDER = (M.FR, M.FL, M.B, M.BL, M.BR)


def _f(v) -> str:
    return " ".join(f"{float(x):.9g}" for x in np.ravel(v))


def _quat(R: np.ndarray) -> str:
    """MJCF quaternion (w x y z) of a rotation matrix."""
    x, y, z, w = Rotation.from_matrix(R).as_quat()
    return _f((w, x, y, z))


def tree_order(names: list[str]) -> list[str]:
    """Joint names (module-major, FR..B) in the order of the MJCF body tree."""
    n = len(names) // 5
    return [names[j * n + k] for j in TREE_ORDER for k in range(n)]


def spring_gains(cfg: SimConfig) -> tuple[np.ndarray, np.ndarray]:
    """(k (40,), c (40,)) of the spring mode's joint actuators: K_b / w_k and C_b / w_k (eq. 9 distributed)."""
    w = np.tile(M.joint_weights(cfg.discs_per_module), 5)
    return cfg.bending_stiffness_nm_per_rad / w, cfg.module_damping_nms_per_rad / w


def _ground(cfg: SimConfig) -> str:
    """Attributes every ground geom shares: the ground's friction (with priority) and the floor's collision bits."""
    return (f'friction="{cfg.mu_effective:.9g} 0 0" priority="1" contype="{FLOOR_CONTYPE}" '
            f'conaffinity="{FLOOR_CONAFFINITY}"')


def terrain_assets(cfg: SimConfig) -> list[str]:
    """Asset lines of the terrain: the rough kind's hfield (heights normalised to [0, 1], MuJoCo's convention)."""
    t = cfg.terrain
    if t.kind != "rough":
        return []
    hf = t.heightfield()
    n = hf.shape[0]
    lo, span = float(hf.min()), float(hf.max() - hf.min())
    data = (hf - lo) / span if span > 0 else np.zeros_like(hf)
    half = (n - 1) / 2 * t.resolution_m
    # MuJoCo's hfield: column j at x = -half + j * res; the elevation attribute's first row is at
    # y = +half (MuJoCo flips it, as for an image), so the (y, x) grid goes in with its rows reversed
    return [f'    <hfield name="rough" nrow="{n}" ncol="{n}" size="{half:.9g} {half:.9g} {max(span, 1e-9):.9g} 0.05" '
            f'elevation="{" ".join(f"{v:.7g}" for v in data[::-1].ravel())}"/>',
            '    <material name="rough" rgba="0.6 0.55 0.45 1"/>',
            '    <material name="box" rgba="0.55 0.45 0.35 1"/>']


def terrain_geoms(cfg: SimConfig) -> list[str]:
    """Worldbody geoms of the terrain (``SimConfig.terrain``), the same ground as the PyBullet engine's.

    flat: the plane z = 0; slope: that plane with its normal along the terrain's normal (through the
    origin); clutter: the plane and one box geom per box; rough: the hfield on the plane z = min(height).
    """
    t = cfg.terrain
    g = _ground(cfg)
    if t.kind == "slope":
        nx, ny, nz = t.normal
        return [f'    <geom name="floor" type="plane" size="0 0 0.05" material="floor" zaxis="{_f((nx, ny, nz))}" '
                f'{g}/>']
    if t.kind == "rough":
        return [f'    <geom name="floor" type="plane" size="0 0 0.05" material="floor" pos="0 0 {t.base_plane_z:.9g}" '
                f'{g}/>',
                f'    <geom name="rough" type="hfield" hfield="rough" material="rough" pos="0 0 {t.base_plane_z:.9g}" '
                f'{g}/>']
    out = [f'    <geom name="floor" type="plane" size="0 0 0.05" material="floor" {g}/>']
    for i, b in enumerate(t.boxes()):
        out.append(f'    <geom name="box{i}" type="box" pos="{_f((b.x, b.y, b.h / 2))}" '
                   f'size="{_f((b.sx / 2, b.sy / 2, b.h / 2))}" euler="0 0 {b.yaw_rad:.9g}" '
                   f'rgba="0.55 0.45 0.35 1" {g}/>')
    return out


def build_mjcf(cfg: SimConfig, visual: bool = True) -> str:
    """MJCF text of the quadruped on a floor (root body ``base_link`` = front coupler).

    ``visual=False`` leaves out the discs' visual cylinders (they neither collide nor carry mass:
    the same dynamics, bit for bit, about 5 % fewer computations a step; the engine steps that model
    and renders with the full one).
    """
    cfg.validate()
    n = cfg.discs_per_module
    L, r = cfg.module_length_m, cfg.module_radius_m
    seg = L / n
    md = cfg.module_mass_kg / n
    cx, cy, cz = M.coupler_size(cfg)
    mc = cfg.coupler_mass_kg
    s, cs = cfg.disc_inertia_scale, cfg.coupler_inertia_scale
    i_t = s * md * (3 * r * r + seg * seg) / 12.0
    i_a = s * md * r * r / 2.0
    coll = f'contype="{ROBOT_CONTYPE}" conaffinity="{ROBOT_CONAFFINITY}"'
    servo = ""
    # position mode: no joint damping and no actuators, so implicitfast would solve the same equations
    # as semi-implicit Euler with an extra factorisation; sparse constraint Jacobians (measured faster)
    integrator, jacobian = ("Euler", "sparse") if cfg.control_mode == "position" else ("implicitfast", "auto")
    if cfg.control_mode == "position":
        imp = cfg.mujoco_servo_impedance
        servo = (f' frictionloss="{cfg.motor_torque_limit_nm:.9g}" solreffriction="{2 * cfg.time_step_s:.9g} 1" '
                 f'solimpfriction="{imp:.9g} {imp:.9g} 0.001"')
    out = [
        '<mujoco model="soft_quad">',
        '  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>',
        f'  <option timestep="{cfg.time_step_s:.12g}" gravity="0 0 {-cfg.gravity_mps2:.9g}" '
        f'integrator="{integrator}" cone="elliptic" solver="Newton" jacobian="{jacobian}" '
        f'iterations="{SOLVER_ITERATIONS}" tolerance="{SOLVER_TOLERANCE:g}">',
        # the robot is one kinematic tree: one constraint island anyway, skip the search
        '    <flag island="disable"/>',
        '  </option>',
        '  <visual><global offwidth="1280" offheight="960"/><quality shadowsize="0"/>'
        '<headlight ambient="0.4 0.4 0.4" diffuse="0.6 0.6 0.6"/></visual>',
        '  <default><geom contype="0" conaffinity="0" condim="3" '
        f'solref="{cfg.mujoco_contact_timeconst_s:.9g} 1"/></default>',
        '  <asset>',
        '    <texture name="grid" type="2d" builtin="checker" rgb1="0.85 0.85 0.8" rgb2="0.5 0.58 0.75" '
        'width="256" height="256"/>',
        '    <material name="floor" texture="grid" texrepeat="1 1" texuniform="true"/>',
        '    <material name="coupler" rgba="0.3 0.3 0.35 1"/>',
        '    <material name="limb" rgba="0.9 0.5 0.2 1"/>',
        '    <material name="body" rgba="0.2 0.5 0.9 1"/>',
        '  </asset>',
        '  <worldbody>',
        '    <light pos="0 0 3" dir="0 0 -1" directional="true"/>',
    ]
    out[out.index('  </asset>'):out.index('  </asset>')] = terrain_assets(cfg)
    out += terrain_geoms(cfg)

    def coupler(name: str) -> str:
        ib = (cs * mc * (cy * cy + cz * cz) / 12, cs * mc * (cx * cx + cz * cz) / 12,
              cs * mc * (cx * cx + cy * cy) / 12)
        return (f'<inertial pos="0 0 0" mass="{mc:.9g}" diaginertia="{_f(ib)}"/>'
                f'<geom name="{name}_box" type="box" size="{_f((cx / 2, cy / 2, cz / 2))}" material="coupler" '
                f'{coll}/>')

    def chain(j: int, pos, R, indent: str) -> list[str]:
        """The module's 8 nested disc bodies, opened (the caller closes them with :func:`close`)."""
        name = M.MODULE_NAMES[j]
        colliding = set(M.colliding_discs(cfg, j))
        mat = "body" if j == M.B else "limb"
        inertial = f'<inertial pos="0 0 {seg / 2:.9g}" mass="{md:.9g}" diaginertia="{_f((i_t, i_t, i_a))}"/>'
        lines = []
        for k, a in enumerate(M.joint_axes(n)):
            ind = indent + "  " * k
            where = f'pos="{_f(pos)}" quat="{_quat(R)}"' if k == 0 else f'pos="0 0 {seg:.9g}"'
            lines.append(f'{ind}<body name="{name}_disc{k}" {where}>')
            axis = "1 0 0" if a == "x" else "0 1 0"
            lines.append(f'{ind}  <joint name="{name}_j{k}_{a}" type="hinge" axis="{axis}"{servo}/>')
            lines.append(f"{ind}  {inertial}")
            if visual:
                lines.append(f'{ind}  <geom type="cylinder" pos="0 0 {seg / 2:.9g}" '
                             f'size="{r:.9g} {seg * 0.95 / 2:.9g}" material="{mat}" group="1"/>')
            if k in colliding:
                zc = seg - r if (k == n - 1 and j != M.B) else seg / 2
                lines.append(f'{ind}  <geom name="{name}_disc{k}_col" type="sphere" pos="0 0 {zc:.9g}" '
                             f'size="{r:.9g}" {coll} group="3"/>')
            if k == n - 1 and j != M.B:
                lines.append(f'{ind}  <site name="{name}_heel" pos="0 0 {seg:.9g}" size="0.004"/>')
        return lines

    def close(lines: list[str], indent: str) -> None:
        for k in reversed(range(n)):
            lines.append(f'{indent}{"  " * k}</body>')

    frames = M.module_base_frames(cfg)
    ind0 = "      "
    out += ['    <body name="base_link" pos="0 0 0.3">', f'{ind0}<freejoint name="root"/>', ind0 + coupler("base_link")]
    for j in (M.FR, M.FL):
        lines = chain(j, frames[j, :3, 3], frames[j, :3, :3], ind0)
        close(lines, ind0)
        out += lines
    lines = chain(M.B, frames[M.B, :3, 3], frames[M.B, :3, :3], ind0)
    ind = ind0 + "  " * n
    lines.append(f'{ind}<body name="back_coupler" pos="0 0 {seg + cx / 2:.9g}" quat="{_quat(M.R_B.T)}">')
    lines.append(f"{ind}  " + coupler("back_coupler"))
    for j, R, y in ((M.BL, M.R_FL, cy / 2), (M.BR, M.R_FR, -cy / 2)):
        sub = chain(j, (0.0, y, 0.0), R, ind + "  ")
        close(sub, ind + "  ")
        lines += sub
    lines.append(f"{ind}</body>")
    close(lines, ind0)
    out += lines
    out.append("    </body>")

    names = M.joint_names(cfg)
    out.append("  </worldbody>")
    if cfg.control_mode == "spring":
        k, c = spring_gains(cfg)
        lag = cfg.actuator_lag_s
        dyn = f'dyntype="filterexact" dynprm="{lag:.9g}" actearly="true"' if lag > 0 else 'dyntype="none"'
        out.append("  <actuator>")
        for i, jn in enumerate(names):
            out.append(f'    <general name="{jn}" joint="{jn}" {dyn} gaintype="fixed" gainprm="{k[i]:.9g}" '
                       f'biastype="affine" biasprm="0 {-k[i]:.9g} {-c[i]:.9g}"/>')
        out.append("  </actuator>")
    out.append("</mujoco>")
    return "\n".join(out)
