"""Cross-validation of the two engines: the same sample of Table IV gaits in PyBullet and in MuJoCo.

    python benchmarks/engine_agreement.py [--sample 300] [--seed 14] [--workers 2] [--duration 10]
                                          [--cache FILE] [--report DIR] [--probe 24]

Sample: ``--sample`` gaits drawn (seeded) from the Table IV points that the
gait library accepts (the invalid and unreachable ones are rejected before
any simulation, identically in both engines, and would only inflate the
agreement). Each gait runs ``run_trial(..., stop_on_fall=True)`` for
``--duration`` s in each engine with the default SimConfig otherwise.

Per trial it keeps the outcome, the trial API's speed (``mean_speed_mps``),
the run measures of ``soft_quad_core.measures`` on the body centre (net
speed along the initial heading, peak speed over a 1/30 s window), the
support measures and the class of ``soft_quad_core.gait_class``
(trot / crawl / fell / stalled / slipping / irregular / not_run).

Report (markdown + JSON + CSV in ``--report``):

* outcome agreement and class agreement in %, with both confusion tables;
  "stable" agreement with the sweep report's criterion (ok and
  ``mean_speed_mps >= 0.02``);
* Spearman rank correlation of net speed and of peak speed over the gaits
  that ran to the end in both engines;
* the paper's best trot in both engines, and the fastest trot of each engine
  with its speed in the other;
* where they disagree: agreement per value of every Table IV parameter, and
  a probe of ``--probe`` gaits on which the classes disagree, re-run in
  PyBullet with its solver converged (50 iterations) and at dt = 1/480 s,
  in MuJoCo with stiffer contacts (time constant 0.01 s), and in PyBullet
  with a foot counted in contact only while its contact distance is <= 0
  (Bullet also reports points up to its contact threshold apart; the motion
  is the same, the recorded contacts and so the slip differ): how many of
  the disagreements each modelling difference accounts for.

Resumable: every finished trial is a line of ``--cache`` (JSON lines); a rerun
skips them. Progress with ETA on stderr.
"""
import argparse
import dataclasses
import json
import math
import multiprocessing as mp
import os
import random
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np

ENGINES = ("pybullet", "mujoco")
MIN_SPEED_MPS = 0.02          # the sweep report's stable criterion
#: variants of the probe: (name, engine, SimConfig overrides)
PROBE_VARIANTS = (("pybullet, 50 solver iterations", "pybullet", {"solver_iterations": 50}),
                  ("pybullet, dt = 1/480 s", "pybullet", {"time_step_s": 1.0 / 480.0}),
                  ("mujoco, contact time constant 0.01 s", "mujoco", {"mujoco_contact_timeconst_s": 0.01}),
                  ("pybullet, a foot in contact only while touching (contact distance <= 0)", "pybullet",
                   {"contacts": "touching"}))
#: probe overrides that are not SimConfig settings
NOT_CONFIG = ("contacts",)


def _touching_pybullet(cfg):
    """PyBulletSim that reports only the contact points at distance <= 0 (touching or penetrating).

    Bullet also reports manifold points up to its contact threshold apart; the
    motion is the same, only what the trial records as contact changes.
    """
    from soft_quad_sim.pybullet_engine import PyBulletSim

    class TouchingPyBulletSim(PyBulletSim):
        def _contact_points(self):
            return [pt for pt in super()._contact_points() if pt[8] <= 0.0]

    return TouchingPyBulletSim(cfg)


def _key(point: dict) -> str:
    return json.dumps({k: v if isinstance(v, str) else round(float(v), 9) for k, v in sorted(point.items())},
                      sort_keys=True)


def _trial(job):
    """One trial in a worker: (job, row)."""
    point, engine, overrides, duration = job
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)                     # Bullet prints warnings on fd 1
    from soft_quad_core.gait_class import classify, support_measures
    from soft_quad_core.measures import MeasureError, measure_run
    from soft_quad_gait.gaits import GaitParams
    from soft_quad_sim.config import SimConfig
    from soft_quad_sim.trial import run_trial

    params = GaitParams(**point)
    factory = _touching_pybullet if overrides.get("contacts") == "touching" else None
    cfg = SimConfig(engine=engine, **{k: v for k, v in overrides.items() if k not in NOT_CONFIG})
    c0 = time.process_time()
    r = run_trial(params, duration_s=duration, stop_on_fall=True, config=cfg, sim_factory=factory)
    row = {"outcome": r.outcome, "message": r.message[:200], "mean_speed_mps": r.mean_speed_mps,
           "yaw_rate_radps": r.yaw_rate_radps, "lateral_drift_m": r.lateral_drift_m,
           "fell": r.fell, "roll_max_rad": r.roll_max_rad, "pitch_max_rad": r.pitch_max_rad,
           "slip_m": r.slip_m, "sim_time_s": r.sim_time_s, "cpu_s": time.process_time() - c0,
           "net_speed_mps": float("nan"), "peak_speed_mps": float("nan")}
    tr = r.trajectory
    if len(tr) >= 2:
        try:
            m = measure_run(tr.time_s, tr.centre_xyz[:, 0], tr.centre_xyz[:, 1], tr.yaw_rad, yaw_unwrapped=True)
            row["net_speed_mps"], row["peak_speed_mps"] = m.net_speed_mps, m.peak_speed_mps
        except MeasureError:
            pass
        spread = 2.0 * params.stride_radius_m * math.sin(math.pi * params.duty_cycle)   # eq. (17)
        row.update(support_measures(tr.time_s, tr.foot_contact, tr.body_on_ground, frequency_hz=params.frequency_hz,
                                    ground_spread_m=spread, slip_m=r.slip_m, skip_s=0.5))
    row["gait_class"] = classify(row).label
    return job, {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in row.items()}


def accepted_points(limit_seed=None):
    """The Table IV points the gait library accepts (plan_trial does not reject them)."""
    from soft_quad_gait.gaits import GaitParams
    from soft_quad_sim.config import SimConfig
    from soft_quad_sim.trial import TrialRejected, plan_trial
    from soft_quad_sweep.grid import GridSpec

    cfg = SimConfig()
    out = []
    for p in GridSpec.table_iv().points():
        try:
            plan_trial(GaitParams(**p), 1.0, cfg, 0.0, 0.0)
        except TrialRejected:
            continue
        out.append(p)
    return out


def run_jobs(jobs, cache: Path, workers: int, label: str, run: bool = True) -> dict:
    """Run (point, engine, overrides, duration) jobs not yet in ``cache``; return {(key, engine, ov): row}.

    ``run=False``: run nothing, return the jobs already in the cache.
    """
    done = {}
    if cache.exists():
        for line in cache.read_text().splitlines():
            try:
                d = json.loads(line)
            except ValueError:
                continue                 # a line cut by a kill
            done[(d["key"], d["engine"], d["overrides"], d["duration"])] = d["row"]
    todo = [j for j in jobs if (_key(j[0]), j[1], json.dumps(j[2], sort_keys=True), j[3]) not in done]
    print(f"[{label}] {len(jobs)} trials, {len(jobs) - len(todo)} cached, "
          + (f"{len(todo)} to run on {workers} workers" if run else f"{len(todo)} not run (--cached-only)"),
          file=sys.stderr, flush=True)
    if not run:
        keys = ((_key(j[0]), j[1], json.dumps(j[2], sort_keys=True), j[3]) for j in jobs)
        return {k: done[k] for k in keys if k in done}
    t0 = time.monotonic()
    if todo:
        with open(cache, "a") as fh, mp.get_context("spawn").Pool(workers) as pool:
            for i, (job, row) in enumerate(pool.imap_unordered(_trial, todo, chunksize=2), 1):
                k = (_key(job[0]), job[1], json.dumps(job[2], sort_keys=True), job[3])
                done[k] = row
                fh.write(json.dumps({"key": k[0], "engine": k[1], "overrides": k[2], "duration": k[3],
                                     "point": job[0], "row": row}) + "\n")
                fh.flush()
                if i % 20 == 0 or i == len(todo):
                    el = time.monotonic() - t0
                    print(f"[{label}] {i}/{len(todo)} ({el:.0f} s, ETA {el / i * (len(todo) - i):.0f} s)",
                          file=sys.stderr, flush=True)
    return {k: done[k] for k in ((_key(j[0]), j[1], json.dumps(j[2], sort_keys=True), j[3]) for j in jobs)}


def _stable(row) -> bool:
    v = row.get("mean_speed_mps")
    return row["outcome"] == "ok" and v is not None and v >= MIN_SPEED_MPS


def _confusion(a, b, labels) -> list[list[int]]:
    c = Counter(zip(a, b))
    return [[c[(x, y)] for y in labels] for x in labels]


def _table(title, labels, m, row_name="PyBullet", col_name="MuJoCo") -> list[str]:
    L = [f"**{title}** (rows {row_name}, columns {col_name})", "",
         "| | " + " | ".join(labels) + " | total |", "|---|" + "---|" * (len(labels) + 1)]
    for lab, r in zip(labels, m):
        L.append(f"| {lab} | " + " | ".join(str(x) for x in r) + f" | {sum(r)} |")
    L.append("| total | " + " | ".join(str(sum(r[i] for r in m)) for i in range(len(labels))) + f" | "
             f"{sum(map(sum, m))} |")
    return L + [""]


def _spearman(x, y):
    from scipy.stats import spearmanr
    x, y = np.asarray(x, float), np.asarray(y, float)
    ok = np.isfinite(x) & np.isfinite(y)
    if ok.sum() < 3:
        return float("nan"), int(ok.sum())
    rho = spearmanr(x[ok], y[ok]).statistic
    return float(rho), int(ok.sum())


def _fmt(v, f=".3f"):
    return "-" if v is None or (isinstance(v, float) and not math.isfinite(v)) else format(v, f)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sample", type=int, default=300)
    ap.add_argument("--seed", type=int, default=14)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--cache", type=Path, default=Path("engine_agreement.jsonl"))
    ap.add_argument("--report", type=Path, default=None, help="write report.md / report.json / trials.csv here")
    ap.add_argument("--probe", type=int, default=24, help="class disagreements re-run in the probe variants")
    ap.add_argument("--cached-only", action="store_true",
                    help="no new trials of the sample: report on the sampled gaits the cache holds in both "
                         "engines (the probe still runs)")
    a = ap.parse_args()
    if a.sample < 1 or a.workers < 1 or not a.duration > 0 or a.probe < 0:
        ap.error("--sample, --workers >= 1, --duration > 0, --probe >= 0")
    from soft_quad_gait.gaits import PAPER_BEST_TROT
    t_start = time.monotonic()
    pts = accepted_points()
    sample = random.Random(a.seed).sample(pts, min(a.sample, len(pts)))
    best = dict(pts[0])      # the grid's fixed fields, with the best trot's Table IV parameters
    best.update({k: v for k, v in dataclasses.asdict(PAPER_BEST_TROT).items()
                 if k in ("stride_radius_m", "duty_cycle", "x_d_m", "frequency_hz", "delta_t_s")})
    points = ([best] if _key(best) not in {_key(p) for p in sample} else []) + sample
    # the two engines of a gait one after the other: a cut-short run leaves pairs
    jobs = [(p, e, {}, a.duration) for p in points for e in ENGINES]
    res = run_jobs(jobs, a.cache, a.workers, "agreement", run=not a.cached_only)
    if a.cached_only:
        sample = [p for p in sample if all((_key(p), e, "{}", a.duration) in res for e in ENGINES)]
        if not sample or any((_key(best), e, "{}", a.duration) not in res for e in ENGINES):
            sys.exit("--cached-only: the cache holds no complete pair (or not the best trot's)")
    rows = {e: [res[(_key(p), e, "{}", a.duration)] for p in sample] for e in ENGINES}
    pb, mj = rows["pybullet"], rows["mujoco"]
    n = len(sample)

    outcomes = sorted({r["outcome"] for r in pb + mj})
    classes = [c for c in ("trot", "crawl", "irregular", "slipping", "stalled", "fell", "not_run")
               if any(r["gait_class"] == c for r in pb + mj)]
    same_outcome = sum(x["outcome"] == y["outcome"] for x, y in zip(pb, mj))
    same_class = sum(x["gait_class"] == y["gait_class"] for x, y in zip(pb, mj))
    same_stable = sum(_stable(x) == _stable(y) for x, y in zip(pb, mj))
    trot_both = sum(x["gait_class"] == "trot" and y["gait_class"] == "trot" for x, y in zip(pb, mj))
    both_ok = [(x, y) for x, y in zip(pb, mj) if x["outcome"] == "ok" and y["outcome"] == "ok"]
    rho_net, n_net = _spearman([x["net_speed_mps"] for x, _ in both_ok], [y["net_speed_mps"] for _, y in both_ok])
    rho_pk, n_pk = _spearman([x["peak_speed_mps"] for x, _ in both_ok], [y["peak_speed_mps"] for _, y in both_ok])
    rho_mean, _ = _spearman([x["mean_speed_mps"] for x, _ in both_ok], [y["mean_speed_mps"] for _, y in both_ok])
    cpu = {e: sum(r["cpu_s"] for r in rows[e]) for e in ENGINES}
    sim_s = {e: sum(r["sim_time_s"] for r in rows[e]) for e in ENGINES}

    # agreement per parameter value
    per_param = {}
    for name in ("stride_radius_m", "duty_cycle", "x_d_m", "frequency_hz", "delta_t_s"):
        by = {}
        for p, x, y in zip(sample, pb, mj):
            d = by.setdefault(p[name], [0, 0])
            d[0] += 1
            d[1] += x["gait_class"] == y["gait_class"]
        per_param[name] = {f"{v:g}": (c[1] / c[0], c[0]) for v, c in sorted(by.items())}

    # best trot and fastest trots
    bt = {e: res[(_key(best), e, "{}", a.duration)] for e in ENGINES}
    fastest = {}
    for e in ENGINES:
        tro = [(r["net_speed_mps"] or -1, i) for i, r in enumerate(rows[e]) if r["gait_class"] == "trot"]
        if tro:
            i = max(tro)[1]
            fastest[e] = (sample[i], pb[i], mj[i])

    # probe: class disagreements re-run with one modelling difference changed
    dis = [i for i in range(n) if pb[i]["gait_class"] != mj[i]["gait_class"]]
    probe_idx = random.Random(a.seed + 1).sample(dis, min(a.probe, len(dis)))
    probe = {}
    if probe_idx:
        pjobs = [(sample[i], eng, ov, a.duration) for _, eng, ov in PROBE_VARIANTS for i in probe_idx]
        pres = run_jobs(pjobs, a.cache, a.workers, "probe")
        for name, eng, ov in PROBE_VARIANTS:
            other = mj if eng == "pybullet" else pb
            own = pb if eng == "pybullet" else mj
            ovk = json.dumps(ov, sort_keys=True)
            new = [pres[(_key(sample[i]), eng, ovk, a.duration)] for i in probe_idx]
            agree = sum(r["gait_class"] == other[i]["gait_class"] for r, i in zip(new, probe_idx))
            changed = sum(r["gait_class"] != own[i]["gait_class"] for r, i in zip(new, probe_idx))
            probe[name] = {"n": len(probe_idx), "now_agree": agree, "class_changed": changed}

    wall = time.monotonic() - t_start
    doc = {"sample": n, "seed": a.seed, "duration_s": a.duration, "accepted_points": len(pts),
           "outcome_agreement": same_outcome / n, "class_agreement": same_class / n,
           "stable_agreement": same_stable / n, "trot_in_both": trot_both,
           "trot": {e: sum(r["gait_class"] == "trot" for r in rows[e]) for e in ENGINES},
           "stable": {e: sum(_stable(r) for r in rows[e]) for e in ENGINES},
           "spearman_net_speed": rho_net, "spearman_peak_speed": rho_pk, "spearman_mean_speed": rho_mean,
           "spearman_n": n_net, "outcome_labels": outcomes, "class_labels": classes,
           "outcome_confusion": _confusion([r["outcome"] for r in pb], [r["outcome"] for r in mj], outcomes),
           "class_confusion": _confusion([r["gait_class"] for r in pb], [r["gait_class"] for r in mj], classes),
           "class_agreement_per_value": per_param, "best_trot": bt, "probe": probe,
           "cpu_s": cpu, "sim_s": sim_s, "wall_s": wall}
    print(json.dumps({k: doc[k] for k in ("outcome_agreement", "class_agreement", "stable_agreement",
                                          "spearman_net_speed", "spearman_peak_speed", "trot", "stable")},
                     indent=1, default=str))
    if a.report:
        write_report(a, doc, sample, pb, mj, bt, fastest)


def write_report(a, doc, sample, pb, mj, bt, fastest):
    out = a.report
    out.mkdir(parents=True, exist_ok=True)
    (out / "report.json").write_text(json.dumps(doc, indent=1, sort_keys=True, default=str))
    cols = ["stride_radius_m", "duty_cycle", "x_d_m", "frequency_hz", "delta_t_s"]
    keys = ["outcome", "gait_class", "mean_speed_mps", "net_speed_mps", "peak_speed_mps", "yaw_rate_radps"]
    lines = [",".join(cols + [f"{e}_{k}" for e in ENGINES for k in keys])]
    for p, x, y in zip(sample, pb, mj):
        vals = [f"{p[c]:g}" for c in cols] + [str(r[k]) if r[k] is not None else "" for r in (x, y) for k in keys]
        lines.append(",".join(vals))
    (out / "trials.csv").write_text("\n".join(lines) + "\n")
    n = doc["sample"]
    L = ["# Engine agreement: PyBullet and MuJoCo on the same Table IV gaits", "",
         f"Made by `python benchmarks/engine_agreement.py --sample {a.sample} --seed {a.seed} --duration "
         f"{a.duration:g} --probe {a.probe}{' --cached-only' if a.cached_only else ''} --report {out}` (CPU "
         f"{doc['cpu_s']['pybullet'] / 60:.1f} min PyBullet, {doc['cpu_s']['mujoco'] / 60:.1f} min MuJoCo for "
         f"the sample; resumed from the trial cache, niced on a shared 2-core machine, so no wall time). "
         f"{n} gaits drawn from the {doc['accepted_points']} Table IV points the gait library "
         f"accepts, {a.duration:g} s each with stop-on-fall, default model in both engines. Per-trial figures: "
         "`trials.csv`; everything below: `report.json`.", "",
         "## Agreement", "",
         "| measure | value |", "|---|---|",
         f"| same outcome (ok / fell / unstable) | **{100 * doc['outcome_agreement']:.1f} %** |",
         f"| same class (soft_quad_core.gait_class) | **{100 * doc['class_agreement']:.1f} %** |",
         f"| same stable verdict (ok and mean speed >= {MIN_SPEED_MPS:g} m/s, the sweep report's) | "
         f"{100 * doc['stable_agreement']:.1f} % |",
         f"| trots: PyBullet / MuJoCo / both | {doc['trot']['pybullet']} / {doc['trot']['mujoco']} / "
         f"{doc['trot_in_both']} |",
         f"| stable: PyBullet / MuJoCo | {doc['stable']['pybullet']} / {doc['stable']['mujoco']} |",
         f"| Spearman rank correlation, net speed (gaits ok in both, n = {doc['spearman_n']}) | "
         f"**{_fmt(doc['spearman_net_speed'], '.2f')}** |",
         f"| Spearman rank correlation, peak speed (1/30 s window) | **{_fmt(doc['spearman_peak_speed'], '.2f')}** |",
         f"| Spearman rank correlation, the trial API's mean speed | {_fmt(doc['spearman_mean_speed'], '.2f')} |",
         ""]
    L += _table("Outcomes", doc["outcome_labels"], doc["outcome_confusion"])
    L += _table("Classes", doc["class_labels"], doc["class_confusion"])
    L += ["## The paper's best trot", "", "| | PyBullet | MuJoCo |", "|---|---|---|"]
    for k, lab, f in (("outcome", "outcome", "s"), ("gait_class", "class", "s"),
                      ("net_speed_mps", "net speed [m/s]", ".3f"), ("peak_speed_mps", "peak speed [m/s]", ".3f"),
                      ("mean_speed_mps", "mean speed (trial API) [m/s]", ".3f"),
                      ("yaw_rate_radps", "yaw rate [rad/s]", "+.3f"), ("lateral_drift_m", "lateral drift [m]", "+.2f"),
                      ("diagonal_fraction", "diagonal-pair support", ".2f"),
                      ("drag_fraction", "body down or >= 3 feet down", ".2f")):
        L.append(f"| {lab} | " + " | ".join(str(bt[e][k]) if f == "s" else _fmt(bt[e].get(k), f)
                                            for e in ENGINES) + " |")
    L += ["", "## The fastest trot of each engine (net speed) and the other engine on it", "",
          "| fastest in | rho | D | x_d | f | delta_t | PyBullet class, net / peak [m/s] | "
          "MuJoCo class, net / peak [m/s] |", "|---|---|---|---|---|---|---|---|"]
    for e, (p, x, y) in fastest.items():
        L.append(f"| {e} | {p['stride_radius_m']:g} | {p['duty_cycle']:g} | {p['x_d_m']:g} | {p['frequency_hz']:g} | "
                 f"{p['delta_t_s']:g} | {x['gait_class']}, {_fmt(x['net_speed_mps'])} / {_fmt(x['peak_speed_mps'])} | "
                 f"{y['gait_class']}, {_fmt(y['net_speed_mps'])} / {_fmt(y['peak_speed_mps'])} |")
    L += ["", "## Where they disagree", "", "Class agreement per value of each Table IV parameter "
          "(fraction of the gaits with that value, their number):", ""]
    for name, d in doc["class_agreement_per_value"].items():
        L.append(f"- `{name}`: " + ", ".join(f"{v}: {100 * fr:.0f} % ({c})" for v, (fr, c) in d.items()))
    if doc["probe"]:
        L += ["", f"Probe: {next(iter(doc['probe'].values()))['n']} gaits on which the classes disagree, re-run "
              "with one modelling difference changed (the other engine as it was):", "",
              "| variant | class changed | now agrees with the other engine |", "|---|---|---|"]
        for name, d in doc["probe"].items():
            L.append(f"| {name} | {d['class_changed']} of {d['n']} | {d['now_agree']} of {d['n']} |")
    L.append("")
    (out / "report.md").write_text("\n".join(L))
    print(f"wrote {out / 'report.md'}", file=sys.stderr)


if __name__ == "__main__":
    main()
