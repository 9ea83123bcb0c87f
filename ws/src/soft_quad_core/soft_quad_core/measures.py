"""Run measures: how fast a run went and how it turned, defined once (ROS-free, numpy).

Every package that reports a speed or a turn rate computes it here: the trial
API (``soft_quad_sim.trial``) from the body centre it samples, the sweep from
the trial's figures, ``soft_quad_analysis`` from a bag's odometry, the main job
and ``scripts/reproduce.sh``. Each measure has one name, used everywhere.

What the paper measures
-----------------------
* **Peak speed.** The abstract and Sec. VI: the prototype "trots at a peak
  speed of 1.24 body lengths per second"; Table VI (Sec. V-C) gives the speeds
  (44.4 cm/s PyBullet, 39.8 cm/s prototype = 1.24 x 0.32 m), estimated from
  front and overhead video ("image projection", ref. [57]).
* **Peak angular speed per turn radius.** Sec. VI: "a peak angular speed of
  1.99 rad per turn radius per second"; Table VII (Sec. V-D) gives it for
  lambda = 40, 50, 60 cm, "estimated using the method described for straight
  motion in Sec. V-C". Its unit is printed "rad/ms"; the values read as
  rad m^-1 s^-1 (|yaw rate| / |lambda|): 2.36 x 0.4^2 = 0.38 m/s,
  1.64 x 0.5^2 = 0.41 m/s, 1.16 x 0.6^2 = 0.42 m/s, i.e. yaw rate x lambda at
  a nearly constant speed, the robot's peak speed.
* **Net speed**, **path-length speed**, **mean yaw rate** and the **achieved
  turn radius** are not in the paper; they are what a user who wants to get
  somewhere needs, and what separates a fast gait from a gait that sways.

Definitions (the choices are ours where the paper is silent)
------------------------------------------------------------
Input: samples (t_i, x_i, y_i, psi_i) of one point of the robot in the
``odom`` frame (x, y horizontal, REP-103/105; psi the yaw, + = left). The
trial API gives the body centre (midpoint of the two couplers); a bag's
``odom`` gives ``base_link`` (the front coupler). Time runs from the first
sample t_0 to the last t_N; T = t_N - t_0.

1. **Cleaning.** Samples are sorted by time; rows with a non-finite value and
   repeated stamps (the first is kept) are dropped. The yaw is unwrapped
   (``numpy.unwrap``) unless given unwrapped. At least two samples are needed.
2. **Window speed.** The speed over a window W starting at t is
   |p(t + W) - p(t)| / W, with p the horizontal position linearly
   interpolated between samples: the speed a camera running at 1/W frames per
   second measures between two consecutive frames. The yaw rate over a window
   is (psi(t + W) - psi(t)) / W likewise.
3. **Where windows start.** On a uniform grid t = t_0 + k h with
   h = W / m, m = max(1, round(W / dt_med)) and dt_med the median sample
   interval: when the samples are uniform and W is a multiple of their
   interval (the trial API's and the sim node's 60 Hz samples with W = 1/30 s
   or 1/60 s), every window starts and ends on a sample and nothing is
   interpolated; irregular samples (a bag with dropped messages, a real robot)
   are resampled linearly onto that grid. Windows overlap (every frame phase of
   the video is tried), so the peak does not depend on when the camera
   started. Across a gap in the samples the interpolated position moves
   uniformly, which can only lower a window speed there; ``max_sample_gap_s``
   is reported so that a user can see one.
4. **Ends.** Only windows that lie entirely inside [t_0, t_N] count: nothing
   is extrapolated or padded. A run shorter than W has no window speed (NaN).
5. **Resolution.** A window shorter than the median sample interval cannot be
   resolved by the data: ``MeasureError`` from the single-measure functions,
   NaN (with the reason in ``notes``) from :func:`measure_run`.
6. **Peak speed** = the largest window speed with W = ``window_s`` (default
   the frame period of a 30 fps video, 1/30 s); the 60 Hz figure
   (W = 1/60 s) is reported beside it. Body lengths per second divide by
   L_M = 0.32 m (Table II). The peak is a finite difference of positions: it
   contains the body's surge and sway within each step, which is what frame
   differences of a video contain. A shorter window gives a higher peak for an
   oscillating body (see the package README for the figures).
7. **Peak yaw rate** = the largest |window yaw rate| over the same windows;
   **peak angular speed per turn radius** = that / |lambda| with lambda the
   commanded turn radius (the columns of Table VII); NaN for a straight gait.
   The mean yaw rate per |lambda| is given beside it, named as such.
8. **Net speed** = the displacement along the initial heading over the run,
   (p_N - p_0) . (cos psi_0, sin psi_0) / T. Negative = it went backwards.
9. **Path-length speed** = the length of the path traced at the window
   period (positions at t_0, t_0 + W, ... and t_N, joined by straight lines)
   / T, i.e. the path a 30 fps video traces. It counts sway and is >= the net
   speed; a fixed tracing period makes it independent of the source's sample
   rate.
10. **Mean yaw rate** = (psi_N - psi_0) / T (unwrapped, + = left).
11. **Achieved turn radius**, signed like the commanded lambda (+ = left):
    the radius of the circular arc from p_0 to p_N whose heading turns by the
    measured Delta psi = psi_N - psi_0: |p_N - p_0| / (2 |sin(Delta psi / 2)|).
    Its small-angle form is (net speed / mean yaw rate); the arc form stays
    exact for a turn of any angle up to half a circle, where the net speed
    along the initial heading falls to zero. Beyond |Delta psi| = pi the chord
    says little, and path length / |Delta psi| is used. None ("straight")
    when |Delta psi| < ``min_turn_yaw_rad`` (10 deg).
12. **Mean forward speed** = sum_k (p_k - p_{k-1}) . (cos psi_k', sin psi_k') / T
    with psi_k' = (psi_{k-1} + psi_k) / 2: the time average of the velocity
    component along the robot's own heading, i.e. what a cmd_vel's
    ``linear.x`` (REP-103, body frame) asks for, of the point whose samples
    are given. Points on the heading's line through that point share it (a
    point ahead of the turn's axle only adds a sideways component); a point
    off that line (the body centre of a robot whose body is bent in a turn)
    differs by yaw rate x its sideways offset, so cmd_vel's is measured at
    ``base_link``. Straight, it is the net speed; negative = backwards. Used
    by the gait map and the closed loop of soft_quad_gait.
13. **Progress up a slope** and **height gained** (:func:`slope_progress`,
    from 3-D positions): the displacement along the unit vector up the
    incline, and the change of world z. On a slope the planar measures above
    see the horizontal projection (cos(slope) of the distance along the
    ground); these two give the distance along the ground and the climb.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from .constants import BODY_LENGTH_M

#: Frame period of a 30 fps video [s]: the default window of the peak measures.
VIDEO_FRAME_PERIOD_S = 1.0 / 30.0
#: The second window every report gives beside the default one [s] (60 Hz).
WINDOW_60HZ_S = 1.0 / 60.0
#: Below this total heading change a run counts as straight (no achieved turn radius).
MIN_TURN_YAW_RAD = math.radians(10.0)

__all__ = [
    "VIDEO_FRAME_PERIOD_S", "WINDOW_60HZ_S", "BODY_LENGTH_M", "MIN_TURN_YAW_RAD",
    "MeasureError", "Trajectory", "trajectory", "window_rates", "peak_speed", "peak_yaw_rate",
    "net_speed", "traced_path_length", "path_length_speed", "mean_yaw_rate", "mean_forward_speed",
    "achieved_turn_radius",
    "per_turn_radius", "RunMeasures", "measure_run", "uphill_unit", "slope_progress",
]


class MeasureError(ValueError):
    """The samples cannot give the requested measure; the message says why."""


@dataclass(frozen=True)
class Trajectory:
    """Cleaned planar samples: t [s] increasing, x, y [m], yaw [rad] unwrapped."""
    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray

    @property
    def duration_s(self) -> float:
        return float(self.t[-1] - self.t[0])

    @property
    def median_dt_s(self) -> float:
        return float(np.median(np.diff(self.t)))

    @property
    def max_gap_s(self) -> float:
        return float(np.max(np.diff(self.t)))

    def __len__(self) -> int:
        return len(self.t)


def trajectory(t, x, y, yaw=None, *, yaw_unwrapped: bool = False) -> Trajectory:
    """Clean samples into a :class:`Trajectory` (definition 1 of the module docstring).

    ``yaw`` may be None (then only the speed measures make sense; yaw = 0).
    ``yaw_unwrapped``: the yaw is already continuous (e.g. the trial API's).
    """
    t = np.asarray(t, dtype=float).ravel()
    x = np.asarray(x, dtype=float).ravel()
    y = np.asarray(y, dtype=float).ravel()
    yw = np.zeros_like(t) if yaw is None else np.asarray(yaw, dtype=float).ravel()
    n = len(t)
    for name, a in (("x", x), ("y", y), ("yaw", yw)):
        if len(a) != n:
            raise MeasureError(f"{name} has {len(a)} samples, t has {n}")
    ok = np.isfinite(t) & np.isfinite(x) & np.isfinite(y) & np.isfinite(yw)
    t, x, y, yw = t[ok], x[ok], y[ok], yw[ok]
    order = np.argsort(t, kind="stable")
    t, x, y, yw = t[order], x[order], y[order], yw[order]
    if len(t):
        keep = np.concatenate([[True], np.diff(t) > 0])
        t, x, y, yw = t[keep], x[keep], y[keep], yw[keep]
    if len(t) < 2:
        raise MeasureError(f"need at least 2 samples with finite values and distinct stamps, got {len(t)}")
    if not yaw_unwrapped:
        yw = np.unwrap(yw)
    return Trajectory(t, x, y, yw)


def _as_traj(traj) -> Trajectory:
    if isinstance(traj, Trajectory):
        return traj
    raise TypeError(f"expected a Trajectory (see measures.trajectory), got {type(traj).__name__}")


def _check_window(window_s) -> float:
    try:
        w = float(window_s)
    except (TypeError, ValueError):
        raise MeasureError(f"window must be a number of seconds, got {window_s!r}") from None
    if not (math.isfinite(w) and w > 0):
        raise MeasureError(f"window must be positive and finite, got {window_s!r}")
    return w


def _grid(traj: Trajectory, h: float) -> np.ndarray:
    """t_0 + k h for k = 0, 1, ... while inside [t_0, t_N] (a last point within 1e-9 h of t_N is t_N)."""
    n = int(math.floor(traj.duration_s / h + 1e-9))
    tg = traj.t[0] + h * np.arange(n + 1)
    tg[-1] = min(tg[-1], traj.t[-1])
    return tg


def window_rates(traj: Trajectory, window_s: float = VIDEO_FRAME_PERIOD_S):
    """All window speeds and yaw rates (definitions 2-5): (t_start, speed [m/s], yaw rate [rad/s]).

    Empty arrays when the run is shorter than the window. Raises MeasureError
    when the window is shorter than the median sample interval.
    """
    traj = _as_traj(traj)
    w = _check_window(window_s)
    dt = traj.median_dt_s
    if w < dt * (1.0 - 1e-6):
        raise MeasureError(f"window {w * 1e3:.2f} ms is shorter than the samples' median interval "
                           f"{dt * 1e3:.2f} ms: the data cannot resolve it")
    m = max(1, int(round(w / dt)))
    h = w / m
    tg = _grid(traj, h)
    if len(tg) <= m:
        return np.zeros(0), np.zeros(0), np.zeros(0)
    xg = np.interp(tg, traj.t, traj.x)
    yg = np.interp(tg, traj.t, traj.y)
    pg = np.interp(tg, traj.t, traj.yaw)
    speed = np.hypot(xg[m:] - xg[:-m], yg[m:] - yg[:-m]) / w
    yaw_rate = (pg[m:] - pg[:-m]) / w
    return tg[:-m], speed, yaw_rate


def peak_speed(traj: Trajectory, window_s: float = VIDEO_FRAME_PERIOD_S) -> float:
    """Largest horizontal window speed [m/s] (definition 6); NaN when the run is shorter than W."""
    _, v, _ = window_rates(traj, window_s)
    return float(v.max()) if len(v) else float("nan")


def peak_yaw_rate(traj: Trajectory, window_s: float = VIDEO_FRAME_PERIOD_S) -> float:
    """Largest |window yaw rate| [rad/s] (definition 7); NaN when the run is shorter than W."""
    _, _, r = window_rates(traj, window_s)
    return float(np.abs(r).max()) if len(r) else float("nan")


def net_speed(traj: Trajectory) -> float:
    """Displacement along the initial heading / duration [m/s] (definition 8)."""
    traj = _as_traj(traj)
    h = (math.cos(traj.yaw[0]), math.sin(traj.yaw[0]))
    d = (traj.x[-1] - traj.x[0]) * h[0] + (traj.y[-1] - traj.y[0]) * h[1]
    return float(d / traj.duration_s)


def traced_path_length(traj: Trajectory, step_s: float = VIDEO_FRAME_PERIOD_S) -> float:
    """Length [m] of the path traced at ``step_s`` (positions at t_0 + k step_s and t_N; definition 9)."""
    traj = _as_traj(traj)
    step = _check_window(step_s)
    tg = _grid(traj, step)
    if tg[-1] < traj.t[-1] - 1e-9 * step:
        tg = np.append(tg, traj.t[-1])
    xg = np.interp(tg, traj.t, traj.x)
    yg = np.interp(tg, traj.t, traj.y)
    return float(np.sum(np.hypot(np.diff(xg), np.diff(yg))))


def path_length_speed(traj: Trajectory, step_s: float = VIDEO_FRAME_PERIOD_S) -> float:
    """Traced path length / duration [m/s] (definition 9)."""
    return traced_path_length(traj, step_s) / _as_traj(traj).duration_s


def mean_yaw_rate(traj: Trajectory) -> float:
    """(psi_N - psi_0) / T [rad/s], + = left (definition 10)."""
    traj = _as_traj(traj)
    return float((traj.yaw[-1] - traj.yaw[0]) / traj.duration_s)


def mean_forward_speed(traj: Trajectory) -> float:
    """Time average of the velocity along the heading [m/s] (definition 12: cmd_vel's linear.x)."""
    traj = _as_traj(traj)
    psi = 0.5 * (traj.yaw[1:] + traj.yaw[:-1])
    d = np.diff(traj.x) * np.cos(psi) + np.diff(traj.y) * np.sin(psi)
    return float(np.sum(d) / traj.duration_s)


def achieved_turn_radius(traj: Trajectory, min_turn_yaw_rad: float = MIN_TURN_YAW_RAD,
                         step_s: float = VIDEO_FRAME_PERIOD_S) -> float | None:
    """Signed radius [m] of the turn the run made (+ = left), None when straight (definition 11)."""
    traj = _as_traj(traj)
    dpsi = float(traj.yaw[-1] - traj.yaw[0])
    if not abs(dpsi) >= min_turn_yaw_rad:
        return None
    if abs(dpsi) <= math.pi:
        chord = math.hypot(traj.x[-1] - traj.x[0], traj.y[-1] - traj.y[0])
        r = chord / (2.0 * abs(math.sin(dpsi / 2.0)))
    else:
        r = traced_path_length(traj, step_s) / abs(dpsi)
    return math.copysign(r, dpsi)


def per_turn_radius(rate_radps: float, turn_radius_m: float | None) -> float:
    """|rate| / |lambda| [rad m^-1 s^-1] (Table VII's unit read as rad/(m s)); NaN for lambda = 0 or None."""
    if turn_radius_m is None:
        return float("nan")
    lam = float(turn_radius_m)
    if not math.isfinite(lam) or lam == 0.0 or not math.isfinite(rate_radps):
        return float("nan")
    return abs(float(rate_radps)) / abs(lam)


@dataclass(frozen=True)
class RunMeasures:
    """Every measure of one run (SI units; NaN = not available, see ``notes``).

    ``turn_radius_achieved_m`` is None for a straight run; the ``*_per_turn_radius``
    figures are NaN when no turn radius was commanded.
    """
    duration_s: float
    samples: int
    sample_interval_s: float          # median
    max_sample_gap_s: float
    window_s: float                   # the peak measures' window W
    body_length_m: float
    peak_speed_mps: float             # over window_s
    peak_speed_bl_per_s: float
    peak_speed_60hz_mps: float        # over 1/60 s
    peak_speed_60hz_bl_per_s: float
    net_speed_mps: float              # along the initial heading
    net_speed_bl_per_s: float
    net_displacement_m: float         # along the initial heading
    path_length_m: float              # traced at window_s
    path_length_speed_mps: float
    yaw_change_rad: float
    mean_yaw_rate_radps: float
    peak_yaw_rate_radps: float        # over window_s, absolute
    peak_yaw_rate_60hz_radps: float
    turn_radius_achieved_m: float | None
    turn_radius_commanded_m: float | None
    peak_angular_speed_per_turn_radius: float        # peak |yaw rate| / |lambda| [rad m^-1 s^-1]
    peak_angular_speed_per_turn_radius_60hz: float
    mean_angular_speed_per_turn_radius: float        # |mean yaw rate| / |lambda|
    notes: tuple = field(default_factory=tuple)

    def to_dict(self) -> dict:
        """Plain-Python dict; non-finite numbers become None, notes a list."""
        out = {}
        for k, v in asdict(self).items():
            if isinstance(v, (np.floating, np.integer)):
                v = v.item()
            if isinstance(v, float) and not math.isfinite(v):
                v = None
            if k == "notes":
                v = list(v)
            out[k] = v
        return out


def _safe(fn, notes: list, what: str, *a):
    try:
        return fn(*a)
    except MeasureError as e:
        notes.append(f"{what}: {e}")
        return float("nan")


def measure_run(t, x, y, yaw, *, turn_radius_m: float | None = 0.0,
                window_s: float = VIDEO_FRAME_PERIOD_S, body_length_m: float = BODY_LENGTH_M,
                yaw_unwrapped: bool = False, min_turn_yaw_rad: float = MIN_TURN_YAW_RAD) -> RunMeasures:
    """All measures of one run from its samples (the module docstring defines each).

    ``turn_radius_m``: the commanded lambda (+ = left; 0 or None = straight).
    Raises MeasureError only for unusable input (fewer than 2 clean samples,
    a bad window or body length); a measure the data cannot resolve is NaN
    and ``notes`` says why.
    """
    w = _check_window(window_s)
    try:
        L = float(body_length_m)
    except (TypeError, ValueError):
        raise MeasureError(f"body length must be a number, got {body_length_m!r}") from None
    if not (math.isfinite(L) and L > 0):
        raise MeasureError(f"body length must be positive and finite, got {body_length_m!r}")
    tr = trajectory(t, x, y, yaw, yaw_unwrapped=yaw_unwrapped)
    T = tr.duration_s
    notes: list[str] = []
    v_pk = _safe(peak_speed, notes, f"peak speed over {w * 1e3:.1f} ms", tr, w)
    v_pk60 = _safe(peak_speed, notes, "peak speed over 1/60 s", tr, WINDOW_60HZ_S)
    r_pk = _safe(peak_yaw_rate, notes, f"peak yaw rate over {w * 1e3:.1f} ms", tr, w)
    r_pk60 = _safe(peak_yaw_rate, notes, "peak yaw rate over 1/60 s", tr, WINDOW_60HZ_S)
    if T < w:
        notes.append(f"run of {T:.3f} s is shorter than the window {w:.3f} s: no peak measures")
    v_net = net_speed(tr)
    length = traced_path_length(tr, w)
    r_mean = mean_yaw_rate(tr)
    lam = None if turn_radius_m is None or float(turn_radius_m) == 0.0 else float(turn_radius_m)
    return RunMeasures(
        duration_s=T, samples=len(tr), sample_interval_s=tr.median_dt_s, max_sample_gap_s=tr.max_gap_s,
        window_s=w, body_length_m=L,
        peak_speed_mps=v_pk, peak_speed_bl_per_s=v_pk / L,
        peak_speed_60hz_mps=v_pk60, peak_speed_60hz_bl_per_s=v_pk60 / L,
        net_speed_mps=v_net, net_speed_bl_per_s=v_net / L, net_displacement_m=v_net * T,
        path_length_m=length, path_length_speed_mps=length / T,
        yaw_change_rad=float(tr.yaw[-1] - tr.yaw[0]), mean_yaw_rate_radps=r_mean,
        peak_yaw_rate_radps=r_pk, peak_yaw_rate_60hz_radps=r_pk60,
        turn_radius_achieved_m=achieved_turn_radius(tr, min_turn_yaw_rad, w),
        turn_radius_commanded_m=lam,
        peak_angular_speed_per_turn_radius=per_turn_radius(r_pk, lam),
        peak_angular_speed_per_turn_radius_60hz=per_turn_radius(r_pk60, lam),
        mean_angular_speed_per_turn_radius=per_turn_radius(r_mean, lam),
        notes=tuple(notes),
    )


def uphill_unit(slope_rad: float, uphill_rad: float) -> np.ndarray:
    """Unit vector up an incline of ``slope_rad`` rising towards the azimuth ``uphill_rad`` (0 = +x)."""
    a, u = float(slope_rad), float(uphill_rad)
    if not (math.isfinite(a) and math.isfinite(u) and 0.0 <= a < math.pi / 2):
        raise MeasureError(f"slope must be finite and in [0, pi/2), got slope {slope_rad!r}, uphill {uphill_rad!r}")
    return np.array([math.cos(a) * math.cos(u), math.cos(a) * math.sin(u), math.sin(a)])


def slope_progress(xyz, slope_rad: float = 0.0, uphill_rad: float = 0.0) -> tuple[float, float]:
    """(progress up the incline [m], height gained [m]) from the first to the last of (N, 3) positions.

    **Progress up the incline** = (p_N - p_0) . u, with u the unit vector up
    the plane (:func:`uphill_unit`): the distance travelled along the slope,
    i.e. the horizontal displacement towards ``uphill_rad`` / cos(slope) for a
    point that keeps its height above the plane; negative = it slid or walked
    downhill. On level ground (slope 0) it is the horizontal displacement
    towards ``uphill_rad``. **Height gained** = z_N - z_0 (world z, up).
    Rows with a non-finite value are dropped; fewer than 2 left: MeasureError.
    """
    p = np.asarray(xyz, dtype=float)
    if p.ndim != 2 or p.shape[1] != 3:
        raise MeasureError(f"positions must be (N, 3), got shape {p.shape}")
    p = p[np.all(np.isfinite(p), axis=1)]
    if len(p) < 2:
        raise MeasureError("need at least 2 finite positions")
    d = p[-1] - p[0]
    return float(d @ uphill_unit(slope_rad, uphill_rad)), float(d[2])
