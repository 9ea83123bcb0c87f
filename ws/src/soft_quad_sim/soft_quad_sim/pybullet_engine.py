"""PyBullet engine of the soft quadruped (Sec. IV-B), ROS-free.

Implements :class:`soft_quad_sim.engine.SimEngine` on the URDF of
:func:`soft_quad_sim.model.build_urdf`, in its own PyBullet client (DIRECT
unless ``gui``).

Two actuation modes (``SimConfig.control_mode``; joint layout in
:mod:`soft_quad_sim.model`):

* ``"position"`` (default, the paper's actuation, Sec. IV-B: "the two
  revolute joints are actuated via the position control mode ... the bending
  torque defined in (9) is uniformly distributed across all revolute
  joints"): every joint has a PyBullet POSITION_CONTROL motor driving it to
  the commanded joint angle q_cmd,k (eq. 4 spread over the joints), with
  ``positionGain`` = ``SimConfig.position_gain`` (1.0: the motor constraint
  asks for the whole position error each step), ``velocityGain`` 1.0 and a
  per-joint torque cap tau_max = K_b * phi_max (eq. 9 at the bending
  ceiling, 3.71 N*m; the same for every joint because in a serial chain
  every joint carries the same internal bending moment). Choice: eq. (9)
  with the *commanded* phi would make a straight module (the body during
  straight trotting, phi_B = 0) limp, so the cap uses the ceiling. The motors
  are constraint rows solved by Bullet together with the contacts (stable at
  any stiffness) and keep the limbs in their commanded shape under the
  robot's weight up to the cap.
* ``"spring"``: every joint is an explicit torsion spring-damper around the
  commanded angle,

      tau_k = k_k (q_cmd,k - q_k) - c_k qdot_k,   k_k = K_b / w_k,  c_k = C_b / w_k,

  i.e. eq. (9), M = K_b phi, distributed over the joints: a pure moment M
  bends the module by phi = M / K_b. Torques are applied with one batched
  ``setJointMotorControlArray`` call per step, read back with one
  ``getJointStates`` call (velocity motors off). With the paper's K_b the
  limbs sag by ~0.6 rad when two of them carry the robot (diagonal trot
  stance): 0.85 kg * g / 2 at a ~0.18 m lever is 0.75 N*m, 0.64 K_b.

Why "position" is the default (measured, see the package README): with
"spring" the best trot's body bounces ~9 cm per step and the straight trot
falls into one of two mirror-image circling motions (yaw rate +-0.22 rad/s;
which one depends only on the start, the model itself is mirror-symmetric,
tests/sim/test_sim_symmetry.py); with the position motors the same gait goes
straight (|yaw rate| < 0.02 rad/s) as in the paper.

``stable_pd`` (constructor argument, for studies such as
benchmarks/sim_actuation_alternatives.py): drive the joints with PyBullet's
STABLE_PD_CONTROL (an implicit PD computed when the command is sent) with the
given per-joint gains and force caps instead of ``control_mode``.

Optional actuator lag (both modes): with ``actuator_lag_s`` = T > 0 the
applied joint targets follow the commanded ones through a first-order lag
(exact discretisation, alpha = 1 - exp(-dt/T)), i.e. the lag acts on the
Cartesian bend vector phi*(cos theta, sin theta), not on theta itself.
"""
from __future__ import annotations

import contextlib
import ctypes
import math
import os
import sys
import tempfile
from dataclasses import dataclass

import numpy as np

from . import model as M
from .config import SimConfig
from .engine import SimEngine, SimError, SimSample, check_render_size, quat_to_matrix

_N_SIM = 0


@contextlib.contextmanager
def _bullet_stdout_silenced():
    """Send fd 1 to /dev/null for one Bullet call (Bullet's C++ layer writes to fd 1, not sys.stdout).

    Process-wide for the call's duration (microseconds): Python's own stdout
    is flushed first, so nothing already printed is lost.
    """
    try:
        sys.stdout.flush()
        saved = os.dup(1)
    except (OSError, ValueError, AttributeError):  # no usable stdout: nothing to protect
        yield
        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        yield
    finally:
        try:  # what C stdio still buffers of the call goes to /dev/null too
            ctypes.CDLL(None).fflush(None)
        except (OSError, AttributeError):
            pass
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)


@dataclass(frozen=True)
class StablePD:
    """Per-joint gains of PyBullet's STABLE_PD_CONTROL (scalars or 40 values each).

    kp [N*m/rad], kd [N*m*s/rad], max_force_nm: the force cap per joint.
    """
    kp: object
    kd: object
    max_force_nm: object


class PyBulletSim(SimEngine):
    """The soft quadruped in its own PyBullet client (DIRECT unless ``gui``)."""

    name = "pybullet"

    def __init__(self, config: SimConfig | None = None, gui: bool = False, stable_pd: StablePD | None = None):
        import pybullet as p
        super().__init__(config, gui)
        global _N_SIM
        self._p = p
        cfg = self.config
        self._cid = p.connect(p.GUI if self.gui else p.DIRECT)
        if self._cid < 0:
            raise RuntimeError("could not connect to PyBullet" + (" (GUI needs a display)" if self.gui else ""))
        c = self._cid
        p.resetSimulation(physicsClientId=c)
        p.setGravity(0, 0, -cfg.gravity_mps2, physicsClientId=c)
        p.setPhysicsEngineParameter(fixedTimeStep=cfg.time_step_s, numSubSteps=1,
                                    numSolverIterations=cfg.solver_iterations,
                                    deterministicOverlappingPairs=1, physicsClientId=c)
        if self.gui:
            p.configureDebugVisualizer(p.COV_ENABLE_RENDERING, 0, physicsClientId=c)
        self._ground = self._build_ground()
        self._plane = self._ground[0]
        # unique file name: loadURDF caches by file name
        _N_SIM += 1
        fd, path = tempfile.mkstemp(prefix=f"soft_quad_{os.getpid()}_{_N_SIM}_", suffix=".urdf")
        with os.fdopen(fd, "w") as fh:
            fh.write(M.build_urdf(cfg))
        try:
            self._robot = p.loadURDF(path, [0, 0, 0.3], useFixedBase=False,
                                     flags=p.URDF_USE_INERTIA_FROM_FILE, physicsClientId=c)
        finally:
            os.unlink(path)
        if self.gui:
            p.configureDebugVisualizer(p.COV_ENABLE_RENDERING, 1, physicsClientId=c)
        by_name = {}
        self._link_module = {}
        self._back_coupler = -1
        for i in range(p.getNumJoints(self._robot, physicsClientId=c)):
            info = p.getJointInfo(self._robot, i, physicsClientId=c)
            by_name[info[1].decode()] = i
            link = info[12].decode()
            mod = link.split("_")[0]
            self._link_module[i] = M.MODULE_NAMES.index(mod) if mod in M.MODULE_NAMES else -1
            if link == "back_coupler":
                self._back_coupler = i
        self._idx = [by_name[nm] for nm in self._joint_names]
        link_index = {p.getJointInfo(self._robot, i, physicsClientId=c)[12].decode(): i
                      for i in range(p.getNumJoints(self._robot, physicsClientId=c))}
        #: PyBullet link index of every link but the base (link_names[1:])
        self._link_idx = [link_index[nm] for nm in self.link_names[1:]]
        n = self._n
        self._tips = [self._idx[j * n + n - 1] for j in M.LIMBS]
        self._seg = cfg.module_length_m / n
        for i in range(-1, p.getNumJoints(self._robot, physicsClientId=c)):
            p.changeDynamics(self._robot, i, lateralFriction=1.0, restitution=cfg.restitution,
                             linearDamping=0.0, angularDamping=0.0, jointDamping=0.0, physicsClientId=c)
        # velocity motors off (torque control); position mode sets them in _advance
        p.setJointMotorControlArray(self._robot, self._idx, p.VELOCITY_CONTROL,
                                    forces=[0.0] * len(self._idx), physicsClientId=c)
        self._position_mode = cfg.control_mode == "position"
        nj = len(self._idx)
        self._fmax = [float(cfg.motor_torque_limit_nm)] * nj
        self._kp = [float(cfg.position_gain)] * nj
        self._kd = [float(cfg.velocity_gain)] * nj
        self._stable_pd = None
        if stable_pd is not None:
            def per_joint(v):
                a = np.broadcast_to(np.asarray(v, dtype=float), (nj,))
                if not np.all(np.isfinite(a)) or np.any(a < 0):
                    raise ValueError("stable_pd gains and force caps must be finite and >= 0")
                return a.tolist()
            self._stable_pd = (per_joint(stable_pd.kp), per_joint(stable_pd.kd),
                               [[x] for x in per_joint(stable_pd.max_force_nm)])
        self._cmd_changed = True
        w = np.tile(M.joint_weights(n), 5)
        self._k = cfg.bending_stiffness_nm_per_rad / w
        self._c = cfg.module_damping_nms_per_rad / w
        self._pending_torques = []
        self._plane_colours = None      # sampled at the first headless frame (render_rgb)
        self.reset()

    def _build_ground(self) -> list[int]:
        """The terrain's bodies (``SimConfig.terrain``; the first is the plane), with the ground's friction.

        flat: the plane z = 0; slope: that plane rotated by the terrain's tilt about the origin;
        clutter: the plane and one static box body per box; rough: a heightfield collision shape on the
        plane z = min(height). Bullet multiplies the two bodies' friction coefficients: ground mu_eff x
        links 1.0.
        """
        p, c, cfg = self._p, self._cid, self.config
        t = cfg.terrain
        plane_shape = p.createCollisionShape(p.GEOM_PLANE, physicsClientId=c)
        plane_vis = p.createVisualShape(p.GEOM_PLANE, rgbaColor=[0.85, 0.85, 0.8, 1], physicsClientId=c)
        with _bullet_stdout_silenced():
            # Bullet prints "No default visual for URDF_GEOM_PLANE" here, without a newline, straight
            # to fd 1 (it then draws its checkered floor all the same); the text glued itself to the
            # next log line and garbled progress bars
            plane = p.createMultiBody(0, plane_shape, plane_vis, basePosition=[0, 0, t.base_plane_z],
                                      baseOrientation=t.tilt_quaternion().tolist(), physicsClientId=c)
        bodies = [plane]
        for b in t.boxes():
            half = [b.sx / 2, b.sy / 2, b.h / 2]
            col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=c)
            vis = p.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=[0.55, 0.45, 0.35, 1],
                                      physicsClientId=c)
            orn = [0.0, 0.0, math.sin(b.yaw_rad / 2), math.cos(b.yaw_rad / 2)]
            bodies.append(p.createMultiBody(0, col, vis, basePosition=[b.x, b.y, b.h / 2], baseOrientation=orn,
                                            physicsClientId=c))
        if t.kind == "rough":
            hf = t.heightfield()
            n = hf.shape[0]
            # Bullet's index is x + y * rows (rows along x): the (y, x) grid flattened row-major
            col = p.createCollisionShape(p.GEOM_HEIGHTFIELD, meshScale=[t.resolution_m, t.resolution_m, 1.0],
                                         heightfieldData=hf.ravel().tolist(), numHeightfieldRows=n,
                                         numHeightfieldColumns=n, physicsClientId=c)
            # Bullet centres the heightfield's height range on the body origin
            body = p.createMultiBody(0, col, basePosition=[0, 0, 0.5 * (float(hf.min()) + float(hf.max()))],
                                     physicsClientId=c)
            p.changeVisualShape(body, -1, rgbaColor=[0.6, 0.55, 0.45, 1], physicsClientId=c)
            bodies.append(body)
        for body in bodies:
            p.changeDynamics(body, -1, lateralFriction=cfg.mu_effective, restitution=cfg.restitution,
                             physicsClientId=c)
        return bodies

    # -- SimEngine: commands and stepping -------------------------------------------
    def _reset_pose(self, q, clearance_m) -> None:
        p, c = self._p, self._cid
        orn = self.config.terrain.tilt_quaternion().tolist()
        p.resetBasePositionAndOrientation(self._robot, [0, 0, 1.0], orn, physicsClientId=c)
        p.resetBaseVelocity(self._robot, [0, 0, 0], [0, 0, 0], physicsClientId=c)
        for i, qi in zip(self._idx, q):
            p.resetJointState(self._robot, i, float(qi), 0.0, physicsClientId=c)
        z = self._start_height(self._link_aabbs(), 1.0, clearance_m)
        p.resetBasePositionAndOrientation(self._robot, [0, 0, z], orn, physicsClientId=c)
        self._applied = q.copy()

    def _link_aabbs(self) -> list:
        """Bounding boxes (lo, hi) of the base and of every link that has a collision shape."""
        p, c = self._p, self._cid
        out = [p.getAABB(self._robot, -1, physicsClientId=c)]
        for i in range(p.getNumJoints(self._robot, physicsClientId=c)):
            aabb = p.getAABB(self._robot, i, physicsClientId=c)
            if aabb[0][2] < aabb[1][2]:
                out.append(aabb)
        return out

    def _advance(self, n: int, q_block) -> None:
        if n == 0:
            return
        if self._stable_pd is not None:
            self._advance_stable_pd(n, q_block)
        elif self._position_mode:
            self._advance_position(n, q_block)
        else:
            self._advance_spring(n, q_block)

    def _apply_pending_torques(self) -> None:
        p, c = self._p, self._cid
        for link, m_world in self._pending_torques:
            p.applyExternalTorque(self._robot, link, m_world, p.WORLD_FRAME, physicsClientId=c)
        self._pending_torques = []

    def _advance_position(self, n, q_block) -> None:
        p, c, rob, idx = self._p, self._cid, self._robot, self._idx
        a = self._lag_alpha
        step = p.stepSimulation
        send = p.setJointMotorControlArray
        mode = p.POSITION_CONTROL
        fmax, kp, kd = self._fmax, self._kp, self._kd
        for i in range(n):
            if q_block is not None:
                cmd = q_block[i]
                dirty = True
            else:
                cmd = self._cmd
                dirty = self._cmd_changed
            if a < 1.0:
                self._applied += a * (cmd - self._applied)
                dirty = True
            elif dirty:
                self._applied = cmd
            if dirty:
                send(rob, idx, mode, targetPositions=self._applied.tolist(), forces=fmax,
                     positionGains=kp, velocityGains=kd, physicsClientId=c)
                self._cmd_changed = False
            if self._pending_torques:
                self._apply_pending_torques()
            step(physicsClientId=c)
        lin, ang = p.getBaseVelocity(rob, physicsClientId=c)
        if not all(math.isfinite(x) for x in lin + ang):
            raise SimError("base velocity became NaN")

    def _advance_spring(self, n, q_block) -> None:
        p, c, rob, idx = self._p, self._cid, self._robot, self._idx
        a = self._lag_alpha
        k, cd = self._k, self._c
        get = p.getJointStates
        send = p.setJointMotorControlArray
        torque = p.TORQUE_CONTROL
        step = p.stepSimulation
        v = None
        for i in range(n):
            cmd = self._cmd if q_block is None else q_block[i]
            if a < 1.0:
                self._applied += a * (cmd - self._applied)
            else:
                self._applied = cmd
            qs, vs, _, _ = zip(*get(rob, idx, physicsClientId=c))
            v = np.array(vs)
            tau = k * (self._applied - np.array(qs)) - cd * v
            send(rob, idx, torque, forces=tau.tolist(), physicsClientId=c)
            if self._pending_torques:
                self._apply_pending_torques()
            step(physicsClientId=c)
        if v is not None and not np.all(np.isfinite(v)):
            raise SimError("joint velocities became NaN")

    def _advance_stable_pd(self, n, q_block) -> None:
        p, c, rob, idx = self._p, self._cid, self._robot, self._idx
        kp, kd, f = self._stable_pd
        block = np.broadcast_to(self._cmd, (n, len(idx))) if q_block is None else np.asarray(q_block)
        rows = block[:, :, None].tolist()
        send, mode, step = p.setJointMotorControlMultiDofArray, p.STABLE_PD_CONTROL, p.stepSimulation
        for tp in rows:
            send(rob, idx, mode, targetPositions=tp, positionGains=kp, velocityGains=kd, forces=f,
                 physicsClientId=c)
            if self._pending_torques:
                self._apply_pending_torques()
            step(physicsClientId=c)
        lin, ang = p.getBaseVelocity(rob, physicsClientId=c)
        if not all(math.isfinite(x) for x in lin + ang):
            raise SimError("base velocity became NaN")

    def apply_tip_moment(self, module: int, moment_local, react_on_base: bool = False) -> None:
        link = self._idx[module * self._n + self._n - 1]
        m_world = self._module_to_world(module) @ np.asarray(moment_local, dtype=float)
        self._pending_torques.append((link, m_world.tolist()))
        if react_on_base:
            self._pending_torques.append((-1, (-m_world).tolist()))

    # -- SimEngine: state ---------------------------------------------------------
    def base_pose(self) -> tuple[np.ndarray, np.ndarray]:
        pos, orn = self._p.getBasePositionAndOrientation(self._robot, physicsClientId=self._cid)
        return np.array(pos), np.array(orn)

    def base_velocity(self) -> tuple[np.ndarray, np.ndarray]:
        lin, ang = self._p.getBaseVelocity(self._robot, physicsClientId=self._cid)
        return np.array(lin), np.array(ang)

    def coupler_positions(self) -> np.ndarray:
        back = self._p.getLinkState(self._robot, self._back_coupler, physicsClientId=self._cid)[4]
        return np.array([self.base_pose()[0], back])

    def heel_positions(self) -> np.ndarray:
        p, c = self._p, self._cid
        states = p.getLinkStates(self._robot, self._tips, physicsClientId=c)
        out = np.zeros((4, 3))
        for i, s in enumerate(states):
            R = np.array(p.getMatrixFromQuaternion(s[5])).reshape(3, 3)
            out[i] = np.array(s[4]) + R[:, 2] * self._seg
        return out

    def joint_states(self) -> tuple[list[str], np.ndarray, np.ndarray]:
        st = self._p.getJointStates(self._robot, self._idx, physicsClientId=self._cid)
        return (list(self._joint_names), np.array([s[0] for s in st]), np.array([s[1] for s in st]))

    def link_poses(self) -> tuple[np.ndarray, np.ndarray]:
        p, c = self._p, self._cid
        base_pos, base_orn = p.getBasePositionAndOrientation(self._robot, physicsClientId=c)
        states = p.getLinkStates(self._robot, self._link_idx, computeForwardKinematics=1, physicsClientId=c)
        pos = np.array([base_pos] + [s[4] for s in states])
        orn = np.array([base_orn] + [s[5] for s in states])
        return pos, orn

    def _contact_points(self):
        if len(self._ground) == 1:
            return self._p.getContactPoints(bodyA=self._robot, bodyB=self._plane, physicsClientId=self._cid)
        # the robot does not collide with itself: every contact of its links is with the ground
        return self._p.getContactPoints(bodyA=self._robot, physicsClientId=self._cid)

    def foot_contacts(self, points=None) -> tuple[np.ndarray, np.ndarray]:
        pts = self._contact_points() if points is None else points
        force = np.zeros(4)
        contact = np.zeros(4, dtype=bool)
        for pt in pts:
            j = self._link_module.get(pt[3], -1)
            if 0 <= j < 4:
                contact[j] = True
                force[j] += pt[9]
        return contact, force

    def body_contact(self, points=None) -> bool:
        pts = self._contact_points() if points is None else points
        return any(self._link_module.get(pt[3], -1) in (-1, M.B) for pt in pts)

    def sample(self) -> SimSample:
        pos, orn = self.base_pose()
        lin, _ = self.base_velocity()
        back = np.array(self._p.getLinkState(self._robot, self._back_coupler, physicsClientId=self._cid)[4])
        pts = self._contact_points()
        contact, force = self.foot_contacts(pts)
        return SimSample(self.time_s, pos, orn, lin, back, contact, force, self.heel_positions(),
                         self.body_contact(pts))

    def render_rgb(self, width: int = 320, height: int = 240, target=None) -> np.ndarray:
        """(H, W, 3) uint8 frame from a camera following the robot (TinyRenderer, headless).

        The camera looks at ``target`` (default: the body centre) from 1 m, yaw 30 deg, pitch -30 deg.

        The checkered ground plane is drawn here, not by TinyRenderer: rasterising the plane that fills
        most of the frame is about 90 % of TinyRenderer's time (28 ms of a 320 x 240 frame against 2 ms
        without it). Headless, the plane's visual is made transparent and each frame is TinyRenderer's
        picture of everything else (robot, boxes, heightfield) over :func:`_plane_image`: the plane cut
        by the camera's frustum, 1 m squares in the plane's own frame as Bullet textures it, in the two
        colours TinyRenderer gives it (sampled from one full TinyRenderer frame, the first time), white
        beyond. Against TinyRenderer's own frame it differs only along the squares' edges (about 3 % of
        the pixels, sub-pixel placement). With the GUI the plane is left to the GUI.
        """
        p, c = self._p, self._cid
        width, height = check_render_size(width, height)
        target = self.centre_position() if target is None else np.asarray(target, dtype=float)
        view = p.computeViewMatrixFromYawPitchRoll(target.tolist(), 1.0, 30.0, -30.0, 0.0, 2, physicsClientId=c)
        proj = p.computeProjectionMatrixFOV(60.0, width / height, 0.05, 10.0, physicsClientId=c)
        if self.gui:
            return self._tiny_frame(width, height, view, proj)[0]
        if self._plane_colours is None:
            rgb, seg = self._tiny_frame(width, height, view, proj)      # the plane still visible
            self._plane_colours = _sample_plane_colours(rgb, seg, self._plane, self._plane_frame(),
                                                        view, proj)
            p.changeVisualShape(self._plane, -1, rgbaColor=[1, 1, 1, 0], physicsClientId=c)
        rgb, seg = self._tiny_frame(width, height, view, proj)
        out = _plane_image(view, proj, width, height, self._plane_frame(), self._plane_colours)
        np.copyto(out, rgb, where=(seg >= 0)[:, :, None])
        return out

    def _tiny_frame(self, width, height, view, proj) -> tuple[np.ndarray, np.ndarray]:
        """TinyRenderer's (H, W, 3) uint8 RGB and (H, W) segmentation (body id, -1 where nothing is drawn)."""
        p = self._p
        img = p.getCameraImage(width, height, view, proj, renderer=p.ER_TINY_RENDERER, physicsClientId=self._cid)
        rgba = np.reshape(np.asarray(img[2], dtype=np.uint8), (height, width, 4))
        return rgba[:, :, :3].copy(), np.reshape(np.asarray(img[4], dtype=np.int64), (height, width))

    def _plane_frame(self) -> tuple[np.ndarray, np.ndarray]:
        """(origin, 3x3 rotation: columns = the plane's x, y, normal) of the ground plane body in the world."""
        pos, orn = self._p.getBasePositionAndOrientation(self._plane, physicsClientId=self._cid)
        return np.asarray(pos, dtype=float), quat_to_matrix(orn)

    def set_state(self, position, orientation, q) -> None:
        """Pose the robot (base position, quaternion x, y, z, w, 40 joint angles) at rest, without stepping.

        Used to render another engine's state with TinyRenderer.
        """
        p, c = self._p, self._cid
        p.resetBasePositionAndOrientation(self._robot, [float(x) for x in position],
                                          [float(x) for x in orientation], physicsClientId=c)
        for i, qi in zip(self._idx, q):
            p.resetJointState(self._robot, i, float(qi), 0.0, physicsClientId=c)

    def close(self) -> None:
        if not self._closed:
            try:
                self._p.disconnect(physicsClientId=self._cid)
            except Exception:
                pass
            self._closed = True


#: the plane's colours where no TinyRenderer frame could be sampled (flat floor, default light): the two
#: squares of Bullet's checker texture as TinyRenderer shades them
_PLANE_COLOURS_FLAT = np.array([[138, 158, 191], [202, 202, 191]], dtype=np.uint8)
#: what TinyRenderer draws where no body is (the far clip plane is 10 m away)
_SKY_RGB = np.array([255, 255, 255], dtype=np.uint8)
#: pixel centres in normalised device coordinates, per (width, height): x (1, W) and y (H, 1), float32
_NDC_CACHE: dict[tuple[int, int], tuple[np.ndarray, np.ndarray]] = {}


def _ndc(width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
    xy = _NDC_CACHE.get((width, height))
    if xy is None:
        x = ((np.arange(width) + 0.5) / width * 2.0 - 1.0).astype(np.float32)[None, :]
        y = (1.0 - (np.arange(height) + 0.5) / height * 2.0).astype(np.float32)[:, None]
        xy = _NDC_CACHE[(width, height)] = (x, y)
    return xy


def _plane_parity(view, proj, width: int, height: int, frame) -> np.ndarray:
    """(H, W) int8: 0 / 1 = the checker square of the ground plane seen at each pixel (1 m squares in
    the plane's frame, parity of floor(x) + floor(y)), -1 = the ray misses the plane inside the frustum.

    The camera ray of a pixel centre (x, y in normalised device coordinates) is
    d = (x / P[0, 0], y / P[1, 1], -1) in the camera frame (a symmetric perspective projection P, as
    PyBullet's computeProjectionMatrixFOV gives), so its depth along it is its parameter t; the plane
    n . (c + t R d - o) = 0 is hit at t = n . (o - c) / (n . R d), drawn for near <= t <= far.
    Everything per pixel is an affine function of x and y, evaluated on (H, W) arrays.
    """
    origin, rot = frame
    P = np.asarray(proj, dtype=float).reshape(4, 4).T        # PyBullet's matrices: column-major lists
    V = np.asarray(view, dtype=float).reshape(4, 4).T
    near, far = P[2, 3] / (P[2, 2] - 1.0), P[2, 3] / (P[2, 2] + 1.0)
    r_wc = V[:3, :3].T                                        # camera -> world rotation
    cam = -r_wc @ V[:3, 3]
    x, y = _ndc(width, height)
    # world components of d along the plane's axes e_x, e_y and normal n: a x / P00 + b y / P11 - c
    axes = rot.T @ r_wc                                       # rows: e_x, e_y, n in the camera frame
    k = axes[:, 0] / P[0, 0], axes[:, 1] / P[1, 1], -axes[:, 2]
    dn = np.float32(k[0][2]) * x + (np.float32(k[1][2]) * y + np.float32(k[2][2]))
    rel = rot.T @ (cam - origin)                              # the camera in the plane's frame
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.float32(-rel[2]) / dn
    hit = (t >= near) & (t <= far)
    lx = np.floor(np.float32(rel[0]) + t * (np.float32(k[0][0]) * x + (np.float32(k[1][0]) * y + np.float32(k[2][0]))))
    ly = np.floor(np.float32(rel[1]) + t * (np.float32(k[0][1]) * x + (np.float32(k[1][1]) * y + np.float32(k[2][1]))))
    lx += ly
    par = np.where(hit, np.remainder(np.nan_to_num(lx, nan=0.0, posinf=0.0, neginf=0.0), 2.0), -1.0)
    return par.astype(np.int8)


def _plane_image(view, proj, width: int, height: int, frame, colours) -> np.ndarray:
    """(H, W, 3) uint8: the checkered ground plane as TinyRenderer draws it, white where it is not seen."""
    lut = np.empty((3, 3), dtype=np.uint8)
    lut[0], lut[1], lut[2] = colours[0], colours[1], _SKY_RGB
    par = _plane_parity(view, proj, width, height, frame)
    return lut[par]          # -1 -> the last row: the sky


def _sample_plane_colours(rgb, seg, plane_id: int, frame, view, proj) -> np.ndarray:
    """The two colours of the plane's squares in a TinyRenderer frame (median over the pixels where
    the plane is drawn, away from the squares' edges); the flat-floor colours if too few are seen."""
    h, w = seg.shape
    par = _plane_parity(view, proj, w, h, frame)
    # away from edges: the parity of the 4-neighbours agrees
    inner = np.zeros_like(par, dtype=bool)
    inner[1:-1, 1:-1] = ((par[1:-1, 1:-1] == par[:-2, 1:-1]) & (par[1:-1, 1:-1] == par[2:, 1:-1])
                         & (par[1:-1, 1:-1] == par[1:-1, :-2]) & (par[1:-1, 1:-1] == par[1:-1, 2:]))
    out = _PLANE_COLOURS_FLAT.copy()
    for k in (0, 1):
        sel = inner & (par == k) & (seg == plane_id)
        if sel.sum() >= 50:
            out[k] = np.median(rgb[sel], axis=0).astype(np.uint8)
    return out
