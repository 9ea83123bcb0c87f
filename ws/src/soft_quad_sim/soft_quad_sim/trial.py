"""Trial API: run one gait of the gait library on the simulated robot and measure it.

Engine: ``SimConfig.engine`` (:func:`soft_quad_sim.engine.make_engine`); the trial uses
only the engine-neutral interface of :mod:`soft_quad_sim.engine`.

Protocol (Sec. V-C): the robot starts held in the gait's stance pose
(``Gait.stance_pose()``), level, its lowest point 5 mm above the floor, and is
released: it settles onto its limbs for ``settle_s`` (1 s by default) while
holding that pose. Then the gait runs for ``duration_s`` from gait time 0,
its first ``start_blend_s`` (0.5 s) cross-faded from the stance pose (the
gait's t = 0 sample is not the stance pose: at t = 0 the heels are at the
chord ends, up to rho sin(pi D) = 3.5 cm from it for the best trot, which
would be commanded as a jump within one 4 ms step). The joint targets are
commanded at every physics step.
All metrics below refer to the gait phase only (t = 0 .. duration_s after
settling). Samples are taken every ``sample_steps`` steps, the step count
closest to 1/60 s (4 steps at the default 1/240 s: 60 Hz, the sim node's
odometry rate, so that the 1/60 s window of the peak measures is resolved),
and at the end.
Every sample is kept in ``TrialResult.trajectory`` (:class:`Trajectory`).

Steps of :func:`run_trial`: :func:`plan_trial` (gait and command table),
:func:`start_trial` (engine, start pose, settling; a :class:`SettleCache` reuses settled
states and engines between trials), :func:`record_gait`
(the sample loop), :func:`trial_metrics` (the numbers below, from the
trajectory).

Metric definitions (documented choices):

* position: the body centre = midpoint of the front and back couplers;
  heading psi = yaw of ``base_link`` (front coupler).
* ``mean_speed_mps``: forward progress along the robot's own heading,
  sum(dp . (cos psi, sin psi)) / duration (for a straight gait this is the
  net forward displacement / time; for a turn it is the speed along the arc).
  ``speed_bl_per_s`` = that / body length (Table II L_M = 0.32 m).
* ``lateral_drift_m``: final displacement perpendicular to the initial heading
  (+ = left, REP-103). ``yaw_rate_radps``: (unwrapped yaw change) / duration,
  + = counter-clockwise (left).
* ``angular_speed_per_turn_radius``: Table VII's measure. Its values (2.36,
  1.64, 1.16 for lambda = 40, 50, 60 cm) scale like v/lambda^2 with
  v ~ 0.38 m/s (0.378/0.4^2 = 2.36), i.e. |yaw rate| / |lambda| in
  rad m^-1 s^-1 (the paper's "rad/ms" read as rad/(m*s)). NaN for a
  straight gait (lambda = 0).
* ``roll_max_rad`` / ``pitch_max_rad``: largest |roll| / |pitch| of base_link
  relative to the ground plane (``SimConfig.terrain``: the incline of a
  slope, level for every other kind). ``min_body_height_m``: lowest
  coupler-centre height above the ground under it (``Terrain.height``).
* ``fell``: that |roll| or |pitch| above ``SimConfig.fall_tilt_rad`` (60 deg), or a
  coupler centre below ``SimConfig.fall_height_m`` above the ground (default: the body height
  h = 4 cm, i.e. the body is within 2 cm of the ground: it lies on its belly).
  A crawl (``gait = "crawl"``) rests its body on the floor while its limbs
  swing, by design (``soft_quad_gait.gaits``, item 5: the crawl posture), so
  for a crawl only the tilt criterion applies.
  ``fell_time_s`` is the gait time of the first such sample.
* ``slope_progress_m``: displacement of the body centre up the ground
  plane (``soft_quad_core.measures.slope_progress``; on a slope the distance
  along the incline, elsewhere the horizontal displacement towards the
  terrain's ``uphill_rad``); ``slope_speed_mps`` = that / duration;
  ``height_gained_m``: the body centre's change of height.
* ``slip_m``: total horizontal sliding of the heels on the floor: for every
  limb and every pair of consecutive samples in which that limb's heel
  touches the floor, the horizontal displacement of the heel point (tip of
  the last disc); summed over the four limbs.
* ``contact_pattern``: (N, 4) bool, FR, FL, BL, BR in ground contact at each
  sample. ``distance_m``: planar path length of the body centre;
  ``path_xy``: (N, 2) body-centre positions, ``base_xy``: (N, 2) positions of
  ``base_link`` (the front coupler: what the sim node's odom gives),
  ``yaw_rad``: (N,) the heading psi (unwrapped) and ``time_s``: (N,) the gait
  time of each sample (the input of ``soft_quad_core.measures`` for any part
  of the run); all of them are taken from ``trajectory``.

Run measures (``soft_quad_core.measures.measure_run`` of the body centre over
the whole gait phase, lambda = the gait's ``turn_radius_m``): every field of
``RunMeasures`` reads as a ``TrialResult`` attribute of the same name and is a
key of ``to_dict()``, prefixed ``m_`` where the name clashes with a field of
the trial (``m_duration_s``); ``notes`` become ``measure_notes``: ``peak_speed_mps``
(1/30 s window), ``peak_speed_60hz_mps``, ``net_speed_mps`` (along the initial
heading), ``path_length_speed_mps``, ``mean_yaw_rate_radps``,
``peak_yaw_rate_radps``, ``turn_radius_achieved_m``,
``peak_angular_speed_per_turn_radius`` and the rest. ``mean_speed_mps`` above
is none of them: it is the velocity along the heading (a turn's arc speed).

Gait class (``soft_quad_core.gait_class``): the support quantities of
``support_measures`` (``SUPPORT_KEYS``, fields of the same names) from the
foot and body contacts after the start blend, the heel slip scaled to that
part and divided by the ground spread s = 2 rho sin(pi D) (eq. 17), and
``gait_class`` / ``gait_class_reasons``: ``classify`` with its default
thresholds. A sweep keeps the quantities, so it can classify again with
other thresholds.

Outcomes: "ok"; "fell" (and, with ``stop_on_fall``, the trial stops there);
"ik_failed" (the gait library raised GaitError caused by an unreachable
heel); "invalid" (any other rejected parameter); "unstable" (NaN or an
explosion: speed above 20 m/s or the body more than 2 m up).
"""
from __future__ import annotations

import collections
import dataclasses
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from soft_quad_core.checks import is_finite_number as _finite
from soft_quad_core.curves import blend_from_pose
from soft_quad_core.measures import slope_progress
from soft_quad_gait.gaits import Gait, GaitError
from soft_quad_gait.kinematics import UnreachableError

from . import model as M
from .config import SimConfig
from .engine import SAMPLE_VALUES, SimEngine, SimError, make_engine
from .terrain import as_terrain

SETTLE_S = 1.0
START_BLEND_S = 0.5
SAMPLE_PERIOD_S = 1.0 / 60.0
#: explosion criteria of the "unstable" outcome
MAX_SPEED_MPS = 20.0
MAX_HEIGHT_M = 2.0


def _measure_names() -> frozenset:
    from dataclasses import fields as _fields

    from soft_quad_core.gait_class import SUPPORT_KEYS
    from soft_quad_core.measures import RunMeasures
    return frozenset([f.name for f in _fields(RunMeasures) if f.name != "notes"] + list(SUPPORT_KEYS))


_MEASURE_NAMES = _measure_names()


@dataclass
class Trajectory:
    """Every sample of a trial's gait phase (N samples, world frame, SI).

    ``time_s`` is the gait time (0 at the end of settling). Samples are
    ``TrialResult.sample_period_s`` apart except the last one, which is taken at
    the end of the gait (or at a fall with ``stop_on_fall``).
    """
    time_s: np.ndarray           # (N,)
    centre_xyz: np.ndarray       # (N, 3) body centre: midpoint of the couplers
    yaw_rad: np.ndarray          # (N,) heading of base_link, unwrapped
    roll_rad: np.ndarray         # (N,)
    pitch_rad: np.ndarray        # (N,)
    body_height_m: np.ndarray    # (N,) lower of the two coupler-centre heights
    foot_contact: np.ndarray     # (N, 4) bool, FR, FL, BL, BR on the floor
    foot_force_n: np.ndarray     # (N, 4) summed normal force per limb [N]
    heel_xyz: np.ndarray         # (N, 4, 3) heel points (tip of each limb's last disc)
    body_on_ground: np.ndarray   # (N,) bool: the body module or a coupler touches the floor
    base_xyz: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))   # (N, 3) base_link (front coupler)

    @classmethod
    def empty(cls) -> Trajectory:
        return cls(np.zeros(0), np.zeros((0, 3)), np.zeros(0), np.zeros(0), np.zeros(0), np.zeros(0),
                   np.zeros((0, 4), dtype=bool), np.zeros((0, 4)), np.zeros((0, 4, 3)), np.zeros(0, dtype=bool),
                   np.zeros((0, 3)))

    def __len__(self) -> int:
        return int(self.time_s.shape[0])

    def to_dict(self) -> dict:
        return {k: v.tolist() for k, v in self.__dict__.items()}


@dataclass
class TrialResult:
    outcome: str
    params: dict
    duration_s: float
    sim_time_s: float = 0.0
    wall_time_s: float = 0.0
    mean_speed_mps: float = float("nan")
    speed_bl_per_s: float = float("nan")
    lateral_drift_m: float = float("nan")
    yaw_rate_radps: float = float("nan")
    angular_speed_per_turn_radius: float = float("nan")
    roll_max_rad: float = float("nan")
    pitch_max_rad: float = float("nan")
    min_body_height_m: float = float("nan")
    fell: bool = False
    fell_time_s: float | None = None
    slip_m: float = float("nan")
    contact_pattern: np.ndarray = field(default_factory=lambda: np.zeros((0, 4), dtype=bool))
    distance_m: float = float("nan")
    path_xy: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    yaw_rad: np.ndarray = field(default_factory=lambda: np.zeros(0))
    time_s: np.ndarray = field(default_factory=lambda: np.zeros(0))
    base_xy: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    slope_progress_m: float = float("nan")
    slope_speed_mps: float = float("nan")
    height_gained_m: float = float("nan")
    terrain: str = "flat"
    message: str = ""
    sample_period_s: float = 0.0
    duty_factor_measured: list = field(default_factory=list)
    engine: str = ""
    measures: dict = field(default_factory=dict)     # soft_quad_core.measures.RunMeasures.to_dict()
    support: dict = field(default_factory=dict)      # soft_quad_core.gait_class.support_measures
    gait_class: str = ""
    gait_class_reasons: str = ""
    trajectory: Trajectory = field(default_factory=Trajectory.empty)

    def __getattr__(self, name):
        # the run measures and support quantities read as fields (module docstring)
        d = self.__dict__
        for src in ("measures", "support"):
            if name in d.get(src, {}):
                v = d[src][name]
                return float("nan") if v is None else v
        if name in _MEASURE_NAMES:
            return float("nan")     # not measured (the trial did not run)
        raise AttributeError(name)

    def measure(self, point: str = "centre", window_s: float | None = None):
        """``soft_quad_core.measures.RunMeasures`` of the gait phase at ``point``: "centre" (the body
        centre, what ``measures`` holds) or "base_link" (the front coupler: what the sim node's
        odometry, and so a bag, gives). Raises MeasureError when the trial has no samples."""
        from soft_quad_core import measures as _m

        if point not in ("centre", "base_link"):
            raise ValueError(f"point must be 'centre' or 'base_link', got {point!r}")
        xy = self.path_xy if point == "centre" else self.base_xy
        lam = float(self.params.get("turn_radius_m", 0.0) or 0.0)
        kw = {} if window_s is None else {"window_s": window_s}
        return _m.measure_run(self.time_s, xy[:, 0] if len(xy) else [], xy[:, 1] if len(xy) else [], self.yaw_rad,
                              turn_radius_m=lam, yaw_unwrapped=True, **kw)

    def to_dict(self, include_arrays: bool = False) -> dict:
        """Plain-Python dict (NaN -> None); arrays and the trajectory only with ``include_arrays``."""
        out = {}
        for k, v in self.__dict__.items():
            if isinstance(v, Trajectory):
                if include_arrays:
                    out[k] = v.to_dict()
                continue
            if isinstance(v, np.ndarray):
                if include_arrays:
                    out[k] = v.tolist()
                continue
            if isinstance(v, (np.floating, np.integer, np.bool_)):
                v = v.item()
            if isinstance(v, float) and not math.isfinite(v):
                v = None
            if k == "duty_factor_measured" and not include_arrays:
                continue
            if k in ("measures", "support"):
                for mk, mv in v.items():
                    if mk == "notes":
                        out["measure_notes"] = "; ".join(mv)
                        continue
                    if isinstance(mv, float) and not math.isfinite(mv):
                        mv = None
                    out[mk if mk not in self.__dict__ else "m_" + mk] = mv
                continue
            out[k] = v
        return out


@dataclass
class TrialPlan:
    """What :func:`plan_trial` prepares: the gait's command table and the trial's step counts."""
    config: SimConfig
    gait: Gait
    stance_theta: np.ndarray     # (5,) start pose
    stance_phi: np.ndarray
    q_cmd: np.ndarray            # (n_gait, 40) joint targets, one row per physics step
    n_gait: int                  # physics steps of the gait phase
    n_settle: int                # physics steps of settling
    sample_steps: int            # physics steps between samples
    start_blend_s: float = START_BLEND_S


class TrialRejected(Exception):
    """A gait or setting that cannot be run: ``outcome`` ("invalid" | "ik_failed") and message."""

    def __init__(self, outcome: str, message: str):
        super().__init__(message)
        self.outcome = outcome


def _params_dict(params) -> dict:
    try:
        return dict(params.to_dict())
    except Exception:
        try:
            return dict(params.__dict__)
        except Exception:
            return {"repr": repr(params)}


def yaw_roll_pitch(q) -> tuple[float, float, float]:
    """(yaw, roll, pitch) [rad] of a quaternion (x, y, z, w), Z-Y-X (yaw-pitch-roll) order."""
    x, y, z, w = q
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    s = max(-1.0, min(1.0, 2 * (w * y - z * x)))
    pitch = math.asin(s)
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return yaw, roll, pitch


def _quat_mul(a, b) -> tuple[float, float, float, float]:
    """Hamilton product a * b of quaternions (x, y, z, w)."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz)


def _is_ik_error(e: BaseException) -> bool:
    chain = [e, e.__cause__, e.__context__]
    if any(isinstance(x, UnreachableError) for x in chain if x is not None):
        return True
    msg = str(e).lower()
    return any(w in msg for w in ("unreachable", "reach", "inverse kinematics", "workspace", "too tight"))




# ---------------------------------------------------------------------------
# the steps of a trial
# ---------------------------------------------------------------------------
def plan_trial(params, duration_s: float, config: SimConfig | None, settle_s: float,
               start_blend_s: float) -> TrialPlan:
    """Check the settings, build the gait and its per-step joint-target table; TrialRejected if it cannot run."""
    if not (_finite(duration_s) and 0 < float(duration_s) <= 3600):
        raise TrialRejected("invalid", f"duration_s must be in (0, 3600] s, got {duration_s!r}")
    if not (_finite(settle_s) and 0 <= float(settle_s) <= 60):
        raise TrialRejected("invalid", f"settle_s must be in [0, 60] s, got {settle_s!r}")
    if not (_finite(start_blend_s) and 0 <= float(start_blend_s) <= 60):
        raise TrialRejected("invalid", f"start_blend_s must be in [0, 60] s, got {start_blend_s!r}")
    try:
        cfg = config if config is not None else SimConfig()
        cfg.validate()
    except Exception as e:
        raise TrialRejected("invalid", f"bad SimConfig: {e}") from None
    try:
        gait = Gait(params)
        dt = cfg.time_step_s
        n_gait = int(round(float(duration_s) / dt))
        t = np.arange(n_gait) * dt
        th, ph, _, _ = gait.sample_array(t)
        th0, ph0 = gait.stance_pose()
        th, ph = blend_from_pose(np.asarray(th, float), np.asarray(ph, float), th0, ph0, t, float(start_blend_s))
        th = np.clip(np.asarray(th, float), -math.pi, math.pi)
        ph = np.clip(np.asarray(ph, float), 0.0, cfg.phi_max_rad)
        if not (np.all(np.isfinite(th)) and np.all(np.isfinite(ph))):
            raise TrialRejected("ik_failed", "gait produced non-finite curve parameters")
        n = cfg.discs_per_module
        q_cmd = np.concatenate([M.curves_to_joint_angles(th[:, j], ph[:, j], n) for j in range(5)], axis=1)
    except TrialRejected:
        raise
    except GaitError as e:
        raise TrialRejected("ik_failed" if _is_ik_error(e) else "invalid", str(e)) from None
    except Exception as e:
        raise TrialRejected("invalid", f"{type(e).__name__}: {e}") from None
    return TrialPlan(cfg, gait, np.asarray(th0, float), np.asarray(ph0, float), q_cmd, n_gait,
                     int(round(float(settle_s) / dt)), max(1, int(round(SAMPLE_PERIOD_S / dt))),
                     float(start_blend_s))


class SettleCache:
    """Settled starts and idle engines kept between the trials of one process (a sweep worker).

    Every trial first settles ``settle_s`` holding the gait's stance pose, and trials with the same
    config and stance pose settle alike: the stance pose depends on fewer parameters than a gait
    (Table IV's 3845 runnable gaits have 122). With a cache, :func:`start_trial` keeps the engine's
    :meth:`~soft_quad_sim.engine.SimEngine.snapshot` of the settled state per (config, stance pose,
    settle steps) and the next such trial restores it instead of settling again; the engine itself
    is kept for the next trial of the same config (a restore or a reset makes it new). The trial is
    the same, bit for bit, as without the cache. Engines without snapshots (PyBullet) are built,
    settled and closed per trial as without a cache. At most ``max_states`` settled states are kept
    (least recently used first out; a MuJoCo state is about 0.6 MB).
    """

    def __init__(self, max_states: int = 256):
        self.max_states = int(max_states)
        self._states: collections.OrderedDict = collections.OrderedDict()
        self._idle: dict = {}                # config key -> an engine not in use
        self._no_snapshot: set = set()       # config keys of engines without snapshots
        self.hits = self.misses = 0

    @staticmethod
    def config_key(cfg: SimConfig) -> str:
        return repr(cfg.to_dict())

    def start(self, plan: TrialPlan) -> SimEngine:
        """The engine of ``plan.config`` with the robot settled in the plan's stance pose."""
        cfg = plan.config
        ck = self.config_key(cfg)
        if ck in self._no_snapshot:
            return _settled(make_engine(cfg), plan)
        key = (ck, plan.stance_theta.tobytes(), plan.stance_phi.tobytes(), plan.n_settle)
        sim = self._idle.pop(ck, None)
        snap = self._states.get(key)
        if snap is not None:
            if sim is None:
                sim = make_engine(cfg)
            try:
                sim.restore(snap)
            except BaseException:
                sim.close()
                raise
            self._states.move_to_end(key)
            self.hits += 1
            return sim
        self.misses += 1
        sim = _settled(sim if sim is not None else make_engine(cfg), plan)
        snap = sim.snapshot()
        if snap is None:
            self._no_snapshot.add(ck)
            return sim
        self._states[key] = snap
        while len(self._states) > self.max_states:
            self._states.popitem(last=False)
        return sim

    def release(self, cfg: SimConfig, sim: SimEngine) -> None:
        """Hand back the engine of a finished trial: kept for the next trial of ``cfg`` (or closed)."""
        ck = self.config_key(cfg)
        if ck in self._no_snapshot or ck in self._idle:
            sim.close()
            return
        self._idle[ck] = sim

    def clear(self) -> None:
        """Forget the states and close the idle engines."""
        for sim in self._idle.values():
            sim.close()
        self._idle.clear()
        self._states.clear()


def _settled(sim: SimEngine, plan: TrialPlan) -> SimEngine:
    try:
        sim.reset(plan.stance_theta, plan.stance_phi)
        sim.step(plan.n_settle)
    except BaseException:
        sim.close()
        raise
    return sim


def start_trial(plan: TrialPlan, sim_factory: Callable[[SimConfig], SimEngine] | None = None,
                settle_cache: SettleCache | None = None) -> SimEngine:
    """The engine, with the robot released in the stance pose and settled for ``plan.n_settle`` steps.

    ``settle_cache``: a :class:`SettleCache` to take the engine and the settled state from (only
    with the default engine factory); the caller then hands the engine back with
    ``settle_cache.release`` instead of closing it.
    """
    if settle_cache is not None and sim_factory is None:
        return settle_cache.start(plan)
    return _settled((sim_factory or make_engine)(plan.config), plan)


def record_gait(sim: SimEngine, plan: TrialPlan, stop_on_fall: bool) -> tuple[Trajectory, str, str, float | None]:
    """Run the command table, sampling every ``plan.sample_steps`` steps and at the end.

    Returns (trajectory, outcome, message, fell_time_s); outcome "ok", "fell"
    or "unstable" (the unstable sample is not recorded).
    """
    cfg = plan.config
    dt = cfg.time_step_s
    fall_h = cfg.fall_height_m if cfg.fall_height_m > 0 else cfg.body_height_m
    if str(getattr(plan.gait.params, "gait", "")) == "crawl":
        fall_h = -math.inf      # a crawl rests on its belly by design: only the tilt criterion applies
    n_gait, every, q_cmd = plan.n_gait, plan.sample_steps, plan.q_cmd
    # per sample: gait time, the engine's values (positions, orientation, velocity, heels:
    # SimEngine.sample_values), yaw (unwrapped), roll, pitch, body height, contacts, forces, body
    # contact; the arrays and the body centre are built at the end
    t_l, vals_l, yaw_l, roll_l, pitch_l, h_l, contact_l, force_l, body_l = ([] for _ in range(9))
    outcome, msg, fell_t = "ok", "", None
    yaw_unwrapped = prev_yaw = None
    terrain = cfg.terrain
    level = terrain.kind == "flat"
    slope = terrain.kind == "slope"
    tilt_max = cfg.fall_tilt_rad
    two_pi, pi = 2 * math.pi, math.pi
    sqrt, isfinite = math.sqrt, math.isfinite
    # orientation relative to the ground plane: conj(tilt) * q
    tx, ty, tz, tw = terrain.tilt_quaternion()
    step, sample = sim.step_joint_targets, sim.sample_values
    k = 0
    while True:
        vals, contact, force, body = sample()
        px, py, pz, ox, oy, oz, ow, lx, ly, lz, bx, by, bz = vals[:13]
        if not isfinite(px + py + pz + ox + oy + oz + ow + bx + by + bz):
            outcome, msg = "unstable", f"NaN state at t = {k * dt:.3f} s"
            break
        speed = sqrt(lx * lx + ly * ly + lz * lz)
        if speed > MAX_SPEED_MPS or pz > MAX_HEIGHT_M:
            outcome, msg = "unstable", f"explosion at t = {k * dt:.3f} s (|v| = {speed:.1f} m/s, z = {pz:.2f} m)"
            break
        yaw, roll, pitch = yaw_roll_pitch((ox, oy, oz, ow))
        if slope:
            _, roll, pitch = yaw_roll_pitch(_quat_mul((-tx, -ty, -tz, tw), (ox, oy, oz, ow)))
        if prev_yaw is None:
            yaw_unwrapped = yaw
        else:
            yaw_unwrapped += (yaw - prev_yaw + pi) % two_pi - pi
        prev_yaw = yaw
        if level:
            h = min(pz, bz)
        else:
            g = terrain.height(np.array([px, bx]), np.array([py, by]))
            h = min(pz - g[0], bz - g[1])
        t_l.append(k * dt)
        vals_l.append(vals)
        yaw_l.append(yaw_unwrapped)
        roll_l.append(roll)
        pitch_l.append(pitch)
        h_l.append(h)
        contact_l.append(contact)
        force_l.append(force)
        body_l.append(body)
        if fell_t is None and (abs(roll) > tilt_max or abs(pitch) > tilt_max or h < fall_h):
            fell_t = k * dt
            if stop_on_fall:
                outcome = "fell"
                msg = (f"fell at t = {fell_t:.2f} s (roll {math.degrees(roll):.0f} deg, pitch "
                       f"{math.degrees(pitch):.0f} deg, body height {h * 100:.1f} cm)")
                break
        if k == n_gait:
            break
        m = min(every, n_gait - k)
        try:
            step(q_cmd[k:k + m])
        except SimError as e:
            outcome, msg = "unstable", str(e)
            break
        k += m
    if outcome == "ok" and fell_t is not None:
        outcome, msg = "fell", f"fell at t = {fell_t:.2f} s"
    if not t_l:
        return Trajectory.empty(), outcome, msg, fell_t
    v = np.array(vals_l, dtype=float)
    base = np.ascontiguousarray(v[:, SAMPLE_VALUES["base_position"]])
    back = v[:, SAMPLE_VALUES["back_coupler_position"]]
    heels = np.ascontiguousarray(v[:, SAMPLE_VALUES["heel_positions"]]).reshape(len(v), 4, 3)
    traj = Trajectory(np.array(t_l), 0.5 * (base + back), np.array(yaw_l),
                      np.array(roll_l), np.array(pitch_l), np.array(h_l),
                      np.array(contact_l, dtype=bool), np.array(force_l, dtype=float), heels,
                      np.array(body_l, dtype=bool), base)
    return traj, outcome, msg, fell_t


def trial_metrics(res: TrialResult, traj: Trajectory, plan: TrialPlan) -> None:
    """Fill ``res``'s metrics (module docstring) from the trajectory; ``res.outcome`` must be set."""
    res.trajectory = traj
    if len(traj) == 0:
        return
    cfg = plan.config
    P = traj.centre_xyz[:, :2]
    T_used = (len(traj) - 1) * res.sample_period_s if res.outcome != "ok" else float(plan.n_gait * cfg.time_step_s)
    T_used = max(T_used, cfg.time_step_s)
    yaw = traj.yaw_rad
    dP = np.diff(P, axis=0)
    fwd = float(np.sum(dP[:, 0] * np.cos(yaw[1:]) + dP[:, 1] * np.sin(yaw[1:])))
    d = P[-1] - P[0]
    res.mean_speed_mps = fwd / T_used
    res.speed_bl_per_s = res.mean_speed_mps / cfg.body_length_m
    res.lateral_drift_m = float(-d[0] * math.sin(yaw[0]) + d[1] * math.cos(yaw[0]))
    res.yaw_rate_radps = float((yaw[-1] - yaw[0]) / T_used)
    lam = float(res.params.get("turn_radius_m", 0.0) or 0.0)
    res.angular_speed_per_turn_radius = abs(res.yaw_rate_radps) / abs(lam) if lam != 0 else float("nan")
    res.roll_max_rad = float(np.max(np.abs(traj.roll_rad)))
    res.pitch_max_rad = float(np.max(np.abs(traj.pitch_rad)))
    res.min_body_height_m = float(np.min(traj.body_height_m))
    both = traj.foot_contact[1:] & traj.foot_contact[:-1]
    heel_step = np.linalg.norm(np.diff(traj.heel_xyz[:, :, :2], axis=0), axis=2)
    res.slip_m = float(np.sum(heel_step[both]))
    res.contact_pattern = traj.foot_contact.copy()
    res.duty_factor_measured = res.contact_pattern.mean(axis=0).tolist()
    res.distance_m = float(np.sum(np.linalg.norm(dP, axis=1))) if len(P) > 1 else 0.0
    res.path_xy = P.copy()
    res.yaw_rad = traj.yaw_rad.copy()
    res.time_s = traj.time_s.copy()
    res.base_xy = traj.base_xyz[:, :2].copy()
    t = cfg.terrain
    res.terrain = t.spec()
    if len(traj) > 1:
        res.slope_progress_m, res.height_gained_m = slope_progress(
            traj.centre_xyz, t.slope_rad if t.kind == "slope" else 0.0, t.uphill_rad)
        res.slope_speed_mps = res.slope_progress_m / T_used
    _measure_and_classify(res, traj, plan)


def _measure_and_classify(res: TrialResult, traj: Trajectory, plan: TrialPlan) -> None:
    """``res.measures``, ``res.support`` and the gait class (module docstring)."""
    from soft_quad_core import gait_class, measures

    lam = float(res.params.get("turn_radius_m", 0.0) or 0.0)
    try:
        res.measures = measures.measure_run(traj.time_s, traj.centre_xyz[:, 0], traj.centre_xyz[:, 1],
                                            traj.yaw_rad, turn_radius_m=lam, yaw_unwrapped=True,
                                            body_length_m=plan.config.body_length_m).to_dict()
    except measures.MeasureError as e:
        res.measures = {"notes": [f"no run measures: {e}"]}
    p = plan.gait.params
    rho, D, f = float(p.stride_radius_m), float(p.duty_cycle), float(p.frequency_hz)
    skip = min(plan.start_blend_s, 0.5 * float(traj.time_s[-1]))
    T = float(traj.time_s[-1])
    frac = (T - skip) / T if T > 0 else 0.0
    slip = res.slip_m * frac if math.isfinite(res.slip_m) else None
    if f > 0 and math.isfinite(f):
        res.support = gait_class.support_measures(traj.time_s, traj.foot_contact, traj.body_on_ground,
                                                  frequency_hz=f, ground_spread_m=2.0 * rho * math.sin(math.pi * D),
                                                  slip_m=slip, skip_s=skip)
    q = {**res.measures, **res.support, "outcome": res.outcome, "fell": res.fell,
         "roll_max_rad": res.roll_max_rad, "pitch_max_rad": res.pitch_max_rad}
    c = gait_class.classify(q)
    res.gait_class, res.gait_class_reasons = c.label, "; ".join(c.reasons)


def run_trial(params, duration_s: float = 10.0, config: SimConfig | None = None,
              stop_on_fall: bool = True, settle_s: float = SETTLE_S,
              start_blend_s: float = START_BLEND_S,
              sim_factory: Callable[[SimConfig], SimEngine] | None = None,
              terrain=None, settle_cache: SettleCache | None = None) -> TrialResult:
    """Run ``params`` (soft_quad_gait.gaits.GaitParams) for ``duration_s`` s; never raises for a bad gait.

    ``start_blend_s``: the gait's first ``start_blend_s`` seconds are cross-faded
    from the stance pose (:func:`blend_from_pose`); 0 = jump straight into the
    gait's t = 0 sample (heels move up to rho sin(pi D) in one step).
    ``sim_factory``: builds the engine from the SimConfig (default
    :func:`soft_quad_sim.engine.make_engine`, i.e. ``config.engine``), e.g. an
    engine with non-default constructor arguments for a study.
    ``terrain``: the ground (a :class:`soft_quad_sim.terrain.Terrain`, a
    mapping of its fields or a spec string such as ``"slope:0.17"``) in place
    of ``config.terrain``; a bad one gives outcome "invalid".
    ``settle_cache``: a :class:`SettleCache` (a process that runs many trials, e.g. a sweep worker):
    settled starts and engines are reused, with the same result; ignored with ``sim_factory``.
    """
    wall0 = time.perf_counter()
    if terrain is not None:
        try:
            config = dataclasses.replace(config if config is not None else SimConfig(), terrain=as_terrain(terrain))
        except (ValueError, TypeError) as e:
            return TrialResult(outcome="invalid", params=_params_dict(params),
                               duration_s=float(duration_s) if _finite(duration_s) else 0.0,
                               message=f"bad terrain: {e}", terrain=str(terrain))
    res = TrialResult(outcome="invalid", params=_params_dict(params),
                      duration_s=float(duration_s) if _finite(duration_s) else 0.0,
                      engine=str(getattr(config if config is not None else SimConfig(), "engine", "")))
    try:
        res.terrain = config.terrain.spec() if config is not None else "flat"
    except Exception:
        res.terrain = "?"
    try:
        plan = plan_trial(params, duration_s, config, settle_s, start_blend_s)
    except TrialRejected as e:
        res.outcome, res.message = e.outcome, str(e)
        res.wall_time_s = time.perf_counter() - wall0
        return res
    res.sample_period_s = plan.sample_steps * plan.config.time_step_s
    cache = settle_cache if sim_factory is None else None
    sim = start_trial(plan, sim_factory, cache)
    try:
        traj, res.outcome, res.message, fell_t = record_gait(sim, plan, stop_on_fall)
        res.sim_time_s = sim.time_s
    except BaseException:
        sim.close()
        raise
    if cache is not None:
        cache.release(plan.config, sim)
    else:
        sim.close()
    res.fell = fell_t is not None and res.outcome != "unstable"
    res.fell_time_s = fell_t
    trial_metrics(res, traj, plan)
    res.wall_time_s = time.perf_counter() - wall0
    return res
