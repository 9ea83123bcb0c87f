"""The engine-neutral simulator interface, ROS-free.

One model of the soft quadruped (:class:`~soft_quad_sim.config.SimConfig`,
geometry in :mod:`soft_quad_sim.model`) runs in one of two physics engines,
selected by ``SimConfig.engine``:

* ``"pybullet"`` (default): :class:`soft_quad_sim.pybullet_engine.PyBulletSim`,
  the paper's engine (Sec. IV);
* ``"mujoco"``: :class:`soft_quad_sim.mujoco_engine.MuJoCoSim`, the same robot
  generated as MJCF (:mod:`soft_quad_sim.mjcf`), several times faster.

:func:`make_engine` builds the selected one. The trial API
(:mod:`soft_quad_sim.trial`), the ``sim`` node and the benchmarks use only
the public methods of :class:`SimEngine`:

===============================  ==============================================
``reset(theta, phi, clearance)``  put the robot in a pose, at rest, time 0
``set_curves(theta, phi)``        command the five modules' (theta, phi)
``step(n)``                       advance n steps holding the command
``step_joint_targets(q_block)``   advance len(q_block) steps, row i at step i
``base_pose()``                   base_link position, quaternion (x, y, z, w)
``base_velocity()``               base_link linear / angular velocity (world)
``coupler_positions()``           front and back coupler centres (world)
``centre_position()``             body centre (midpoint of the couplers)
``heel_positions()``              heel points of FR, FL, BL, BR (world)
``heel_positions_local()``        chain tips in each module's base frame {O_j}
``foot_contacts()``               ground contact and normal force per limb
``body_contact()``                body module or a coupler on the ground
``ground_height(x, y)``           height of the terrain (``SimConfig.terrain``)
``joint_states()``                names, angles, velocities of the 40 joints
``link_poses()``                  pose of every URDF link (world), ``link_names`` order
``sample()``                      all of the above a trial records, one call
``sample_values()``               the same as plain Python values (the trial's form)
``apply_tip_moment(...)``         external moment on a module's tip, one step
``snapshot()`` / ``restore(s)``   copy / bring back the whole state (MuJoCo; None in PyBullet)
``render_rgb(w, h)``              headless RGB frame of a following camera
``close()``                       release the engine
===============================  ==============================================

Commands: a bend (theta, phi) per module (order FR, FL, BL, BR, B, eq. 4) is
spread over the module's 8 joints by :func:`soft_quad_sim.model.curves_to_joint_angles`;
joint targets are module-major (FR j0..j7, FL, BL, BR, B).

Frames: world = odom (REP-105), z up; ``base_link`` is the front coupler (the
robot frame {O_R} of eq. 10), x forward, y left.
"""
from __future__ import annotations

import abc
import math
from dataclasses import dataclass

import numpy as np

from soft_quad_core.curves import validate_limb_curves as validate_curves

from . import model as M
from .config import ENGINES, SimConfig

__all__ = ["ENGINES", "SimEngine", "SimError", "SimSample", "default_stance_pose", "make_engine",
           "validate_curves"]


class SimError(RuntimeError):
    """The simulation became invalid (NaN or explosion)."""


def default_stance_pose() -> tuple[np.ndarray, np.ndarray]:
    """Stance pose of the paper's best trot (Sec. V-C), from the gait library."""
    from soft_quad_gait.gaits import PAPER_BEST_TROT, Gait
    th, ph = Gait(PAPER_BEST_TROT).stance_pose()
    return np.asarray(th, dtype=float), np.asarray(ph, dtype=float)


#: the layout of the values of :meth:`SimEngine.sample_values`: name -> slice
SAMPLE_VALUES = {"base_position": slice(0, 3), "base_orientation": slice(3, 7), "base_linear_velocity": slice(7, 10),
                 "back_coupler_position": slice(10, 13), "heel_positions": slice(13, 25)}


@dataclass
class SimSample:
    """What a trial records at one sample (world frame, SI)."""
    time_s: float
    base_position: np.ndarray      # (3,) base_link = front coupler centre
    base_orientation: np.ndarray   # (4,) quaternion x, y, z, w
    base_linear_velocity: np.ndarray   # (3,)
    back_coupler_position: np.ndarray  # (3,)
    foot_contact: np.ndarray       # (4,) bool, FR, FL, BL, BR
    foot_force: np.ndarray         # (4,) summed normal force [N]
    heel_positions: np.ndarray     # (4, 3) heel points (tip of each limb's last disc)
    body_contact: bool             # body module or a coupler touches the floor


class SimEngine(abc.ABC):
    """The soft quadruped in one physics engine; see the module docstring for the interface."""

    #: ``SimConfig.engine`` value of the implementation
    name: str = ""

    def __init__(self, config: SimConfig | None = None, gui: bool = False):
        self.config = config if config is not None else SimConfig()
        self.config.validate()
        self.gui = bool(gui)
        self.time_step_s = float(self.config.time_step_s)
        self.time_s = 0.0
        self._steps = 0
        self._n = self.config.discs_per_module
        self._joint_names = M.joint_names(self.config)
        self._link_tree = M.link_tree(self.config)
        lag = self.config.actuator_lag_s
        #: exact discretisation of the first-order actuator lag (1 = no lag)
        self._lag_alpha = 1.0 if lag <= 0 else 1.0 - math.exp(-self.time_step_s / lag)
        self._theta = np.zeros(5)
        self._phi = np.zeros(5)
        self._cmd = np.zeros(5 * self._n)
        #: set when ``_cmd`` changed outside the stepping (set_curves, reset); engines may clear it
        self._cmd_changed = True
        self._closed = False

    # -- commands ------------------------------------------------------------
    def joint_targets(self, theta, phi) -> np.ndarray:
        """(40,) joint angles of the (validated) curves (theta, phi) (eq. 4 spread over the joints)."""
        return M.curves_to_joint_angles(theta, phi, self._n).reshape(-1)     # (5, n) module by module

    @property
    def joint_names(self) -> list[str]:
        return list(self._joint_names)

    @property
    def link_names(self) -> list[str]:
        """The URDF's links (:func:`soft_quad_sim.model.link_tree` order): the rows of :meth:`link_poses`."""
        return [name for name, _ in self._link_tree]

    @property
    def link_parents(self) -> list[str]:
        """Parent link of each of :attr:`link_names` in the URDF ('' for base_link)."""
        return [parent for _, parent in self._link_tree]

    @property
    def step_count(self) -> int:
        """Physics steps since the last reset."""
        return self._steps

    @property
    def commanded_curves(self) -> tuple[np.ndarray, np.ndarray]:
        """(theta, phi) of the last accepted :meth:`set_curves` or :meth:`reset`."""
        return self._theta.copy(), self._phi.copy()

    @property
    def commanded_joint_targets(self) -> np.ndarray:
        """(40,) joint angles currently commanded (before the actuator lag)."""
        return self._cmd.copy()

    def reset(self, theta=None, phi=None, base_height_m=None) -> None:
        """Put the robot in a pose, at rest, and set the time to 0.

        Start pose (Sec. V-C): the robot hangs in the given pose (default: the
        stance pose of the paper's best trot, :func:`default_stance_pose`),
        level (on a slope: its body parallel to the plane,
        :meth:`~soft_quad_sim.terrain.Terrain.tilt_quaternion`), heading +x,
        with its base above the origin, lowered onto the local ground until
        the first of its colliding parts is ``base_height_m`` above it
        (default 5 mm; 0 = touching): every colliding link's bounding box
        clears the highest ground under its footprint
        (:meth:`~soft_quad_sim.terrain.Terrain.max_height_over`) by at least
        that. The trial then lets it settle onto its limbs before the gait starts.
        """
        if theta is None or phi is None:
            th0, ph0 = default_stance_pose()
            theta = th0 if theta is None else theta
            phi = ph0 if phi is None else phi
        th, ph = validate_curves(theta, phi, self.config.phi_max_rad)
        h = 0.005 if base_height_m is None else float(base_height_m)
        if not (math.isfinite(h) and 0.0 <= h <= 2.0):
            raise ValueError(f"base_height_m must be in [0, 2] m, got {base_height_m!r}")
        q = self.joint_targets(th, ph)
        self._reset_pose(q, h)
        self._cmd = q.copy()
        self._cmd_changed = True
        self._theta, self._phi = th.copy(), ph.copy()
        self.time_s = 0.0
        self._steps = 0

    def set_curves(self, theta, phi, validated: bool = False) -> None:
        """Command the five modules' curve parameters (order FR, FL, BL, BR, B).

        Raises ValueError (and keeps the previous command) when the command
        breaks the LimbCurves contract (soft_quad_core.curves); phi above the
        config's phi_max_rad saturates. ``validated``: ``theta`` and ``phi``
        are what ``validate_curves(..., config.phi_max_rad)`` returned (the
        sim node checks each command on arrival), so they are not checked again.
        """
        if validated:
            th, ph = np.asarray(theta, dtype=float), np.asarray(phi, dtype=float)
        else:
            th, ph = validate_curves(theta, phi, self.config.phi_max_rad)
        self._theta, self._phi = th, ph
        self._cmd = self.joint_targets(th, ph)
        self._cmd_changed = True

    def step(self, n: int = 1) -> None:
        """Advance n time steps (each ``time_step_s``) holding the command; SimError on NaN/explosion."""
        n = int(n)
        if n < 0:
            raise ValueError("n must be >= 0")
        self._advance(n, None)
        self._steps += n
        self.time_s = self._steps * self.time_step_s

    def step_joint_targets(self, q_block) -> None:
        """Advance len(q_block) steps, commanding row i of q_block ((N, 40) joint angles) at step i.

        The fast path of the trial loop: no per-step validation, so the rows
        must be finite (e.g. from :func:`soft_quad_sim.model.curves_to_joint_angles`
        of validated curves). Raises SimError on NaN.
        """
        q_block = np.asarray(q_block, dtype=float)
        if q_block.ndim != 2 or q_block.shape[1] != 5 * self._n:
            raise ValueError(f"q_block must be (N, {5 * self._n})")
        n = q_block.shape[0]
        if n == 0:
            return
        self._advance(n, q_block)
        self._cmd = q_block[-1].copy()
        self._steps += n
        self.time_s = self._steps * self.time_step_s

    # -- snapshots -----------------------------------------------------------
    def snapshot(self):
        """A copy of the whole simulation state, physics and the engine's own (time, command, lagged
        targets), for :meth:`restore`; None where the engine cannot restore a state exactly (PyBullet).
        """
        return None

    def restore(self, snap) -> None:
        """Return to the state :meth:`snapshot` copied (from this engine's model): every step from
        there is the same, bit for bit, as from the state it copied."""
        raise NotImplementedError(f"the {self.name} engine has no snapshots")

    # -- state ---------------------------------------------------------------
    def centre_position(self) -> np.ndarray:
        """Midpoint of the front and back couplers (body centre) in the world frame."""
        c = self.coupler_positions()
        return 0.5 * (c[0] + c[1])

    def heel_positions_local(self) -> np.ndarray:
        """(5, 3) tip positions of each module's chain in its own base frame {O_j} (from joint angles)."""
        _, q, _ = self.joint_states()
        n, L = self._n, self.config.module_length_m
        return np.array([M.module_chain_fk(q[j * n:(j + 1) * n], L)[0] for j in range(5)])

    def sample(self) -> SimSample:
        """Everything a trial records at one sample (engines may override this for speed)."""
        pos, orn = self.base_pose()
        lin, _ = self.base_velocity()
        contact, force = self.foot_contacts()
        return SimSample(self.time_s, pos, orn, lin, self.coupler_positions()[1], contact, force,
                         self.heel_positions(), self.body_contact())

    def sample_values(self) -> tuple[list, list, list, bool]:
        """:meth:`sample` as plain Python values, the form a trial stores (engines override it for speed).

        Returns (values, foot contact (4,) bool, foot force (4,) [N], body contact): ``values`` are the
        25 floats of :data:`SAMPLE_VALUES`: base_link position (3), quaternion x, y, z, w (4), linear
        velocity (3), back coupler position (3), heel points FR, FL, BL, BR (4 x 3).
        """
        s = self.sample()
        vals = (s.base_position.tolist() + s.base_orientation.tolist() + s.base_linear_velocity.tolist()
                + s.back_coupler_position.tolist() + np.asarray(s.heel_positions).ravel().tolist())
        return vals, np.asarray(s.foot_contact, dtype=bool).tolist(), np.asarray(s.foot_force).tolist(), \
            bool(s.body_contact)

    def _start_height(self, aabbs, base_z: float, clearance_m: float) -> float:
        """Base height that puts the robot, whose colliding links have the bounding boxes ``aabbs``
        ((lo (3,), hi (3,)) pairs) with its base at ``base_z``, ``clearance_m`` above the local ground."""
        t = self.config.terrain
        lo = min(a[0][2] - t.max_height_over(a[0][0], a[1][0], a[0][1], a[1][1]) for a in aabbs)
        return base_z - lo + clearance_m

    def ground_height(self, x, y):
        """Ground height [m] at horizontal positions (x, y): :meth:`soft_quad_sim.terrain.Terrain.height`."""
        return self.config.terrain.height(x, y)

    def _module_to_world(self, module: int) -> np.ndarray:
        """Rotation {O_j} -> world of a module's base frame, with the body's commanded bend."""
        frames = M.module_base_frames(self.config, float(self._theta[M.B]), float(self._phi[M.B]))
        return quat_to_matrix(self.base_pose()[1]) @ frames[module, :3, :3]

    # -- lifetime ------------------------------------------------------------
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __del__(self):
        try:
            self.close()
        except Exception:
            pass

    # -- what an engine implements ------------------------------------------------
    @abc.abstractmethod
    def _reset_pose(self, q: np.ndarray, clearance_m: float) -> None:
        """Joints at q, at rest, oriented by the terrain's tilt, ``clearance_m`` above the local ground
        (:meth:`_start_height`); targets = q."""

    @abc.abstractmethod
    def _advance(self, n: int, q_block: np.ndarray | None) -> None:
        """Step n times: targets ``self._cmd`` (q_block None) or row i of q_block at step i."""

    @abc.abstractmethod
    def base_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """base_link position (3,) and orientation quaternion (x, y, z, w) in the world."""

    @abc.abstractmethod
    def base_velocity(self) -> tuple[np.ndarray, np.ndarray]:
        """base_link linear and angular velocity (3,), (3,) in the world frame."""

    @abc.abstractmethod
    def coupler_positions(self) -> np.ndarray:
        """(2, 3) centres of the front (base_link) and back couplers in the world."""

    @abc.abstractmethod
    def heel_positions(self) -> np.ndarray:
        """(4, 3) heel points (tip of the last disc) of FR, FL, BL, BR in the world."""

    @abc.abstractmethod
    def foot_contacts(self) -> tuple[np.ndarray, np.ndarray]:
        """Ground contact (4,) bool and summed normal force (4,) [N] of the limbs FR, FL, BL, BR."""

    @abc.abstractmethod
    def body_contact(self) -> bool:
        """True while the body module or a coupler touches the floor."""

    @abc.abstractmethod
    def joint_states(self) -> tuple[list[str], np.ndarray, np.ndarray]:
        """(names, angles [rad], velocities [rad/s]) of the 40 joints, module-major."""

    @abc.abstractmethod
    def link_poses(self) -> tuple[np.ndarray, np.ndarray]:
        """Positions (L, 3) and quaternions (L, 4; x, y, z, w) of the URDF link frames in the world.

        Rows in :attr:`link_names` order; a link frame is the URDF's (a disc's
        at its proximal joint), the engine's state after the last step.
        """

    @abc.abstractmethod
    def apply_tip_moment(self, module: int, moment_local, react_on_base: bool = False) -> None:
        """Apply a moment [N*m], given in the module's base frame {O_j}, to its last disc for the next step.

        ``react_on_base``: apply the opposite moment to base_link as well (no net external moment).
        """

    @abc.abstractmethod
    def render_rgb(self, width: int = 320, height: int = 240) -> np.ndarray:
        """(H, W, 3) uint8 frame from a camera following the robot (headless)."""

    @abc.abstractmethod
    def close(self) -> None:
        """Release the engine (idempotent)."""


def quat_to_matrix(q) -> np.ndarray:
    """Rotation matrix of a quaternion (x, y, z, w)."""
    x, y, z, w = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def check_render_size(width, height) -> tuple[int, int]:
    width, height = int(width), int(height)
    if not (8 <= width <= 4096 and 8 <= height <= 4096):
        raise ValueError("width/height must be in [8, 4096]")
    return width, height


def make_engine(config: SimConfig | None = None, gui: bool = False) -> SimEngine:
    """The engine ``config.engine`` selects ("pybullet" default, "mujoco"), built from ``config``."""
    cfg = config if config is not None else SimConfig()
    cfg.validate()
    if cfg.engine == "mujoco":
        from .mujoco_engine import MuJoCoSim
        return MuJoCoSim(cfg, gui=gui)
    from .pybullet_engine import PyBulletSim
    return PyBulletSim(cfg, gui=gui)
