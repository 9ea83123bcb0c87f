"""MuJoCo engine of the soft quadruped, ROS-free: the PyBullet model's robot in a second engine.

Implements :class:`soft_quad_sim.engine.SimEngine` on the MJCF of
:func:`soft_quad_sim.mjcf.build_mjcf` (same discs, masses, inertias, joint
frames and axes, collision shapes, friction and time step as the URDF; the
position motors rebuilt as bounded velocity-level constraint rows on the
joints; see there).
Selected by ``SimConfig.engine = "mujoco"``.

Where the two engines cannot mean the same thing, and the setting chosen:

* **Contacts.** Bullet: rigid contacts with position correction (ERP), solved
  with the motors by 10 projected Gauss-Seidel iterations (not converged).
  MuJoCo: soft constraints with time constant ``mujoco_contact_timeconst_s``
  (0.02 s, MuJoCo's default) and damping ratio 1, solved to tolerance by
  Newton's method; standing, the robot sinks about 1 mm into the floor. A
  limb is "in contact" in MuJoCo while one of its geoms touches the floor; Bullet also
  reports points of its contact manifold up to its contact threshold apart.
* **Motors.** The same velocity-level row with a force bounded by the eq. (9)
  cap, but Bullet solves it by Gauss-Seidel in joint order (FR before FL:
  at 10 iterations the left-right symmetry breaks slightly) and exactly
  (positionGain 1: the whole error in one step), MuJoCo to tolerance with a
  soft row that removes ``mujoco_servo_impedance`` = 99 % of the velocity
  error per step.
* **Damping (spring mode).** MuJoCo integrates the joint damping implicitly,
  PyBullet explicitly.
* ``solver_iterations`` is a Bullet setting and not used here; the
  ``mujoco_*`` settings are not used by PyBullet. ``restitution`` must be 0.

* **Joint speed.** PyBullet clamps every joint velocity at 100 rad/s (its
  default maxJointVelocity); the MuJoCo engine clips the joint velocities
  after every step the same way (:data:`MAX_JOINT_VELOCITY_RADPS`). In
  normal gaits no joint comes near it; it bounds a limb that a load above the
  cap keeps spinning.

Speed: per physics step, in position mode, ``mj_step1``, the servo rows'
reference shifted in place (:meth:`MuJoCoSim._advance_servo`), ``mj_step2``;
in spring mode one ``mj_step`` with ``data.ctrl`` written. The drive
velocities and the joint speed clip work on views of MjData, with no
allocation per step. The drive velocities depend on the joint angles of the
step, so even held targets cannot use ``mj_step(model, data, nstep)``. MuJoCo
resets the state silently when its accelerations blow up; the engine checks
MuJoCo's warning counters after every block and raises SimError instead.
MuJoCo's warnings are kept by the engine (in that SimError) rather than
written to ``MUJOCO_LOG.TXT`` in the working directory.

Rendering: MuJoCo's offscreen renderer (``mujoco.Renderer``) needs an OpenGL
context. Without a display the engine asks for EGL (``MUJOCO_GL=egl``, set
only if MUJOCO_GL is unset; ``osmesa`` also works where Mesa's OSMesa is
installed). Where no context can be made, frames come from PyBullet's CPU
TinyRenderer with the MuJoCo state copied into the same URDF
(:attr:`MuJoCoSim.render_backend` says which), so GIFs work on any machine.
The engine steps its model without the discs' visual cylinders (the same
dynamics, fewer computations; ``build_mjcf(visual=False)``) and renders a copy
of the full model posed from its state; with the viewer (``gui``) it steps the
full model.
"""
from __future__ import annotations

import copy
import ctypes
import math
import os

import numpy as np

from . import model as M
from .config import SimConfig
from .engine import SimEngine, SimError, SimSample, check_render_size
from .mjcf import build_mjcf

if "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
    os.environ["MUJOCO_GL"] = "egl"

import mujoco  # noqa: E402  (after MUJOCO_GL: the OpenGL backend is chosen at import)

#: the last MuJoCo warning text (MuJoCo calls the handler; the engine reports it in SimError)
_LAST_WARNING = [""]


def _keep_warning(text: str) -> None:
    _LAST_WARNING[0] = str(text).strip()


if mujoco.get_mju_user_warning() is None:
    mujoco.set_mju_user_warning(_keep_warning)

#: qpos indices of the free joint's quaternion in (x, y, z, w) order (MuJoCo stores w, x, y, z)
_XYZW = np.array([4, 5, 6, 3])

_MODEL_CACHE: dict[str, mujoco.MjModel] = {}
#: numpy's clip ufunc (np.clip adds a Python wrapper per call; the same operation)
_clip = np._core.umath.clip if hasattr(np, "_core") else np.core.umath.clip

#: joint speed limit [rad/s]: PyBullet clamps every joint velocity of a multibody at 100 rad/s
#: (its default maxJointVelocity; measured: an over-cap tip moment spins a limb up to exactly 100),
#: so the MuJoCo engine clips the 40 joint velocities after every step the same way
MAX_JOINT_VELOCITY_RADPS = 100.0

#: MuJoCo warnings that mean the state is invalid (MuJoCo resets the data on them)
_BAD_WARNINGS = (int(mujoco.mjtWarning.mjWARN_BADQACC), int(mujoco.mjtWarning.mjWARN_BADQPOS),
                 int(mujoco.mjtWarning.mjWARN_BADQVEL))


def compiled_model(cfg: SimConfig, visual: bool = True) -> mujoco.MjModel:
    """The compiled MjModel of ``cfg`` (``visual``: with the discs' visual cylinders, see
    :func:`soft_quad_sim.mjcf.build_mjcf`), cached per MJCF text (stepping does not modify an MjModel)."""
    xml = build_mjcf(cfg, visual=visual)
    m = _MODEL_CACHE.get(xml)
    if m is None:
        if len(_MODEL_CACHE) >= 16:
            _MODEL_CACHE.clear()
        m = mujoco.MjModel.from_xml_string(xml)
        _MODEL_CACHE[xml] = m
    return m


class MuJoCoSim(SimEngine):
    """The soft quadruped in MuJoCo (``SimConfig.engine = "mujoco"``)."""

    name = "mujoco"

    def __init__(self, config: SimConfig | None = None, gui: bool = False):
        super().__init__(config, gui)
        self._viewer = self._renderer = self._fallback = None
        cfg = self.config
        # stepped without the visual cylinders (the same dynamics), except under the viewer, which shows it
        self._m = m = compiled_model(cfg, visual=self.gui)
        self._d = d = mujoco.MjData(m)
        self._render_model = self._render_data = None
        names = self._joint_names
        nj = len(names)
        jid = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, nm) for nm in names]
        self._qadr = np.array([m.jnt_qposadr[j] for j in jid])
        self._dadr = np.array([m.jnt_dofadr[j] for j in jid])
        self._back = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "back_coupler")
        self._base = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "base_link")
        self._heel_sites = np.array([mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, f"{M.MODULE_NAMES[j]}_heel")
                                     for j in M.LIMBS])
        self._tip_bodies = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"{M.MODULE_NAMES[j]}_disc{self._n - 1}")
                            for j in range(5)]
        self._link_bodies = np.array([mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, nm) for nm in self.link_names])
        if (self._link_bodies < 0).any():
            raise RuntimeError("a URDF link has no MJCF body of the same name")
        # module of every geom: 0..4 = FR, FL, BL, BR, B; -1 = a coupler; -2 = the floor
        self._geom_module = np.full(m.ngeom, -2, dtype=int)
        for g in range(m.ngeom):
            b = int(m.geom_bodyid[g])
            if b == 0:
                continue
            mod = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b).split("_")[0]
            self._geom_module[g] = M.MODULE_NAMES.index(mod) if mod in M.MODULE_NAMES else -1
        self._geom_module_list = self._geom_module.tolist()
        self._collision_geoms = np.flatnonzero((m.geom_contype != 0) & (self._geom_module != -2))
        self._force6 = np.zeros(6)
        self._xfrc_set = False
        if sorted(int(m.jnt_dofadr[j]) for j in jid) != list(range(6, 6 + nj)):
            raise RuntimeError("unexpected dof layout of the MJCF joints")
        self._v_tree = d.qvel[6:6 + nj]           # the 40 joints' velocities (tree order)
        self._qpos, self._qvel = d.qpos, d.qvel   # views of MjData (fixed size: they stay valid)
        self._warning_number = d.warning.number
        self._position_mode = cfg.control_mode == "position"
        if self._position_mode:
            # the joints are dofs 6..45 in tree order (FR, FL, B, BL, BR); each has a friction-loss row
            # (the servo), and MuJoCo puts those rows first, in dof order: rows 0..39 (checked below)
            tree = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(1, nj + 1)]
            if [int(m.jnt_dofadr[j]) for j in range(1, nj + 1)] != list(range(6, 6 + nj)):
                raise RuntimeError("unexpected dof layout of the MJCF joints")
            self._to_tree = np.array([names.index(t) for t in tree])
            self._q_tree = d.qpos[7:7 + nj]
            self._drive = np.zeros(nj)         # v* of the step, tree order
            self._tmp = np.zeros(nj)
            self._pgain = float(cfg.position_gain) / self.time_step_s
            self._vgain = 1.0 - float(cfg.velocity_gain)
            # the loop's constant operands as arrays (the same values: the same products and clips)
            self._pg_arr = np.full(nj, self._pgain)
            self._vlo = np.full(nj, -MAX_JOINT_VELOCITY_RADPS)
            self._vhi = np.full(nj, MAX_JOINT_VELOCITY_RADPS)
            self._applied = np.zeros(nj)       # lagged targets, tree order
        elif [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, nm) for nm in names] != list(range(nj)):
            raise RuntimeError("MJCF actuators are not in joint-name order")
        if self.gui:
            self._open_viewer()
        self.reset()
        mujoco.mj_kinematics(m, d)
        self._sample_src, self._sample_idx = _sample_gather(d, self._back, self._heel_sites)
        self._sample_row = np.empty(len(self._sample_idx))
        if self._position_mode:
            # damping B of the servo rows' reference acceleration aref = -B (qdot - v*): MuJoCo's
            # aref = -B qdot of a friction-loss row (B from its solref / solimp, the same every step)
            if not ((d.efc_type[:nj] == int(mujoco.mjtConstraint.mjCNSTR_FRICTION_DOF)).all()
                    and (d.efc_id[:nj] == np.arange(6, 6 + nj)).all()):
                raise RuntimeError("the servo rows are not the first constraint rows in dof order")
            self._servo_b = d.efc_KBIP[:nj, 1].copy()
        elif [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, nm) for nm in names] != list(range(nj)):
            raise RuntimeError("MJCF actuators are not in joint-name order")

    # -- SimEngine: commands and stepping -------------------------------------------
    def _reset_pose(self, q, clearance_m) -> None:
        m, d = self._m, self._d
        mujoco.mj_resetData(m, d)
        x, y, z, w = self.config.terrain.tilt_quaternion()
        d.qpos[0:7] = (0.0, 0.0, 1.0, w, x, y, z)
        d.qpos[self._qadr] = q
        mujoco.mj_kinematics(m, d)
        d.qpos[2] = self._start_height(self._geom_aabbs(), 1.0, clearance_m)
        if self._position_mode:
            self._applied[:] = q[self._to_tree]
        else:
            d.ctrl[:] = q
            if m.na:
                d.act[:] = q
        d.xfrc_applied[:] = 0.0
        self._xfrc_set = False
        mujoco.mj_forward(m, d)
        d.warning.number[:] = 0

    def _geom_aabbs(self) -> list:
        """World bounding boxes (lo, hi) of the robot's colliding geoms (spheres and boxes)."""
        m, d = self._m, self._d
        out = []
        for g in self._collision_geoms:
            size = m.geom_size[g]
            c = d.geom_xpos[g]
            if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE:
                half = np.full(3, size[0])
            else:   # box: half sizes along the geom axes
                half = np.abs(d.geom_xmat[g].reshape(3, 3)) @ size
            out.append((c - half, c + half))
        return out

    def _advance(self, n: int, q_block) -> None:
        if self._position_mode:
            self._advance_servo(n, q_block)
        else:
            self._advance_actuators(n, q_block)
        w, qp, qv = self._warning_number, self._qpos, self._qvel
        i, j, k = _BAD_WARNINGS
        if w[i] or w[j] or w[k] or not math.isfinite(qv[0] + qv[3] + qp[2]):
            w[:] = 0
            raise SimError(f"MuJoCo state became invalid ({_LAST_WARNING[0] or 'NaN'})")
        if self._viewer is not None:
            self._sync_viewer()

    def _advance_servo(self, n: int, q_block) -> None:
        """Position mode, per step: the drive velocity v* = pg (u - q) + (1 - velocity_gain) qdot,
        clipped at the joint speed limit; mj_step1 (positions, velocities, constraint rows); the servo
        rows' reference acceleration aref = -B qdot shifted by B v*, so that each row asks for
        qdot = v*; mj_step2 (the solve with the contacts, integration); the joint speed clip.

        The common case (no lag, velocity_gain 1, no external moment) is the first loop: five
        ufunc calls a step on preallocated arrays, operands as arrays (a Python float operand costs a
        conversion per call); the same operations in the same order as the general loop."""
        m, d = self._m, self._d
        step1, step2 = mujoco.mj_step1, mujoco.mj_step2
        drive, q, v, b = self._drive, self._q_tree, self._v_tree, self._servo_b
        pg, lo, hi = self._pg_arr, self._vlo, self._vhi
        nj = drive.shape[0]
        subtract, multiply, add, clip = np.subtract, np.multiply, np.add, _clip
        if q_block is None:
            rows = (self._cmd[self._to_tree],) * n
        else:
            rows = q_block[:, self._to_tree]
        a = self._lag_alpha
        if a >= 1.0 and self._vgain == 0.0 and not self._xfrc_set:
            for u in rows:
                subtract(u, q, drive)
                multiply(drive, pg, drive)
                clip(drive, lo, hi, drive)
                step1(m, d)
                aref = d.efc_aref[:nj]
                multiply(drive, b, drive)
                add(aref, drive, aref)
                step2(m, d)
                clip(v, lo, hi, v)
            if n > 0:
                self._applied[:] = rows[-1]     # the targets in force (a lag would start from them)
            return
        tmp, applied, vg = self._tmp, self._applied, self._vgain
        lag = a < 1.0
        xfrc = self._xfrc_set
        u = None
        for u in rows:
            if lag:
                subtract(u, applied, tmp)
                multiply(tmp, a, tmp)
                add(applied, tmp, applied)
                subtract(applied, q, drive)
            else:
                subtract(u, q, drive)
            multiply(drive, pg, drive)
            if vg != 0.0:
                multiply(v, vg, tmp)
                add(drive, tmp, drive)
            clip(drive, lo, hi, drive)
            step1(m, d)
            aref = d.efc_aref[:nj]
            multiply(drive, b, tmp)
            add(aref, tmp, aref)
            step2(m, d)
            clip(v, lo, hi, v)
            if xfrc:
                self._clear_xfrc()
                xfrc = False
        if not lag and u is not None:
            applied[:] = u          # the targets in force (a lag would start from them)

    def _advance_actuators(self, n: int, q_block) -> None:
        """Spring mode: the targets into ``data.ctrl`` (the lag is the actuators' filter), one mj_step each."""
        m, d = self._m, self._d
        step = mujoco.mj_step
        ctrl, v, vmax = d.ctrl, self._v_tree, MAX_JOINT_VELOCITY_RADPS
        if q_block is None:
            ctrl[:] = self._cmd
        for i in range(n):
            if q_block is not None:
                ctrl[:] = q_block[i]
            step(m, d)
            _clip(v, -vmax, vmax, out=v)
            if self._xfrc_set:
                self._clear_xfrc()

    def _clear_xfrc(self) -> None:
        self._d.xfrc_applied[:] = 0.0
        self._xfrc_set = False

    def apply_tip_moment(self, module: int, moment_local, react_on_base: bool = False) -> None:
        m_world = self._module_to_world(module) @ np.asarray(moment_local, dtype=float)
        self._d.xfrc_applied[self._tip_bodies[module], 3:6] += m_world
        if react_on_base:
            self._d.xfrc_applied[self._base, 3:6] -= m_world
        self._xfrc_set = True

    # -- SimEngine: snapshots ---------------------------------------------------------
    def snapshot(self) -> _Snapshot:
        """The whole MjData (a copy: state, warm start, contacts and constraint forces of the last
        step, warnings) and the engine's own state."""
        return _Snapshot(self._m, copy.copy(self._d), self._py_state())

    def restore(self, snap: _Snapshot) -> None:
        """``mj_copyData`` of the snapshot into this engine's MjData (the views on it stay valid) and
        the engine's own state: the same bytes as when the snapshot was taken."""
        if not isinstance(snap, _Snapshot) or snap.model is not self._m:
            raise ValueError("not a snapshot of this engine's model")
        mujoco.mj_copyData(self._d, self._m, snap.data)
        (self.time_s, self._steps, theta, phi, cmd, self._cmd_changed, applied, self._xfrc_set) = snap.state
        self._theta, self._phi, self._cmd = theta.copy(), phi.copy(), cmd.copy()
        if applied is not None:
            self._applied[:] = applied

    def _py_state(self) -> tuple:
        applied = self._applied.copy() if self._position_mode else None
        return (self.time_s, self._steps, self._theta.copy(), self._phi.copy(), self._cmd.copy(), self._cmd_changed,
                applied, self._xfrc_set)

    # -- SimEngine: state ---------------------------------------------------------
    def _kinematics(self) -> None:
        """Body and site poses of the current qpos (mj_step leaves those of the step's start)."""
        mujoco.mj_kinematics(self._m, self._d)

    def base_pose(self) -> tuple[np.ndarray, np.ndarray]:
        q = self._d.qpos
        return q[0:3].copy(), np.array([q[4], q[5], q[6], q[3]])

    def base_velocity(self) -> tuple[np.ndarray, np.ndarray]:
        d = self._d
        # free joint: linear velocity in the world frame, angular velocity in the body frame
        return d.qvel[0:3].copy(), _quat_wxyz_to_matrix(d.qpos[3:7]) @ d.qvel[3:6]

    def coupler_positions(self) -> np.ndarray:
        self._kinematics()
        return np.array([self._d.qpos[0:3], self._d.xpos[self._back]])

    def heel_positions(self) -> np.ndarray:
        self._kinematics()
        return self._d.site_xpos[self._heel_sites].copy()

    def joint_states(self) -> tuple[list[str], np.ndarray, np.ndarray]:
        d = self._d
        return list(self._joint_names), d.qpos[self._qadr].copy(), d.qvel[self._dadr].copy()

    def link_poses(self) -> tuple[np.ndarray, np.ndarray]:
        d = self._d
        self._kinematics()
        b = self._link_bodies
        return d.xpos[b].copy(), d.xquat[b][:, [1, 2, 3, 0]]

    def _contacts(self) -> list[tuple[int, int]]:
        """(contact index, module) of every current contact of a robot geom with the floor (module: see __init__)."""
        ncon = self._d.ncon
        if ncon == 0:
            return []
        gm = self._geom_module_list
        return [(i, max(gm[a], gm[b])) for i, (a, b) in enumerate(self._d.contact.geom[:ncon].tolist())]

    def foot_contacts(self, contacts=None) -> tuple[np.ndarray, np.ndarray]:
        m, d = self._m, self._d
        contact = np.zeros(4, dtype=bool)
        force = np.zeros(4)
        f6 = self._force6
        for i, j in self._contacts() if contacts is None else contacts:
            if 0 <= j < 4:
                mujoco.mj_contactForce(m, d, i, f6)
                contact[j] = True
                force[j] += f6[0]
        return contact, force

    def body_contact(self, contacts=None) -> bool:
        return any(j == -1 or j == M.B for _, j in (self._contacts() if contacts is None else contacts))

    def sample(self) -> SimSample:
        d = self._d
        mujoco.mj_kinematics(self._m, d)
        q = self._qpos
        contacts = self._contacts()
        contact, force = self.foot_contacts(contacts)
        return SimSample(self.time_s, q[0:3].copy(), q[_XYZW], self._qvel[0:3].copy(), d.xpos[self._back].copy(),
                         contact, force, d.site_xpos[self._heel_sites], self.body_contact(contacts))

    def sample_values(self) -> tuple[list, list, list, bool]:
        """:meth:`sample` as plain values: the 25 floats gathered from MjData by one ``take``
        (:func:`_sample_gather`), the limbs' contacts with :func:`mujoco.mj_contactForce`."""
        m, d = self._m, self._d
        mujoco.mj_kinematics(m, d)
        row = self._sample_row
        self._sample_src.take(self._sample_idx, None, row)
        vals = row.tolist()
        ncon = d.ncon
        if ncon == 0:
            return vals, [False, False, False, False], [0.0, 0.0, 0.0, 0.0], False
        contact = [False, False, False, False]
        force = [0.0, 0.0, 0.0, 0.0]
        body = False
        gm, f6, contact_force = self._geom_module_list, self._force6, mujoco.mj_contactForce
        for i, (a, b) in enumerate(d.contact.geom[:ncon].tolist()):
            j = gm[a] if gm[a] > gm[b] else gm[b]
            if 0 <= j < 4:
                contact_force(m, d, i, f6)
                contact[j] = True
                force[j] += float(f6[0])
            elif j == -1 or j == M.B:
                body = True
        return vals, contact, force, body

    # -- rendering -------------------------------------------------------------------
    def render_rgb(self, width: int = 320, height: int = 240) -> np.ndarray:
        """(H, W, 3) uint8 frame from a camera following the robot (MuJoCo offscreen, else TinyRenderer).

        The camera of the PyBullet engine: 1 m from the body centre, yaw 30 deg, pitch -30 deg.
        """
        width, height = check_render_size(width, height)
        if self._fallback is None:
            try:
                return self._render_mujoco(width, height)
            except Exception as e:      # no OpenGL context here
                self.render_backend_error = f"{type(e).__name__}: {e}"
                self._fallback = _TinyRendererMirror(self.config)
        _, q, _ = self.joint_states()
        pos, orn = self.base_pose()
        return self._fallback.render(pos, orn, q, self.centre_position(), width, height)

    @property
    def render_backend(self) -> str:
        """"mujoco" (OpenGL offscreen) or "tinyrenderer" (the PyBullet CPU fallback)."""
        return "tinyrenderer" if self._fallback is not None else "mujoco"

    def _render_mujoco(self, width: int, height: int) -> np.ndarray:
        if self._render_model is None:
            # the full model (visual cylinders), posed from the stepped model's state
            self._render_model = compiled_model(self.config, visual=True)
            self._render_data = mujoco.MjData(self._render_model)
        rm, rd = self._render_model, self._render_data
        rd.qpos[:] = self._d.qpos
        mujoco.mj_forward(rm, rd)       # poses, lights and cameras of the state
        r = self._renderer
        if r is None or r.width != width or r.height != height:
            if r is not None:
                r.close()
            self._renderer = r = mujoco.Renderer(rm, height=height, width=width)
            self._camera = cam = mujoco.MjvCamera()
            # PyBullet: yaw 30 deg puts the eye at +30 deg from -y; MuJoCo: azimuth of the view direction
            cam.distance, cam.azimuth, cam.elevation = 1.0, 30.0 + 90.0, -30.0
        self._camera.lookat[:] = self.centre_position()
        r.update_scene(rd, camera=self._camera)
        return r.render().copy()

    # -- GUI ---------------------------------------------------------------------------
    def _open_viewer(self) -> None:
        try:
            import mujoco.viewer
            self._viewer = mujoco.viewer.launch_passive(self._m, self._d)
        except Exception as e:
            raise RuntimeError(f"could not open the MuJoCo viewer (the GUI needs a display): {e}") from None
        self._last_sync = 0

    def _sync_viewer(self) -> None:
        if self._steps - self._last_sync >= max(1, int(round(1 / 60 / self.time_step_s))):
            self._viewer.sync()
            self._last_sync = self._steps

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        for obj in (self._renderer, self._viewer, self._fallback):
            if obj is not None:
                try:
                    obj.close()
                except Exception:
                    pass
        self._renderer = self._viewer = self._fallback = None


class _Snapshot:
    """A :meth:`MuJoCoSim.snapshot`: the model it belongs to, a copy of its MjData, the engine's state."""
    __slots__ = ("model", "data", "state")

    def __init__(self, model, data, state):
        self.model, self.data, self.state = model, data, state


def _sample_gather(d: mujoco.MjData, back: int, heel_sites) -> tuple[np.ndarray, np.ndarray]:
    """(source, index) such that ``source.take(index)`` is the 25 values of :data:`SAMPLE_VALUES`
    (base position, quaternion x, y, z, w, linear velocity, back coupler, heels) of ``d``'s state.

    MjData keeps qpos, qvel, xpos and site_xpos in one buffer that lives as long as ``d`` (and stays
    in place under mj_copyData), so ``source`` is one float64 view spanning the four arrays and
    ``index`` the values' element offsets in it: one gather instead of five slices and copies.
    Checked against the arrays themselves here.
    """
    arrays = (d.qpos, d.qvel, d.xpos, d.site_xpos)
    addr = [a.__array_interface__["data"][0] for a in arrays]
    lo = min(addr)
    hi = max(p + a.nbytes for p, a in zip(addr, arrays))
    if any((p - lo) % 8 for p in addr):
        raise RuntimeError("MjData arrays are not float64-aligned to each other")
    src = np.ctypeslib.as_array((ctypes.c_double * ((hi - lo) // 8)).from_address(lo))
    q, v, x, s = ((p - lo) // 8 for p in addr)
    idx = ([q + k for k in (0, 1, 2)] + [q + k for k in (4, 5, 6, 3)] + [v + k for k in (0, 1, 2)]
           + [x + 3 * back + k for k in (0, 1, 2)] + [s + 3 * int(h) + k for h in heel_sites for k in (0, 1, 2)])
    idx = np.array(idx, dtype=np.intp)
    want = np.concatenate([d.qpos[0:3], d.qpos[_XYZW], d.qvel[0:3], d.xpos[back], d.site_xpos[heel_sites].ravel()])
    if not np.array_equal(src.take(idx), want, equal_nan=True):
        raise RuntimeError("MjData buffer layout not as expected")
    return src, idx


def _quat_wxyz_to_matrix(q) -> np.ndarray:
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


class _TinyRendererMirror:
    """PyBullet copy of the robot (DIRECT, never stepped), posed from another engine's state, for CPU frames."""

    def __init__(self, cfg: SimConfig):
        from .pybullet_engine import PyBulletSim
        self._sim = PyBulletSim(cfg)

    def render(self, pos, orn, q, centre, width, height) -> np.ndarray:
        self._sim.set_state(pos, orn, q)
        return self._sim.render_rgb(width, height, target=centre)

    def close(self) -> None:
        self._sim.close()
