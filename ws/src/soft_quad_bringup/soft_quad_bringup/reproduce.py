"""Reproduce the paper's experiments in simulation and write REPRODUCTION.md.

What is run (all in the simulated robot of ``soft_quad_sim`` through its trial
API, in the PyBullet engine or with ``--engine mujoco`` in the MuJoCo one,
headless, in parallel worker processes):

Every speed and turn rate is a measure of ``soft_quad_core.measures`` on the
trial's body centre (the trial API's ``TrialResult`` fields of the same names),
put beside the paper's figure that is the same measure:

* **Table VI** — straight trot at the paper's best gait (rho = 6 cm, D = 0.2,
  x_d = 10 cm, f = 0.8 Hz, delta_t = 0.42 s): the **peak speed** over a 1/30 s
  window (a 30 fps video's frame period; Table VI is a peak speed, Sec. VI)
  beside the paper's, the 1/60 s peak beside it; the net speed along the
  initial heading and the path-length speed on rows of their own.
* **Table VII** — turns at lambda = 40, 50, 60 cm, right and left (the paper's
  Fig. 11 strides: rho_I = 4 cm, eq. 24 with d = 8 cm, eq. 25 for the body
  bend): the **peak angular speed per turn radius** (peak |yaw rate| over
  1/30 s / |lambda|) beside the paper's; the mean yaw rate per turn radius
  and the achieved turn radius beside it, named as such.
* **Tables VIII-X** — energy of the optimised trot (Trotting_1) and the
  non-optimised flat-ground trots (Trotting_2..5: D = 0.15, 0.25; f = 0.9,
  0.7 Hz) against crawling (``soft_quad_gait.gaits.crawl_params``: eqs. 18-19,
  the crawl posture) at omega_d in {0, pi/2, pi} and f in {0.5, 0.75, 1.0} Hz,
  over the paper's fixed distance of 3.0 m. Each gait is run until its body
  centre has covered 3.0 m along its initial heading (at most
  ``--max-distance-time-s``); the time it took is measured, not extrapolated.
  The paper measured the energy on the prototype; here it is the pneumatic
  supply model of ``soft_quad_pneumatics`` driven by the gait's commanded
  curve parameters (eq. 26, gauge supply pressure x flow at ANR): the energy
  to inflate the robot plus the gait's periodic mean power x that time. The
  energy saving is eq. (27).
* **Trotting_6 [SL], Trotting_7 [IR]** (Tables VIII, X): the best trot on the
  paper's 40 deg incline (Sec. V-C, Fig. 10A) and on a 5 deg one, run until
  it has covered 3.0 m up the incline, and on irregular ground, a rough
  heightfield of 1 cm RMS height (correlation length 10 cm; the paper's sand,
  pebbles and grass are not specified further), 3.0 m along its heading;
  energy as above over that time.
* **Terrain tables**: the best trot against slope angle (0-40 deg, and the
  robot standing with the gait off) and against roughness (0-8 cm RMS),
  :mod:`soft_quad_sim.terrain_study` (``benchmarks/terrain_table.py`` prints
  the same tables).

``--quick`` runs shorter trials and fewer cases (a pipeline check); its
numbers are not for comparison, so it writes ``runs/reproduce-quick.md`` by
default and never the committed ``REPRODUCTION.md`` unless ``--out`` names
it.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from pathlib import Path

from soft_quad_core import constants as C

FIXED_DISTANCE_M = 3.0  # Sec. V-F

TABLE_VI = {"pybullet_cm_s": 100.0 * C.SPEED_PYBULLET_MPS, "prototype_cm_s": 100.0 * C.SPEED_PROTOTYPE_MPS}
# Table VII: angular speed per turn radius; the paper's unit reads "rad/ms";
# the values equal |yaw rate| / lambda in rad m^-1 s^-1 (see soft_quad_sim.trial)
TABLE_VII = {
    ("right", 40): (2.36, 1.99), ("right", 50): (1.64, 1.40), ("right", 60): (1.16, 1.02),
    ("left", 40): (2.27, 1.92), ("left", 50): (1.57, 1.36), ("left", 60): (1.11, 0.99),
}
# Table VIII: energy [kJ] of trots over 3 m on the prototype
TABLE_VIII = [
    ("Trotting_1 [O]", 0.8, 0.20, 2.14), ("Trotting_2 [NO]", 0.8, 0.15, 2.23),
    ("Trotting_3 [NO]", 0.8, 0.25, 2.19), ("Trotting_4 [NO]", 0.9, 0.20, 2.49),
    ("Trotting_5 [NO]", 0.7, 0.20, 2.57),
]
TABLE_VIII_TERRAIN = [("Trotting_6 [SL]", 2.89), ("Trotting_7 [IR]", 2.73)]
#: the terrain rows: (Table VIII name, our label, terrain spec); see the module docstring
TERRAIN_ROWS = [
    ("Trotting_6 [SL]", "40 deg incline (the paper's)", f"slope:{math.radians(40.0):.6g}"),
    ("Trotting_6 [SL]", "5 deg incline", f"slope:{math.radians(5.0):.6g}"),
    ("Trotting_7 [IR]", "rough, 1 cm RMS", "rough:0.01,correlation_m=0.1"),
]
# Table IX: energy [kJ] of crawls over 3 m on the prototype, (f, omega_d) -> kJ
TABLE_IX = {
    (0.50, 0.0): 3.89, (0.50, math.pi / 2): 4.40, (0.50, math.pi): 5.70,
    (0.75, 0.0): 3.46, (0.75, math.pi / 2): 3.80, (0.75, math.pi): 4.75,
    (1.00, 0.0): 3.85, (1.00, math.pi / 2): 4.34, (1.00, math.pi): 5.47,
}
OMEGA_LABEL = {0.0: "0", math.pi / 2: "pi/2", math.pi: "pi"}
ENGINE_LABEL = {"pybullet": "PyBullet", "mujoco": "MuJoCo"}


def time_to_distance(time_s, xy, yaw0: float, distance_m: float):
    """(first time [s] the point has covered ``distance_m`` along the initial heading, or None;
    the largest distance it covered along it [m])."""
    import numpy as np

    xy = np.asarray(xy, float)
    if len(xy) < 2:
        return None, 0.0
    d = (xy[:, 0] - xy[0, 0]) * math.cos(yaw0) + (xy[:, 1] - xy[0, 1]) * math.sin(yaw0)
    hit = np.nonzero(d >= distance_m)[0]
    if not len(hit):
        return None, float(d.max())
    i = int(hit[0])
    t = np.asarray(time_s, float)
    # linear between the two samples around the crossing
    t_hit = t[i] if i == 0 else t[i - 1] + (t[i] - t[i - 1]) * (distance_m - d[i - 1]) / (d[i] - d[i - 1])
    return float(t_hit), float(d.max())


def _job(kind: str, key, params_dict: dict, duration_s: float, energy_s: float, engine: str = "pybullet",
         distance_m: float = 0.0, max_distance_time_s: float = 0.0, terrain: str = "flat") -> dict:
    """One experiment in a worker process: a trial in ``engine`` on ``terrain``; for energy rows the supply
    model and, with ``distance_m`` > 0, a run until the body centre has covered it (at most
    ``max_distance_time_s``); the terrain tables' cases (kind "slope" / "rough") through
    soft_quad_sim.terrain_study."""
    from soft_quad_gait.gaits import Gait, GaitError, GaitParams
    from soft_quad_sim.config import SimConfig
    from soft_quad_sim.trial import run_trial

    t0 = time.monotonic()
    if kind in ("slope", "rough"):
        from soft_quad_sim import terrain_study as TS
        case = TS.slope_case(key, engine, duration_s) if kind == "slope" else TS.rough_case(key, engine, duration_s)
        return {"kind": kind, "key": key, "params": params_dict, "trial": case, "wall_s": time.monotonic() - t0}
    params = GaitParams.from_dict(params_dict)
    res = run_trial(params, duration_s=duration_s, config=SimConfig(engine=engine), terrain=terrain)
    out = {"kind": kind, "key": key, "params": params_dict, "trial": res.to_dict(),
           "wall_s": None}
    if kind in ("energy", "terrain_energy"):
        from soft_quad_pneumatics.energy import gait_energy
        try:
            gait = Gait(params)
            periodic = gait_energy(gait, duration_s=energy_s, include_fill=False)
            with_fill = gait_energy(gait, duration_s=energy_s, include_fill=True)
            out["energy"] = {"mean_power_w": periodic["mean_power_w"],
                             "fill_energy_j": with_fill["energy_j"] - periodic["energy_j"],
                             "window_s": energy_s}
        except GaitError as err:
            out["energy"] = {"error": str(err)}
        if distance_m > 0:
            out["distance"] = _cover(params, res, distance_m, max_distance_time_s, engine, terrain)
    out["wall_s"] = time.monotonic() - t0
    return out


def _cover(params, res, distance_m: float, max_time_s: float, engine: str, terrain: str = "flat") -> dict:
    """Run the gait until its body centre covers ``distance_m`` along the initial heading (module docstring);
    on a slope ``distance_m`` up the incline, i.e. distance_m x cos(slope) horizontally."""
    from soft_quad_sim.config import SimConfig
    from soft_quad_sim.terrain import parse_spec
    from soft_quad_sim.trial import run_trial

    t = parse_spec(terrain)
    along_m = distance_m
    if t.kind == "slope":
        distance_m = distance_m * math.cos(t.slope_rad)
    out = {"distance_m": along_m, "max_time_s": max_time_s, "time_s": None, "covered_m": None,
           "run_s": None, "outcome": res.outcome}
    if res.outcome != "ok" or len(res.time_s) < 2:
        out["why"] = f"the {res.duration_s:g} s trial ended {res.outcome}"
        return out
    t_hit, covered = time_to_distance(res.time_s, res.path_xy, float(res.yaw_rad[0]), distance_m)
    run_s = res.duration_s
    v = res.net_speed_mps
    if t_hit is None and v > 0:
        run_s = min(max_time_s, 1.3 * distance_m / v + 2.0)
        long = run_trial(params, duration_s=run_s, config=SimConfig(engine=engine), terrain=terrain)
        out["outcome"] = long.outcome
        if long.outcome == "ok" or len(long.time_s) > 1:
            t_hit, covered = time_to_distance(long.time_s, long.path_xy, float(long.yaw_rad[0]), distance_m)
        if t_hit is None and long.outcome == "ok" and run_s < max_time_s:
            run_s = max_time_s     # slower than its first 10 s: one more try, at the cap
            long = run_trial(params, duration_s=run_s, config=SimConfig(engine=engine), terrain=terrain)
            out["outcome"] = long.outcome
            t_hit, covered = time_to_distance(long.time_s, long.path_xy, float(long.yaw_rad[0]), distance_m)
    out.update(time_s=t_hit, covered_m=covered, run_s=run_s)
    if t_hit is None:
        out["why"] = (f"net speed {100 * v:+.2f} cm/s in the first {res.duration_s:g} s: it does not advance"
                      if not v > 0 else f"covered at most {covered:.2f} m in {run_s:.0f} s ({out['outcome']})")
    return out


def plan(quick: bool):
    from soft_quad_gait.gaits import PAPER_BEST_TROT as best
    from soft_quad_gait.gaits import crawl_params

    jobs = [("speed", "best", best)]
    radii = (40,) if quick else (40, 50, 60)
    for side in ("right", "left"):
        for r in radii:
            lam = r / 100.0 * (1 if side == "left" else -1)
            # Fig. 11: rho_I = 4 cm, rho_O = 6 cm at 40 cm, i.e. eq. (24) with d = 8 cm
            jobs.append(("turn", (side, r), replace(best, turn_radius_m=lam, stride_radius_m=0.04,
                                                    heel_offset_m=0.08)))
    trots = TABLE_VIII[:2] if quick else TABLE_VIII
    for name, f, d, _kj in trots:
        jobs.append(("energy", name, replace(best, frequency_hz=f, duty_cycle=d)))
    crawl_keys = [(0.75, 0.0), (0.75, math.pi)] if quick else list(TABLE_IX)
    for f, w in crawl_keys:
        jobs.append(("energy", ("crawl", f, w), crawl_params(w, f)))
    from soft_quad_sim import terrain_study as TS
    for i in range(1, len(TERRAIN_ROWS)) if quick else range(len(TERRAIN_ROWS)):
        jobs.append(("terrain_energy", i, best))
    for deg in ((0.0, 40.0) if quick else TS.SLOPE_DEG):
        jobs.append(("slope", deg, best))
    for amp in ((0.01,) if quick else TS.ROUGH_AMPLITUDE_M):
        jobs.append(("rough", amp, best))
    return jobs


def job_terrain(kind: str, key) -> str:
    """The terrain spec a job's trial runs on (the terrain tables' cases choose theirs in terrain_study)."""
    return TERRAIN_ROWS[key][2] if kind == "terrain_energy" else "flat"


def _energy_3m_kj(row: dict) -> float | None:
    """Energy for the paper's fixed 3.0 m [kJ]: inflating the robot from vented, plus the gait's
    periodic mean power x the measured time the body centre took to cover 3.0 m. None when the
    run did not cover it (``row["distance"]["why"]`` says why)."""
    e = row.get("energy") or {}
    p = e.get("mean_power_w")
    t = (row.get("distance") or {}).get("time_s")
    if p is None or t is None:
        return None
    return (e.get("fill_energy_j", 0.0) + p * t) / 1000.0


def _cm(v, spec=".1f"):
    return _fmt(None if v is None else 100.0 * v, spec)


def _fmt(v, spec=".2f"):
    return "—" if v is None or (isinstance(v, float) and not math.isfinite(v)) else format(v, spec)


def _x100(v):
    return None if v is None else 100.0 * v


def _pct_err(ours, paper):
    if ours is None or not math.isfinite(ours):
        return None
    return 100.0 * (ours - paper) / paper


def write_report(rows: list[dict], path: Path, quick: bool, duration_s: float, wall_s: float,
                 engine: str = "pybullet") -> str:
    by = {(r["kind"], r["key"] if not isinstance(r["key"], list) else tuple(r["key"])): r for r in rows}
    L = ["# Reproduction of the paper's experiments in simulation", ""]
    flags = (" --quick" if quick else "") + ("" if engine == "pybullet" else f" --engine {engine}")
    L += [f"Generated by `scripts/reproduce.sh{flags}` "
          f"({len(rows)} runs, trials of {duration_s:g} s sim time, {wall_s:.0f} s wall time). "
          "Paper: *Efficient Trotting of Soft Robotic Quadrupeds*, Tables VI-X. "
          f"Every number of ours comes from `soft_quad_sim.trial.run_trial` ({ENGINE_LABEL[engine]}) and, "
          "for energy, "
          "`soft_quad_pneumatics.energy.gait_energy` (the supply model); see "
          "`ws/src/soft_quad_bringup/soft_quad_bringup/reproduce.py`.", ""]
    if quick:
        L += ["**Quick mode**: short trials and a subset of cases, to check the pipeline; "
              "do not compare these numbers with the paper.", ""]

    # Table VI
    best = by.get(("speed", "best"))
    P6 = TABLE_VI["pybullet_cm_s"]
    L += ["## Table VI — straight trot speed", "",
          "The paper's Table VI is a **peak speed** (abstract and Sec. VI: \"trots at a peak speed of 1.24 "
          "body lengths per second\"), estimated from video frames (Sec. V-C). Ours: the largest body-centre "
          "speed over a 1/30 s window (a 30 fps video's frame period) and over 1/60 s; the net speed (along "
          "the initial heading over the whole run) and the path-length speed are not in the paper and stand "
          "on rows of their own (`soft_quad_core.measures`).", "",
          "| measure | ours [cm/s] | ours [BL/s] | paper PyBullet [cm/s] | paper prototype [cm/s] |",
          "|---|---|---|---|---|"]
    if best:
        t = best["trial"]
        L += [f"| peak speed, 1/30 s window | {_cm(t.get('peak_speed_mps'))} | "
              f"{_fmt(t.get('peak_speed_bl_per_s'))} | {P6:.1f} ({P6 / 100 / C.BODY_LENGTH_M:.2f} BL/s) | "
              f"{TABLE_VI['prototype_cm_s']:.1f} ({C.SPEED_PROTOTYPE_BL_PER_S} BL/s) |",
              f"| peak speed, 1/60 s window | {_cm(t.get('peak_speed_60hz_mps'))} | "
              f"{_fmt(t.get('peak_speed_60hz_bl_per_s'))} | | |",
              f"| net speed, along the initial heading | {_cm(t.get('net_speed_mps'), '.2f')} | "
              f"{_fmt(t.get('net_speed_bl_per_s'))} | not in the paper | |",
              f"| path-length speed (path traced at 1/30 s) | {_cm(t.get('path_length_speed_mps'))} | | "
              "not in the paper | |", "",
              f"Outcome {t.get('outcome')}, gait class `{t.get('gait_class') or '-'}`. Peak speed against the "
              f"paper's PyBullet model: {_fmt(_pct_err(_x100(t.get('peak_speed_mps')), P6), '+.1f')} %.", ""]

    # Table VII
    L += ["## Table VII — turning: peak angular speed per turn radius [rad m^-1 s^-1]", "",
          "The paper's Table VII is a **peak angular speed per turn radius** (Sec. VI: \"a peak angular speed "
          "of 1.99 rad per turn radius per second\"), estimated like Table VI from video; its values fall like "
          "1/lambda^2 at a nearly constant speed (2.36 x 0.4^2 = 0.38 m/s), i.e. |yaw rate| / |lambda| with the "
          "unit read as rad m^-1 s^-1. Ours: the peak |yaw rate| over a 1/30 s window / |lambda| beside it; the "
          "mean yaw rate per turn radius and the achieved turn radius (net speed / mean yaw rate, arc form) "
          "are not in the paper.", "",
          "| direction | lambda [cm] | ours: peak / lambda | paper PyBullet | paper prototype | "
          "ours: mean yaw rate / lambda | mean yaw rate [rad/s] | achieved radius [cm] | net speed [cm/s] | "
          "outcome |", "|---|---|---|---|---|---|---|---|---|---|"]
    for (side, r), (pp, pr) in TABLE_VII.items():
        row = by.get(("turn", (side, r)))
        if row is None:
            continue
        t = row["trial"]
        rad = t.get("turn_radius_achieved_m")
        L.append(f"| {side} | {r} | {_fmt(t.get('peak_angular_speed_per_turn_radius'))} | {pp} | {pr} | "
                 f"{_fmt(t.get('mean_angular_speed_per_turn_radius'), '.3f')} | "
                 f"{_fmt(t.get('mean_yaw_rate_radps'), '+.3f')} | "
                 f"{'straight' if rad is None else _cm(rad, '+.0f')} | {_cm(t.get('net_speed_mps'), '.2f')} | "
                 f"{t.get('outcome')} |")
    L.append("")

    # Tables VIII-X
    L += [f"## Tables VIII-IX — energy over {FIXED_DISTANCE_M:g} m [kJ]", "",
          f"Each gait ran until its body centre had covered {FIXED_DISTANCE_M:g} m along its initial heading "
          "(*time*, measured); energy = inflating the robot from vented + the gait's periodic mean power "
          "(supply model) x that time.", "",
          "| gait | f [Hz] | D | omega_d | net speed [cm/s] | peak speed [cm/s] | time for 3 m [s] | "
          "mean power [W] | ours [kJ] | paper (prototype) [kJ] |",
          "|---|---|---|---|---|---|---|---|---|---|"]
    trot_e, crawl_e, why = {}, {}, []

    def energy_row(label, f, d, w, row, kj):
        e = _energy_3m_kj(row)
        t = row["trial"]
        dist = row.get("distance") or {}
        if e is None:
            r10 = t.get("mean_yaw_rate_radps")
            veer = ("" if r10 is None or t.get("outcome") != "ok" or t.get("terrain", "flat") != "flat" else
                    f", measured along its initial heading; over the first {t.get('duration_s') or 0:g} s its "
                    f"heading turned at {math.degrees(r10):+.1f} deg/s and it drifted "
                    f"{_cm(t.get('lateral_drift_m'), '+.0f')} cm sideways")
            why.append(f"- {label} (f = {f} Hz{'' if w is None else ', omega_d = ' + OMEGA_LABEL[w]}): "
                       f"{dist.get('why', 'not run to 3 m')}{veer}")
        L.append(f"| {label} | {f} | {d} | {'—' if w is None else OMEGA_LABEL[w]} | "
                 f"{_cm(t.get('net_speed_mps'), '.2f')} | {_cm(t.get('peak_speed_mps'))} | "
                 f"{_fmt(dist.get('time_s'), '.0f')} | {_fmt((row.get('energy') or {}).get('mean_power_w'))} | "
                 f"{_fmt(e)} | {kj} |")
        return e

    for name, f, d, kj in TABLE_VIII:
        row = by.get(("energy", name))
        if row is not None:
            trot_e[name] = energy_row(name, f, d, None, row, kj)
    paper_terrain = dict(TABLE_VIII_TERRAIN)
    terrain_e = {}
    for i, (name, label, _spec) in enumerate(TERRAIN_ROWS):
        row = by.get(("terrain_energy", i))
        if row is not None:
            terrain_e[f"{name}, {label}"] = (name, energy_row(f"{name}, {label}", 0.8, 0.2, None, row,
                                                              paper_terrain[name]))
    for (f, w), kj in TABLE_IX.items():
        row = by.get(("energy", ("crawl", f, w)))
        if row is not None:
            crawl_e[(f, w)] = energy_row("crawl", f, "—", w, row, kj)
    L += ["", "Net and peak speed: the first 10 s (as Table VI). D of a crawl: the crawl's stance is 3/4 of "
          "the cycle (`soft_quad_gait.gaits`, item 5); omega_d of a trot: none.", ""]
    if terrain_e:
        L += ["The terrain rows: on an incline 3.0 m up it (the net speed is horizontal, along the heading); "
              "their power is the flat-ground one, since the supply model is driven by the commanded curves, "
              "which do not depend on the ground: the terrain changes the energy only through the time.", ""]
    if why:
        L += [f"Runs that did not cover {FIXED_DISTANCE_M:g} m (— in *ours*):", ""] + why + [""]
        L += crawl_veer_note([w for (_f, w), e in crawl_e.items() if e is None])
    else:
        L += [f"Every run covered {FIXED_DISTANCE_M:g} m.", ""]
    L += ["", "## Table X — energy saving of trotting against crawling, eq. (27) [%]", "",
          "| trot | crawl f [Hz] | crawl omega_d | ours | paper |", "|---|---|---|---|---|"]
    from soft_quad_pneumatics.energy import energy_saving_percent
    paper_kj = {n: k for n, _f, _d, k in TABLE_VIII}
    paper_kj.update(paper_terrain)
    rows_x = [(name, name, ke) for name, ke in trot_e.items()] + [(lab, n, ke) for lab, (n, ke) in terrain_e.items()]
    for label, name, ke in rows_x:
        for (f, w), ce in crawl_e.items():
            ours = None if (ke is None or ce is None) else energy_saving_percent(ce * 1000, ke * 1000)
            paper = energy_saving_percent(TABLE_IX[(f, w)], paper_kj[name])
            L.append(f"| {label} | {f} | {OMEGA_LABEL[w]} | {_fmt(ours, '.1f')} | {paper:.1f} |")
    if terrain_e:
        L += ["", "The terrain trots are compared with the crawls on flat ground, as in the paper's Table X."]
    L += terrain_tables(rows)
    L += ["", "## Where and why we differ", ""]
    L += differences(by, trot_e, crawl_e)
    L += terrain_differences(rows)
    text = "\n".join(L) + "\n"
    path.write_text(text)
    return text


def crawl_veer_note(omegas_missing) -> list[str]:
    """Why a crawl at 0 < omega_d < pi that did not cover the fixed distance veered: a paragraph (and a blank
    line) if ``omegas_missing`` (the omega_d of the crawls without an energy) has such a crawl, else []."""
    if not any(0.0 < w < math.pi for w in omegas_missing):
        return []
    return [
        "Why the crawls at omega_d = pi/2 veer: their footfall pattern is not its own mirror image. FL+BR's "
        "swing follows FR+BL's at once, FR+BL's follows FL+BR's after half a cycle with all four limbs down; "
        "mirrored left-right that is the crawl of 3 pi/2, not a time shift of the crawl of pi/2 (the patterns "
        "of 0 and pi are their own mirror images), so no symmetry keeps the crawl straight. The heading rate "
        "is a bias of that pattern, not a straight crawl that is unstable in yaw: the mirrored crawl turns the "
        "other way, a 1e-3 rad turn of the start pose does not change the rate, a 1/300 s time step keeps its "
        "sign, and the MuJoCo engine turns the same way. Most of the heading change comes in the half cycle "
        "after FR+BL land as FL+BR lift off, with no four-limb stance between: the robot rears and rolls on "
        "one diagonal pair, a heel loses the floor, the swinging ones strike it and heels slide; its body does "
        "not touch the floor. The figures: `benchmarks/crawl_yaw.py`, `ws/src/soft_quad_gait/README.md` (\"Why the "
        "crawls at pi/2 veer\"). The fixed distance is measured along the initial heading, which a circling "
        "gait leaves; the paper does not say how its crawls kept their heading, and steering them would make "
        "them another gait, so these rows stay without an energy.", ""]


def differences(by: dict, trot_e: dict, crawl_e: dict) -> list[str]:
    """The 'Where and why we differ' bullets, each from the measured figures of this run."""
    from soft_quad_gait.gaits import PAPER_BEST_TROT as b

    L = []
    chord = 2 * b.stride_radius_m * math.sin(math.pi * b.duty_cycle)
    best = (by.get(("speed", "best")) or {}).get("trial") or {}
    pk, net, pk60 = best.get("peak_speed_mps"), best.get("net_speed_mps"), best.get("peak_speed_60hz_mps")
    if pk is not None and net is not None:
        P6 = TABLE_VI["pybullet_cm_s"]
        L.append(
            f"- **Speed (Table VI).** Peak speed, the paper's measure: ours {100 * pk:.1f} cm/s over a 1/30 s "
            f"window ({1e4 * pk / P6:.0f} % of the paper's PyBullet {P6:.1f} cm/s, "
            f"{1e4 * pk / TABLE_VI['prototype_cm_s']:.0f} % of the prototype's 39.8 cm/s)"
            + ("" if pk60 is None else f", {100 * pk60:.1f} cm/s over 1/60 s") + ". "
            "A peak over a short window contains the body's surge and sway within each step, so it depends on "
            "the window (the shorter, the higher) and says little about getting somewhere. The net speed along "
            f"the initial heading is {100 * net:.1f} cm/s: heels that do not slip advance the body by about "
            f"one stance chord s = 2 rho sin(pi D) = {100 * chord:.1f} cm per cycle, s f = "
            f"{100 * chord * b.frequency_hz:.1f} cm/s. The paper gives no net speed to compare it with. We do "
            "not tune the model to any of these numbers (`ws/src/soft_quad_sim/README.md`).")
    turns = [(k[1], r["trial"]) for k, r in by.items() if k[0] == "turn"]
    if turns:
        ratios, radii, pm = [], [], []
        for (side, lam_cm), t in turns:
            a, m = t.get("peak_angular_speed_per_turn_radius"), t.get("mean_angular_speed_per_turn_radius")
            if a is not None and m and t.get("turn_radius_achieved_m") is not None:
                pm.append(a / m)
            pp = TABLE_VII.get((side, lam_cm), (None,))[0]
            v = t.get("peak_angular_speed_per_turn_radius")
            if v is not None and pp:
                ratios.append(v / pp)
            rad = t.get("turn_radius_achieved_m")
            radii.append("straight" if rad is None else f"{abs(rad) * 100:.0f}")
        L.append(
            "- **Turning (Table VII).** Peak angular speed per turn radius, the paper's measure: ours is "
            + (f"{100 * min(ratios):.0f}-{100 * max(ratios):.0f} % of the paper's PyBullet figures. " if ratios
               else "not measured. ")
            + "The peak |yaw rate| over 1/30 s is the body's yaw oscillation within each step"
            + (f" ({min(pm):.0f}-{max(pm):.0f} times the mean yaw rate in the runs that turned by more "
               "than 10 deg)" if pm else "")
            + "; the mean yaw rate per turn radius (beside it) is what the turn achieves, and the achieved radii "
            f"({', '.join(radii)} cm for the commanded {', '.join(str(k[1]) for k, _ in turns)} cm) show how "
            "far the paper's eqs. (24)-(25) turns are from the radius asked for in this model.")
    got = [e for e in list(trot_e.values()) + list(crawl_e.values()) if e is not None]
    missing = [k for k, e in list(trot_e.items()) + list(crawl_e.items()) if e is None]
    if trot_e or crawl_e:
        L.append(
            "- **Energy (Tables VIII-X).** The paper measured supply pressure and flow on the prototype. Ours is "
            "the supply model (first-order regulators, PMA volumes from their lengths, filling flow at ANR, "
            "eq. 26 with gauge pressure) driven by the commanded curve parameters, over the measured time each "
            f"gait took to cover {FIXED_DISTANCE_M:g} m: the energy is that time x a mean power of the paper's "
            "order (its 2.14 kJ over 3 m at 39.8 cm/s is ~285 W), so a gait that is slower in the model than "
            "on the prototype costs more energy per 3 m, and eq. (27)'s savings follow from the times. "
            + (f"{len(got)} of {len(got) + len(missing)} runs covered {FIXED_DISTANCE_M:g} m"
               + (" (the others: see under Tables VIII-IX)." if missing else ".") + " ")
            + "The regulators' own consumption, leakage and the long supply tubes are not modelled.")
    return L


def terrain_tables(rows: list[dict]) -> list[str]:
    """The best trot against slope angle and roughness (soft_quad_sim.terrain_study), the paper's 40 deg beside."""
    from soft_quad_sim import terrain_study as TS
    from soft_quad_sim.config import SimConfig

    slopes = [r["trial"] for r in rows if r["kind"] == "slope"]
    rough = [r["trial"] for r in rows if r["kind"] == "rough"]
    L = []
    if slopes:
        L += ["", "## Terrain — the best trot against slope angle", "",
              "The paper's best trot on an incline rising along its start heading "
              "(`soft_quad_sim.terrain`, real inclined ground, mu = 0.6 x 1.08), and the robot standing in its "
              "stance pose with the gait off. Speed: progress up the incline / time (10 s trials).", ""]
        L += TS.slope_table(slopes, SimConfig().mu_effective)
    if rough:
        L += ["", "## Terrain — the best trot against roughness", "",
              "The same trot on a rough heightfield (RMS height as given). Speed: mean forward speed along "
              "the heading (10 s trials).", ""]
        L += TS.rough_table(rough)
    return L


def terrain_differences(rows: list[dict]) -> list[str]:
    """The terrain bullet of 'Where and why we differ', from the terrain tables' figures."""
    from soft_quad_sim import terrain_study as TS
    from soft_quad_sim.config import SimConfig

    slopes = sorted((r["trial"] for r in rows if r["kind"] == "slope"), key=lambda r: r["slope_deg"])
    if not slopes:
        return []
    mu = SimConfig().mu_effective
    stands = [r["slope_deg"] for r in slopes if r.get("stand_slide_m") is not None
              and abs(r["stand_slide_m"]) < TS.STAND_SLIDE_M]
    stop = TS.stops_at(slopes, "slope_deg")
    flat = next((r for r in slopes if r["slope_deg"] == 0), None)
    slip = "" if flat is None or flat.get("slip_m") is None else (
        f" ({flat['slip_m']:.1f} m of heel slip in 10 s on flat ground)")
    return [
        f"- **Terrain (Trotting_6, 7; the 40 deg claim).** The paper's prototype trotted up a "
        f"{TS.PAPER_SLOPE_DEG:g} deg incline (Sec. V-C). With the paper's floor friction, mu = 0.6 (+8 %: "
        f"{mu:.3f}), the friction angle is atan({mu:.3f}) = {TS.friction_angle_deg(mu):.1f} deg: above it no "
        "Coulomb contact can hold a robot that only pushes on the ground, so our model slides down a 40 deg "
        f"incline even with the gait off; standing, it holds up to {max(stands) if stands else '—'} deg of the "
        "angles measured. The paper does not give its incline's friction; tan(40 deg) = 0.84 would be the "
        "least that holds a robot there. Trotting, the heels slide in every stance" + slip + "; on an incline "
        "gravity biases that sliding downhill, so the best trot "
        + (f"stops climbing at {stop:g} deg" if stop is not None else "climbs every angle measured")
        + ", well below the friction angle. We do not raise mu to meet the paper's claim. Rough ground: a "
        "smooth heightfield of cm-scale RMS height, not sand, pebbles and grass (no granular or compliant "
        "ground in either engine)."]


def default_output(root: Path, quick: bool, engine: str = "pybullet") -> Path:
    """REPRODUCTION.md at the repository root (REPRODUCTION-<engine>.md for another engine than
    pybullet); quick mode's numbers go to runs/reproduce-quick[-<engine>].md."""
    tag = "" if engine == "pybullet" else f"-{engine}"
    return root / "runs" / f"reproduce-quick{tag}.md" if quick else root / f"REPRODUCTION{tag}.md"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="scripts/reproduce.sh", description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="short trials, few cases (pipeline check)")
    ap.add_argument("--duration-s", type=float, default=None, help="trial length [s] (default 10, quick 3)")
    ap.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1))
    ap.add_argument("--engine", choices=tuple(ENGINE_LABEL), default="pybullet",
                    help="simulator engine: pybullet (the paper's, default) or mujoco")
    ap.add_argument("--max-distance-time-s", type=float, default=None,
                    help=f"longest run of an energy gait to cover {FIXED_DISTANCE_M:g} m [s] (default 400, quick 15)")
    ap.add_argument("--rows", type=Path, default=None,
                    help="also write every run's figures to this JSON file (default: runs/reproduce-rows"
                         "[-quick][-<engine>].json, or beside --out)")
    ap.add_argument("--from-rows", type=Path, default=None, metavar="JSON",
                    help="write the report from the figures of an earlier run (--rows) instead of running")
    ap.add_argument("--out", type=Path, default=None,
                    help="output file (default REPRODUCTION.md at the repo root, REPRODUCTION-mujoco.md for "
                         "mujoco; with --quick runs/reproduce-quick[-mujoco].md)")
    args = ap.parse_args(argv)
    duration = args.duration_s or (3.0 if args.quick else 10.0)
    if not (math.isfinite(duration) and duration > 0):
        ap.error("--duration-s must be positive")
    if args.workers < 1:
        ap.error("--workers must be >= 1")
    root = Path(os.environ.get("SOFT_QUAD_ROOT", Path.cwd()))
    out = args.out or default_output(root, args.quick, args.engine)
    out.parent.mkdir(parents=True, exist_ok=True)
    max_cover = args.max_distance_time_s or (15.0 if args.quick else 400.0)
    if not (math.isfinite(max_cover) and max_cover > 0):
        ap.error("--max-distance-time-s must be positive")
    tag = ("-quick" if args.quick else "") + ("" if args.engine == "pybullet" else f"-{args.engine}")
    rows_path = args.rows or (out.with_suffix(".rows.json") if args.out else
                              root / "runs" / f"reproduce-rows{tag}.json")
    if args.from_rows is not None:
        import json
        doc = json.loads(args.from_rows.read_text())
        rows, wall = doc["rows"], doc["wall_s"]
        text = write_report(rows, out, args.quick, doc["duration_s"], wall, args.engine)
        print(text)
        print(f"[reproduce] wrote {out} from {args.from_rows}")
        return 0
    jobs = plan(args.quick)
    energy_s = min(duration, 5.0) if args.quick else 10.0
    t0 = time.monotonic()
    rows = []
    print(f"[reproduce] {len(jobs)} runs of {duration:g} s in {args.engine} on {args.workers} worker(s)", flush=True)
    with ProcessPoolExecutor(max_workers=args.workers) as ex:
        futs = [ex.submit(_job, kind, key, p.to_dict(), duration, energy_s, args.engine, FIXED_DISTANCE_M,
                          max_cover, job_terrain(kind, key)) for kind, key, p in jobs]
        for i, fut in enumerate(futs, 1):
            row = fut.result()
            rows.append(row)
            el = time.monotonic() - t0
            eta = el / i * (len(futs) - i)
            print(f"[reproduce] {i}/{len(futs)} {row['kind']} {row['key']}: "
                  f"{row['trial'].get('outcome')} ({el:.0f} s, ETA {eta:.0f} s)", flush=True)
    import json
    rows_path.parent.mkdir(parents=True, exist_ok=True)
    rows_path.write_text(json.dumps({"rows": rows, "duration_s": duration, "wall_s": time.monotonic() - t0},
                                    default=str))
    text = write_report(rows, out, args.quick, duration, time.monotonic() - t0, args.engine)
    print(text)
    print(f"[reproduce] wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
