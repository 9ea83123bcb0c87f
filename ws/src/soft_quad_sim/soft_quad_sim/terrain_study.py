"""Where the simulated robot stops trotting: the best trot against slope angle and roughness. ROS-free.

Used by ``benchmarks/terrain_table.py`` (prints the tables) and
``scripts/reproduce.sh`` (puts them into REPRODUCTION.md). Every case is one
trial of the trial API (:func:`soft_quad_sim.trial.run_trial`) with the
paper's best trot (rho = 6 cm, D = 0.2, x_d = 10 cm, f = 0.8 Hz,
delta_t = 0.42 s) on one terrain (:mod:`soft_quad_sim.terrain`), and for the
slopes also the robot standing with the gait off (:func:`standing_slide`).

Definitions (our choices):

* **slope cases**: ``slope:ANGLE``, uphill along the start heading (+x);
  the speed is the progress up the incline / time (``slope_speed_mps``).
* **rough cases**: ``rough:AMPLITUDE`` (RMS height, correlation length
  10 cm, seed 0: one ground, scaled); the speed is the mean forward speed along the heading
  (``mean_speed_mps``).
* **standing**: the robot released in the trot's stance pose and held there
  (no gait) for 1 s of settling, then 3 s more; the slide is the body
  centre's displacement along the incline in those 3 s (negative = down).
  ``stands`` when it slides less than 5 mm (the friction cone holds it).
* **verdict** of a trot: ``fell`` (the trial's fall criterion, relative to
  the local ground); ``climbs`` / ``trots`` when the speed is at least
  ``MIN_SPEED_MPS`` (0.5 cm/s: 5 cm in 10 s); ``slides back`` when it is
  below -``MIN_SPEED_MPS``; ``stalls`` in between. "Stops trotting" = the
  first case, in increasing order, whose verdict is not climbs / trots.
"""
from __future__ import annotations

import math

import numpy as np

#: slope angles of the table [deg] (the paper's prototype climbed 40 deg, Sec. V-C, Fig. 10A)
SLOPE_DEG = (0.0, 5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 40.0)
#: RMS heights of the rough cases [m]
ROUGH_AMPLITUDE_M = (0.0, 0.005, 0.01, 0.02, 0.03, 0.04, 0.06, 0.08)
#: correlation length of the rough cases [m]
ROUGH_CORRELATION_M = 0.10
#: |speed| below this is "stalls" [m/s]
MIN_SPEED_MPS = 0.005
#: standing: slides less than this in STAND_HOLD_S [m] = "stands"
STAND_SLIDE_M = 0.005
STAND_SETTLE_S = 1.0
STAND_HOLD_S = 3.0
#: the paper's incline (Sec. V-C, Fig. 10A) [deg]
PAPER_SLOPE_DEG = 40.0


def slope_spec(deg: float) -> str:
    return f"slope:{math.radians(deg):.6g}"


def rough_spec(amplitude_m: float) -> str:
    return f"rough:{amplitude_m:g},correlation_m={ROUGH_CORRELATION_M:g}" if amplitude_m > 0 else "flat"


def standing_slide(spec: str, engine: str = "pybullet") -> float:
    """Slide [m] along the ground plane of the robot standing (gait off) in ``STAND_HOLD_S`` after settling."""
    from .config import SimConfig
    from .engine import make_engine

    cfg = SimConfig(engine=engine, terrain=spec)
    dt = cfg.time_step_s
    with make_engine(cfg) as sim:
        sim.step(int(round(STAND_SETTLE_S / dt)))
        c0 = sim.centre_position()
        sim.step(int(round(STAND_HOLD_S / dt)))
        return float((sim.centre_position() - c0) @ cfg.terrain.uphill_unit)


def trot_case(spec: str, engine: str = "pybullet", duration_s: float = 10.0) -> dict:
    """The best trot on ``spec``: outcome, speeds, progress, height gained, slip and belly contact."""
    from soft_quad_gait.gaits import PAPER_BEST_TROT

    from .config import SimConfig
    from .trial import run_trial

    r = run_trial(PAPER_BEST_TROT, duration_s=duration_s, config=SimConfig(engine=engine), terrain=spec)
    body = r.trajectory.body_on_ground
    out = {k: r.to_dict().get(k) for k in ("outcome", "message", "mean_speed_mps", "slope_speed_mps",
                                           "slope_progress_m", "height_gained_m", "slip_m", "fell_time_s",
                                           "min_body_height_m", "pitch_max_rad", "duration_s")}
    out["spec"] = spec
    out["engine"] = engine
    out["body_on_ground_share"] = float(np.mean(body)) if len(body) else None
    return out


def slope_case(deg: float, engine: str = "pybullet", duration_s: float = 10.0) -> dict:
    spec = slope_spec(deg)
    row = trot_case(spec, engine, duration_s)
    row.update(kind="slope", slope_deg=float(deg), stand_slide_m=standing_slide(spec, engine))
    row["speed_mps"] = row["slope_speed_mps"]
    return row


def rough_case(amplitude_m: float, engine: str = "pybullet", duration_s: float = 10.0) -> dict:
    row = trot_case(rough_spec(amplitude_m), engine, duration_s)
    row.update(kind="rough", amplitude_m=float(amplitude_m))
    row["speed_mps"] = row["mean_speed_mps"]
    return row


def verdict(row: dict) -> str:
    if row.get("outcome") == "fell":
        return "fell"
    if row.get("outcome") != "ok":
        return str(row.get("outcome"))
    v = row.get("speed_mps")
    if v is None or not math.isfinite(v):
        return "no speed"
    if v >= MIN_SPEED_MPS:
        return "climbs" if row.get("kind") == "slope" and row.get("slope_deg", 0) > 0 else "trots"
    return "slides back" if v <= -MIN_SPEED_MPS else "stalls"


def stops_at(rows: list[dict], key: str):
    """The first case (value of ``key``, rows in increasing order) whose verdict is not climbs / trots."""
    for r in sorted(rows, key=lambda r: r[key]):
        if verdict(r) not in ("climbs", "trots"):
            return r[key]
    return None


def friction_angle_deg(mu_effective: float) -> float:
    return math.degrees(math.atan(mu_effective))


def _f(v, spec=".1f", scale=1.0):
    return "—" if v is None or (isinstance(v, float) and not math.isfinite(v)) else format(scale * v, spec)


def slope_table(rows: list[dict], mu_effective: float) -> list[str]:
    """Markdown table of the slope cases and the lines under it."""
    rows = sorted(rows, key=lambda r: r["slope_deg"])
    L = ["| slope [deg] | standing, gait off: slide in 3 s [mm] | trot verdict | speed up the incline [cm/s] | "
         "height gained [cm] | heel slip [m] | belly on ground [%] | outcome |",
         "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        stand = r.get("stand_slide_m")
        stand_txt = _f(stand, ".1f", 1000) + (" (stands)" if stand is not None and abs(stand) < STAND_SLIDE_M
                                              else " (slides)")
        L.append(f"| {r['slope_deg']:g} | {stand_txt} | {verdict(r)} | {_f(r.get('speed_mps'), '.2f', 100)} | "
                 f"{_f(r.get('height_gained_m'), '.1f', 100)} | {_f(r.get('slip_m'), '.2f')} | "
                 f"{_f(r.get('body_on_ground_share'), '.0f', 100)} | {r.get('outcome')} |")
    stop = stops_at(rows, "slope_deg")
    stands = [r["slope_deg"] for r in rows if r.get("stand_slide_m") is not None
              and abs(r["stand_slide_m"]) < STAND_SLIDE_M]
    L += ["", f"Friction angle atan(mu_eff) = atan({mu_effective:.3f}) = {friction_angle_deg(mu_effective):.1f} deg. "
          f"Standing with the gait off, the robot holds up to {max(stands) if stands else '—'} deg of the angles "
          f"measured. The best trot stops climbing at {stop if stop is not None else '> ' + str(rows[-1]['slope_deg'])}"
          f" deg; the paper's prototype trotted up {PAPER_SLOPE_DEG:g} deg (Sec. V-C, Fig. 10A)."]
    return L


def rough_table(rows: list[dict]) -> list[str]:
    rows = sorted(rows, key=lambda r: r["amplitude_m"])
    L = ["| RMS height [cm] | verdict | forward speed [cm/s] | height gained [cm] | heel slip [m] | "
         "belly on ground [%] | lowest body height above ground [cm] | outcome |",
         "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        L.append(f"| {100 * r['amplitude_m']:g} | {verdict(r)} | {_f(r.get('speed_mps'), '.2f', 100)} | "
                 f"{_f(r.get('height_gained_m'), '.1f', 100)} | "
                 f"{_f(r.get('slip_m'), '.2f')} | {_f(r.get('body_on_ground_share'), '.0f', 100)} | "
                 f"{_f(r.get('min_body_height_m'), '.1f', 100)} | {r.get('outcome')} |")
    stop = stops_at(rows, "amplitude_m")
    L += ["", f"Heightfield: correlation length {100 * ROUGH_CORRELATION_M:g} cm, grid 2 cm, one ground (seed 0) "
          "scaled to each amplitude, so the speeds also carry the slopes of that one ground. *fell* is the "
          "trial's criterion: a tilt above 60 deg from the ground plane, or a coupler centre less than the body "
          "height (4 cm) above the ground under it (the belly column says whether the body touched). The best trot "
          + (f"stops trotting at {100 * stop:g} cm RMS." if stop is not None
             else f"trots at every amplitude measured (up to {100 * rows[-1]['amplitude_m']:g} cm RMS).")]
    return L


def render_gif(spec: str, path, engine: str = "pybullet", duration_s: float = 6.0, fps: float = 10.0,
               width: int = 240, height: int = 180) -> int:
    """A headless GIF of the best trot on ``spec`` (the trial protocol: settle 1 s, blend 0.5 s); returns frames."""
    import imageio.v2 as imageio

    from soft_quad_gait.gaits import PAPER_BEST_TROT

    from .config import SimConfig
    from .replay import gif_frame_ms
    from .trial import plan_trial, start_trial

    cfg = SimConfig(engine=engine, terrain=spec)
    plan = plan_trial(PAPER_BEST_TROT, duration_s, cfg, 1.0, 0.5)
    sim = start_trial(plan)
    every = max(1, int(round(1.0 / fps / cfg.time_step_s)))
    n = 0
    try:
        with imageio.get_writer(str(path), mode="I", duration=gif_frame_ms(fps), loop=0) as w:
            for k in range(0, plan.n_gait, every):
                w.append_data(sim.render_rgb(width, height))
                n += 1
                sim.step_joint_targets(plan.q_cmd[k:k + every])
    finally:
        sim.close()
    return n
