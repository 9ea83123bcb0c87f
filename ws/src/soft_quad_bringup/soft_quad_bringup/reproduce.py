"""Reproduce the paper's experiments in simulation and write REPRODUCTION.md.

What is run (all in the simulated robot of ``soft_quad_sim`` through its trial
API, in the PyBullet engine or with ``--engine mujoco`` in the MuJoCo one,
headless, in parallel worker processes):

* **Table VI** — straight trot at the paper's best gait (rho = 6 cm, D = 0.2,
  x_d = 10 cm, f = 0.8 Hz, delta_t = 0.42 s): mean forward speed.
* **Table VII** — turns at lambda = 40, 50, 60 cm, right and left, the same
  gait otherwise (rho_I = rho, eq. 24 for rho_O, eq. 25 for the body bend):
  angular speed per turn radius, the trial API's
  ``angular_speed_per_turn_radius``.
* **Tables VIII-X** — energy of the optimised trot (Trotting_1) and the
  non-optimised flat-ground trots (Trotting_2..5: D = 0.15, 0.25; f = 0.9,
  0.7 Hz) against crawling at omega_d in {0, pi/2, pi} and f in {0.5, 0.75,
  1.0} Hz, over the paper's fixed distance of 3.0 m. The paper measured these
  on the prototype; here the energy is the pneumatic supply model of
  ``soft_quad_pneumatics`` driven by the gait's commanded curve parameters
  (eq. 26, gauge supply pressure x flow at ANR), as mean power x the time the
  simulated robot needs for 3.0 m at its simulated speed. The energy saving is eq. (27).
* **Trotting_6 [SL], Trotting_7 [IR]** (Table VIII, X): the best trot on the
  paper's 40 deg incline (Sec. V-C, Fig. 10A) and on a 5 deg one (speed: the
  progress up the incline), and on irregular ground, a rough heightfield of
  1 cm RMS height (correlation length 10 cm; the paper's sand, pebbles and
  grass are not specified further); energy as above with that speed.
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
#: the terrain rows: (Table VIII name, our label, terrain spec, speed field of the trial); see the docstring
TERRAIN_ROWS = [
    ("Trotting_6 [SL]", "40 deg incline (the paper's)", f"slope:{math.radians(40.0):.6g}", "slope_speed_mps"),
    ("Trotting_6 [SL]", "5 deg incline", f"slope:{math.radians(5.0):.6g}", "slope_speed_mps"),
    ("Trotting_7 [IR]", "rough, 1 cm RMS", "rough:0.01,correlation_m=0.1", "mean_speed_mps"),
]
# Table IX: energy [kJ] of crawls over 3 m on the prototype, (f, omega_d) -> kJ
TABLE_IX = {
    (0.50, 0.0): 3.89, (0.50, math.pi / 2): 4.40, (0.50, math.pi): 5.70,
    (0.75, 0.0): 3.46, (0.75, math.pi / 2): 3.80, (0.75, math.pi): 4.75,
    (1.00, 0.0): 3.85, (1.00, math.pi / 2): 4.34, (1.00, math.pi): 5.47,
}
OMEGA_LABEL = {0.0: "0", math.pi / 2: "pi/2", math.pi: "pi"}
ENGINE_LABEL = {"pybullet": "PyBullet", "mujoco": "MuJoCo"}


def _job(kind: str, key, params_dict: dict, duration_s: float, energy_s: float, engine: str = "pybullet",
         terrain: str = "flat") -> dict:
    """One experiment in a worker process: a trial in ``engine`` on ``terrain``, and for energy rows the supply
    model; the terrain tables' cases (kind "slope" / "rough") through soft_quad_sim.terrain_study."""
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
    out["wall_s"] = time.monotonic() - t0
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
    for i, (_name, _label, _spec, _speed) in enumerate(TERRAIN_ROWS[1:] if quick else TERRAIN_ROWS):
        jobs.append(("terrain_energy", i + (1 if quick else 0), best))
    for deg in ((0.0, 40.0) if quick else TS.SLOPE_DEG):
        jobs.append(("slope", deg, best))
    for amp in ((0.01,) if quick else TS.ROUGH_AMPLITUDE_M):
        jobs.append(("rough", amp, best))
    return jobs


def job_terrain(kind: str, key) -> str:
    """The terrain spec a job's trial runs on (the terrain tables' cases choose theirs in terrain_study)."""
    return TERRAIN_ROWS[key][2] if kind == "terrain_energy" else "flat"


def _energy_3m_kj(row: dict, speed_field: str = "mean_speed_mps") -> float | None:
    """Energy for the paper's fixed 3.0 m [kJ]: inflating the robot from vented,
    plus the gait's periodic mean power x the time 3.0 m take at the simulated
    speed (``speed_field`` of the trial). None when the trial failed or the robot does not advance."""
    e = row.get("energy") or {}
    p = e.get("mean_power_w")
    v = row["trial"].get(speed_field)
    if p is None or v is None or not (v > 1e-3) or row["trial"].get("outcome") != "ok":
        return None
    return (e.get("fill_energy_j", 0.0) + p * FIXED_DISTANCE_M / v) / 1000.0


def _fmt(v, spec=".2f"):
    return "—" if v is None or (isinstance(v, float) and not math.isfinite(v)) else format(v, spec)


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
    L += ["## Table VI — straight trot speed", "",
          "| model | speed [cm/s] | speed [BL/s] | outcome |", "|---|---|---|---|"]
    if best:
        t = best["trial"]
        v = t.get("mean_speed_mps")
        L.append(f"| ours ({ENGINE_LABEL[engine]}, this repo) | {_fmt(None if v is None else 100 * v, '.1f')} | "
                 f"{_fmt(t.get('speed_bl_per_s'))} | {t.get('outcome')} |")
    L += [f"| paper, PyBullet model | {TABLE_VI['pybullet_cm_s']:.1f} | "
          f"{TABLE_VI['pybullet_cm_s'] / 100 / C.BODY_LENGTH_M:.2f} | |",
          f"| paper, prototype | {TABLE_VI['prototype_cm_s']:.1f} | {C.SPEED_PROTOTYPE_BL_PER_S} | |", ""]
    if best and best["trial"].get("mean_speed_mps") is not None:
        err = _pct_err(100 * best["trial"]["mean_speed_mps"], TABLE_VI["pybullet_cm_s"])
        L += [f"Difference from the paper's PyBullet model: {_fmt(err, '+.1f')} %.", ""]

    # Table VII
    L += ["## Table VII — turning: angular speed per turn radius [rad m^-1 s^-1]", "",
          "| direction | lambda [cm] | ours | yaw rate [rad/s] | paper PyBullet | paper prototype | outcome |",
          "|---|---|---|---|---|---|---|"]
    for (side, r), (pp, pr) in TABLE_VII.items():
        row = by.get(("turn", (side, r)))
        if row is None:
            continue
        t = row["trial"]
        L.append(f"| {side} | {r} | {_fmt(t.get('angular_speed_per_turn_radius'))} | "
                 f"{_fmt(t.get('yaw_rate_radps'), '+.3f')} | {pp} | {pr} | {t.get('outcome')} |")
    L.append("")

    # Tables VIII-X
    L += ["## Tables VIII-IX — energy over 3.0 m [kJ]", "",
          "| gait | f [Hz] | D | omega_d | speed [cm/s] | mean power [W] | ours [kJ] | paper (prototype) [kJ] |",
          "|---|---|---|---|---|---|---|---|"]
    trot_e, crawl_e = {}, {}
    for name, f, d, kj in TABLE_VIII:
        row = by.get(("energy", name))
        if row is None:
            continue
        e = _energy_3m_kj(row)
        trot_e[name] = e
        v = row["trial"].get("mean_speed_mps")
        L.append(f"| {name} | {f} | {d} | — | {_fmt(None if v is None else 100 * v, '.1f')} | "
                 f"{_fmt((row.get('energy') or {}).get('mean_power_w'))} | {_fmt(e)} | {kj} |")
    paper_terrain = dict(TABLE_VIII_TERRAIN)
    terrain_e = {}
    for i, (name, label, _spec, speed) in enumerate(TERRAIN_ROWS):
        row = by.get(("terrain_energy", i))
        if row is None:
            continue
        e = _energy_3m_kj(row, speed)
        terrain_e[f"{name}, {label}"] = (name, e)
        v = row["trial"].get(speed)
        why = "" if e is not None else f" ({_terrain_failure(row['trial'], speed)})"
        L.append(f"| {name}, {label} | 0.8 | 0.2 | — | {_fmt(None if v is None else 100 * v, '.1f')} | "
                 f"{_fmt((row.get('energy') or {}).get('mean_power_w'))} | {_fmt(e)}{why} | {paper_terrain[name]} |")
    for (f, w), kj in TABLE_IX.items():
        row = by.get(("energy", ("crawl", f, w)))
        if row is None:
            continue
        e = _energy_3m_kj(row)
        crawl_e[(f, w)] = e
        v = row["trial"].get("mean_speed_mps")
        L.append(f"| crawl | {f} | — | {OMEGA_LABEL[w]} | {_fmt(None if v is None else 100 * v, '.1f')} | "
                 f"{_fmt((row.get('energy') or {}).get('mean_power_w'))} | {_fmt(e)} | {kj} |")
    L += ["", "— in *ours [kJ]*: the simulated robot does not advance with that gait (mean forward speed "
          "<= 1 mm/s, or negative), so it never covers 3.0 m. Mean power is the gait's periodic power "
          "from the supply model; the energy adds the inflation of the robot from vented. The terrain rows' "
          "speed is the progress up the incline (slopes) or along the heading (rough ground), and their "
          "power is the flat-ground one: the supply model is driven by the commanded curves, which do not "
          "depend on the ground, so the terrain changes the energy only through the time 3.0 m take.", ""]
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
    from soft_quad_gait.gaits import PAPER_BEST_TROT as b
    stride_speed = 100 * 2 * b.stride_radius_m * math.sin(math.pi * b.duty_cycle) * b.frequency_hz
    L += [g.format(stride_speed=stride_speed) for g in GAPS]
    text = "\n".join(L) + "\n"
    path.write_text(text)
    return text


def _terrain_failure(trial: dict, speed_field: str) -> str:
    """Why a terrain trot covers no 3.0 m, from its measures."""
    if trial.get("outcome") != "ok":
        return f"{trial.get('outcome')}: {trial.get('message')}"
    v = trial.get(speed_field)
    return (f"slides back, {_fmt(None if v is None else 100 * v, '.1f')} cm/s, heel slip "
            f"{_fmt(trial.get('slip_m'))} m")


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
              "stance pose with the gait off. Speed: progress up the incline / time.", ""]
        L += TS.slope_table(slopes, SimConfig().mu_effective)
    if rough:
        L += ["", "## Terrain — the best trot against roughness", "",
              "The same trot on a rough heightfield (RMS height as given). Speed: mean forward speed along "
              "the heading.", ""]
        L += TS.rough_table(rough)
    return L


GAPS = [
    "- **Speed (Table VI).** The paper's 44.4 cm/s at f = 0.8 Hz is 55 cm per gait cycle. The stance "
    "chord of its best trot (eqs. 13-17 with varphi = pi D) is s = 2 rho sin(pi D) = 7.1 cm: heels "
    "that do not slip move the body by about one chord per limb cycle, s f = {stride_speed:.1f} cm/s "
    "(at most 2 s f if the two diagonal pairs' stances never overlap); eight times s f needs long "
    "flight phases or sliding that the paper does not describe. Our model (8 discs per module, the paper's "
    "position-control actuation capped by eq. (9), Table II masses, mu = 0.6 x 1.08; see "
    "`ws/src/soft_quad_sim/README.md`) walks close to that kinematic bound. The paper does not publish "
    "its tuned joint stiffness/damping, disc inertias, motor gains or solver settings (Sec. IV-C), so "
    "the gap cannot be traced further from the text; we do not tune the model to hit the number.",
    "- **Turning (Table VII).** The measure is |yaw rate| / lambda (the paper's unit reads rad/ms; its "
    "values match rad m^-1 s^-1 for a robot at ~0.4 m/s). The turns use the paper's Fig. 11 strides "
    "(rho_I = 4 cm, rho_O = 6 cm at 40 cm, i.e. eq. (24) with d = 8 cm) and the body bend of eq. (25) "
    "(phi_B = L / lambda = 34.4 deg at 40 cm; the paper's 37.2 deg is not L / lambda). They turn the "
    "right way, but slowly: the yaw rate follows the robot's slow forward speed, and a robot that "
    "advances at a few cm/s cannot reach the paper's angular speed per radius.",
    "- **Energy (Tables VIII-X).** The paper measured supply pressure and flow on the prototype. Ours is "
    "the supply model (first-order regulators, PMA volumes from their lengths, filling flow at ANR, "
    "eq. 26 with gauge pressure) driven by the commanded curve parameters: the energy to inflate the "
    "robot plus the gait's periodic power times the simulated time for 3.0 m. Mean power is of the "
    "paper's order (its 2.14 kJ over 3 m at 39.8 cm/s is ~285 W), but our robot is several times "
    "slower, so its energy per 3 m is several times larger, and crawls that barely advance need "
    "very long; eq. (27) savings follow from those times. The regulators' own consumption, leakage and "
    "the long supply tubes are not modelled.",
    "- **Terrain (Trotting_6, 7; the 40 deg claim).** The paper's prototype trotted up a 40 deg incline "
    "(Sec. V-C). With the paper's floor friction, mu = 0.6 (+8 %: 0.648), the friction angle is "
    "atan(0.648) = 32.9 deg: above it no contact that obeys Coulomb friction can hold a robot "
    "that only pushes on the ground, so our model slides down a 40 deg incline even with the gait off "
    "(the terrain table measures where it starts to). The paper does not give the incline's "
    "friction; a mu of at least tan(40 deg) = 0.84 (a rubber heel on a rough board) would be needed. "
    "Trotting, the heels slide a little in every stance on flat ground already (the slip column); on an "
    "incline gravity biases that sliding downhill, so the robot climbs only gentle slopes and slides back "
    "well below the friction angle. We do not raise mu to the paper's claim: the terrain tables show the "
    "model as it is. Rough ground: a smooth heightfield of cm-scale RMS height, not sand, pebbles and "
    "grass (no granular or compliant ground in either engine).",
]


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
    jobs = plan(args.quick)
    energy_s = min(duration, 5.0) if args.quick else 10.0
    t0 = time.monotonic()
    rows = []
    print(f"[reproduce] {len(jobs)} runs of {duration:g} s in {args.engine} on {args.workers} worker(s)", flush=True)
    with ProcessPoolExecutor(max_workers=args.workers) as ex:
        futs = [ex.submit(_job, kind, key, p.to_dict(), duration, energy_s, args.engine, job_terrain(kind, key))
                for kind, key, p in jobs]
        for i, fut in enumerate(futs, 1):
            row = fut.result()
            rows.append(row)
            el = time.monotonic() - t0
            eta = el / i * (len(futs) - i)
            print(f"[reproduce] {i}/{len(futs)} {row['kind']} {row['key']}: "
                  f"{row['trial'].get('outcome')} ({el:.0f} s, ETA {eta:.0f} s)", flush=True)
    text = write_report(rows, out, args.quick, duration, time.monotonic() - t0, args.engine)
    print(text)
    print(f"[reproduce] wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
