"""Simulation parameters of the soft quadruped (Table II plus model/solver settings).

Everything is SI (m, kg, s, rad, N*m/rad, N*m*s/rad). The defaults are the
paper's robot (Table II) and the model settings chosen for the simulator
(see :mod:`soft_quad_sim.model` for how per-joint stiffness and damping
follow from the module values).

Table II gives the damping as ``K_e = 730 N/m`` "damping coefficient at
325 kPa". The unit is that of a stiffness, not of a damping coefficient; read
as a linear PMA damping [N*s/m] acting at the PMA radius r it would give a
module bending damping C_b = K_e r^2 = 0.292 N*m*s/rad, i.e. a bending time
constant C_b/K_b = 0.25 s. Two reasons not to use that as the default joint
damping: (1) the paper's PyBullet model used position motors (its damping
was a tuning of the motor, not a physical joint damper) and tracked 0.8 Hz
gaits, while 0.25 s would already shrink a 0.8 Hz trajectory to ~60 %;
(2) with explicit joint springs (what makes the model fast, see model.py)
a per-joint damping c_k = C_b/w_k on 19 g discs is far beyond the explicit
stability bound c_k < I_k/dt. The default is therefore a small module
damping ``bending_damping_nms_per_rad = 0.005`` (stable at 1/240 s; the
robot's energy is mostly dissipated in the ground contacts), and the
bandwidth limit of the real limb (Sec. V-B) is reproduced with
``actuator_lag_s`` (a first-order lag; C_b/K_b = 0.25 s is the value that
Table II's K_e would imply). Setting ``bending_damping_nms_per_rad = 0``
selects K_e r^2 (only stable with a much smaller time step).

Actuation (``control_mode``, see engine.py): "position" (default) drives
every joint with a PyBullet POSITION_CONTROL motor towards the commanded
joint angle, its torque capped per joint at eq. (9)'s bending torque at the
bending ceiling, K_b * phi_max = 3.71 N*m (``position_max_torque_nm`` = 0),
the way the paper's model is actuated (Sec. IV-B); "spring" makes every
joint an explicit torsion spring k = K_b / w_k (eq. 9 distributed), i.e. a
limb whose bend under a pure moment M is phi = M / K_b.

Ground (``terrain``, :mod:`soft_quad_sim.terrain`): flat (default), an
incline, boxes or a heightfield, given as a mapping (YAML ``terrain:``) or a
spec string (``SimConfig(terrain="slope:0.17")``); its friction defaults
to ``friction`` (the paper's mu = 0.6), times ``friction_boost`` in the engines.

Numerical-stability settings (documented choices, see model.py): the
explicit joint springs k_k = K_b/w_k at dt = 1/240 s are only stable when
the discs' and couplers' *rotational* inertias are raised
(``disc_inertia_scale``, ``coupler_inertia_scale``; their masses, centres of
mass and so the robot's weight distribution are unchanged). With the
defaults (50x) this adds about 1.3e-3 kg*m^2 to each limb's swing inertia
about its base (2.9e-3 kg*m^2 from the disc masses alone). The scale is a
numerical knob the answers must not hang on; measured (sim README, fourth
pass): the position model keeps its turn directions for scales 10-50 at
1/240 s and with the true inertias (1) at 1/480 s, loses them above 50 and
with the true inertias at 1/240 s / 10 iterations (unconverged); the spring
model is unstable at 25 and turns the wrong way at 100.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path

import yaml

from soft_quad_core import constants as C

from .terrain import Terrain, as_terrain

CONTROL_MODES = ("position", "spring")
ENGINES = ("pybullet", "mujoco")


@dataclass
class SimConfig:
    # --- soft module (Table II, identical for the four limbs and the body) ---
    module_length_m: float = C.MODULE_LENGTH_M
    module_radius_m: float = C.MODULE_RADIUS_M
    module_mass_kg: float = C.MODULE_MASS_KG
    discs_per_module: int = 8
    bending_stiffness_nm_per_rad: float = C.BENDING_STIFFNESS_NM_PER_RAD  # K_b, eq. (9)
    damping_n_per_m: float = C.DAMPING_N_PER_M                            # Table II "K_e"
    bending_damping_nms_per_rad: float = 0.005           # C_b; 0 -> K_e * r^2 (see above)
    phi_max_rad: float = C.PHI_MAX_RAD                   # Table II bending ceiling
    # --- body (Table II) ---
    body_length_m: float = C.BODY_LENGTH_M
    body_width_m: float = C.BODY_WIDTH_M
    body_height_m: float = C.BODY_HEIGHT_M
    robot_mass_kg: float = C.ROBOT_MASS_KG
    # --- environment ---
    friction: float = 0.6                                # mu_x = mu_y of the floor (Sec. IV-C)
    terrain: Terrain = Terrain()                         # the ground (terrain.py); flat by default
    friction_boost: float = 1.08                         # the paper's ~8 % increase
    restitution: float = 0.0
    gravity_mps2: float = 9.81
    # --- actuation ---
    actuator_lag_s: float = 0.0                          # first-order lag time constant; 0 = off
    # --- engine and solver ---
    engine: str = "pybullet"                             # "pybullet" (the paper's, Sec. IV) | "mujoco"; engine.py
    time_step_s: float = 1.0 / 240.0
    solver_iterations: int = 10
    disc_inertia_scale: float = 50.0                     # multiplies the discs' rotational inertia
    coupler_inertia_scale: float = 50.0                  # multiplies the couplers' rotational inertia
    control_mode: str = "position"                       # "position" (paper, Sec. IV-B) | "spring"; see engine.py
    position_gain: float = 1.0                           # position motors: Bullet positionGain (error per step)
    velocity_gain: float = 1.0                           # position motors: Bullet velocityGain
    position_max_torque_nm: float = 0.0                  # per-joint motor torque cap; 0 -> K_b * phi_max (eq. 9)
    # --- MuJoCo engine only (mjcf.py, mujoco_engine.py) ---
    mujoco_servo_impedance: float = 0.99                 # position servos: share of the velocity error removed per step
    mujoco_contact_timeconst_s: float = 0.02             # contact stiffness: solref time constant (damping ratio 1)
    # --- trial / fall criterion ---
    fall_tilt_rad: float = math.radians(60.0)
    fall_height_m: float = 0.0                           # 0 -> body-module radius (belly on floor)

    def __post_init__(self):
        # a mapping (YAML) or a spec string such as "slope:0.17" becomes a Terrain
        if not isinstance(self.terrain, Terrain):
            self.terrain = as_terrain(self.terrain)

    # derived -----------------------------------------------------------
    @property
    def ground_mu(self) -> float:
        """The ground's mu: the terrain's own ``friction``, else ``friction`` (the paper's 0.6)."""
        return self.terrain.mu(self.friction)

    @property
    def mu_effective(self) -> float:
        """mu of the ground in the engines: the ground's mu times ``friction_boost``."""
        return self.ground_mu * self.friction_boost

    @property
    def motor_torque_limit_nm(self) -> float:
        """Per-joint torque cap of the position motors: eq. (9) at the bending ceiling, K_b * phi_max."""
        if self.position_max_torque_nm > 0:
            return self.position_max_torque_nm
        return self.bending_stiffness_nm_per_rad * self.phi_max_rad

    @property
    def module_damping_nms_per_rad(self) -> float:
        if self.bending_damping_nms_per_rad > 0:
            return self.bending_damping_nms_per_rad
        return self.damping_n_per_m * self.module_radius_m ** 2

    @property
    def coupler_mass_kg(self) -> float:
        """Mass of each of the two couplers (front, back): total minus five modules."""
        return (self.robot_mass_kg - 5 * self.module_mass_kg) / 2.0

    def validate(self) -> None:
        """Raise ValueError on non-finite or out-of-range values."""
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if isinstance(v, float) and not math.isfinite(v):
                raise ValueError(f"SimConfig.{f.name} = {v!r} is not finite")
        pos = ["module_length_m", "module_radius_m", "module_mass_kg", "bending_stiffness_nm_per_rad",
               "body_length_m", "body_width_m", "body_height_m", "robot_mass_kg", "time_step_s",
               "disc_inertia_scale", "coupler_inertia_scale"]
        for name in pos:
            if not getattr(self, name) > 0:
                raise ValueError(f"SimConfig.{name} must be > 0, got {getattr(self, name)!r}")
        nonneg = ["damping_n_per_m", "bending_damping_nms_per_rad", "friction", "friction_boost",
                  "restitution", "actuator_lag_s", "fall_height_m", "gravity_mps2"]
        for name in nonneg:
            if not getattr(self, name) >= 0:
                raise ValueError(f"SimConfig.{name} must be >= 0, got {getattr(self, name)!r}")
        if not (isinstance(self.discs_per_module, int) and 2 <= self.discs_per_module <= 32
                and self.discs_per_module % 2 == 0):
            raise ValueError("SimConfig.discs_per_module must be an even int in [2, 32], "
                             f"got {self.discs_per_module!r}")
        if not (isinstance(self.solver_iterations, int) and 1 <= self.solver_iterations <= 1000):
            raise ValueError(f"SimConfig.solver_iterations must be an int in [1, 1000], got {self.solver_iterations!r}")
        if not 0 < self.phi_max_rad <= math.pi:
            raise ValueError("SimConfig.phi_max_rad must be in (0, pi]")
        if self.time_step_s > 0.02:
            raise ValueError("SimConfig.time_step_s must be <= 0.02 s")
        if self.coupler_mass_kg <= 0:
            raise ValueError("SimConfig.robot_mass_kg must exceed 5 * module_mass_kg (couplers need mass)")
        if self.body_length_m <= self.module_length_m:
            raise ValueError("SimConfig.body_length_m must exceed module_length_m (room for couplers)")
        if self.body_width_m <= 2 * self.module_length_m:
            raise ValueError("SimConfig.body_width_m must exceed 2 * module_length_m (room for the coupler)")
        if self.engine not in ENGINES:
            raise ValueError(f"SimConfig.engine must be one of {ENGINES}, got {self.engine!r}")
        if self.control_mode not in CONTROL_MODES:
            raise ValueError(f"SimConfig.control_mode must be one of {CONTROL_MODES}, got {self.control_mode!r}")
        if not 0.0 < self.position_gain <= 10.0:
            raise ValueError("SimConfig.position_gain must be in (0, 10]")
        if not 0.0 <= self.velocity_gain <= 10.0:
            raise ValueError("SimConfig.velocity_gain must be in [0, 10]")
        if not 0.0 <= self.position_max_torque_nm <= 1000.0:
            raise ValueError("SimConfig.position_max_torque_nm must be in [0, 1000] N*m (0 = K_b * phi_max)")
        if not 0.5 <= self.mujoco_servo_impedance <= 0.9999:
            raise ValueError("SimConfig.mujoco_servo_impedance must be in [0.5, 0.9999]")
        if not 0.0 < self.mujoco_contact_timeconst_s <= 1.0:
            raise ValueError("SimConfig.mujoco_contact_timeconst_s must be in (0, 1] s (MuJoCo uses at least 2 dt)")
        if self.engine == "mujoco" and self.restitution != 0:
            raise ValueError("SimConfig.restitution must be 0 with engine 'mujoco' (its contacts are critically "
                             "damped soft constraints; there is no coefficient of restitution)")
        if not 0 < self.fall_tilt_rad < math.pi:
            raise ValueError("SimConfig.fall_tilt_rad must be in (0, pi)")
        if not isinstance(self.terrain, Terrain):
            raise ValueError(f"SimConfig.terrain must be a Terrain, got {type(self.terrain).__name__}")
        self.terrain.validate()

    # (de)serialisation ------------------------------------------------------
    def to_dict(self) -> dict:
        """Plain dict of the fields; ``terrain`` as a nested dict, left out when it is the default flat
        ground (so the dict, and the sweep's settings hashes, of a flat-ground config are those of a
        config without terrain)."""
        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        if self.terrain == Terrain():
            del d["terrain"]
        else:
            d["terrain"] = self.terrain.to_dict()
        return d

    @classmethod
    def from_dict(cls, d: dict) -> SimConfig:
        if not isinstance(d, dict):
            raise ValueError(f"SimConfig.from_dict needs a mapping, got {type(d).__name__}")
        names = {f.name: f for f in dataclasses.fields(cls)}
        unknown = sorted(set(d) - set(names))
        if unknown:
            raise ValueError(f"unknown SimConfig keys: {unknown}")
        kw = {}
        for k, v in d.items():
            default = names[k].default
            if k == "terrain":
                try:
                    kw[k] = as_terrain(v)
                except ValueError as e:
                    raise ValueError(f"SimConfig.terrain: {e}") from None
                continue
            try:
                if isinstance(default, bool):
                    kw[k] = bool(v)
                elif isinstance(default, int):
                    if isinstance(v, float) and not v.is_integer():
                        raise ValueError
                    kw[k] = int(v)
                elif isinstance(default, float):
                    kw[k] = float(v)
                else:
                    kw[k] = str(v)
            except (TypeError, ValueError):
                raise ValueError(f"SimConfig.{k}: cannot use {v!r}") from None
        cfg = cls(**kw)
        cfg.validate()
        return cfg

    @classmethod
    def from_yaml(cls, path) -> SimConfig:
        """Load a YAML mapping (optionally nested under ``sim:``)."""
        data = yaml.safe_load(Path(path).read_text()) or {}
        if isinstance(data, dict) and "sim" in data and isinstance(data["sim"], dict):
            data = data["sim"]
        return cls.from_dict(data)
