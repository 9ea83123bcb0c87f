"""Crawl speed over Sec. V-F's nine omega_d and three f (the earlier work's crawls) in the model.

    python benchmarks/crawl_speed.py [--duration 20] [--engine pybullet] [--workers 2] [--distance 3.0]

Each crawl is ``soft_quad_gait.gaits.crawl_params(omega_d, f)`` (eqs. 18-19:
the two limbs of a diagonal pair in phase, FL+BR omega_d / 2 pi of a cycle
behind FR+BL; the crawl posture x_d = 7 cm, rho = 10 cm), run by the trial API
for ``--duration`` s after its settle. Printed per crawl, from
``soft_quad_core.measures`` on the body centre: the net speed along the initial
heading, the peak speed over a 1/30 s window, the lateral drift, the gait class
of ``soft_quad_core.gait_class`` and the time the crawl needs for the paper's
fixed distance of 3 m at its net speed ("never" when it does not advance).
``--distance`` > 0 also runs every crawl until it has covered that distance
along its initial heading (at most ``--max-time`` s) and prints the distance
covered: the check behind Tables VIII-X.

The table in ``ws/src/soft_quad_gait/README.md`` is this script's output.
"""
import argparse
import math
import os
from concurrent.futures import ProcessPoolExecutor

OMEGAS = [(0.0, "0"), (math.pi / 6, "pi/6"), (math.pi / 4, "pi/4"), (math.pi / 3, "pi/3"), (math.pi / 2, "pi/2"),
          (2 * math.pi / 3, "2pi/3"), (3 * math.pi / 4, "3pi/4"), (5 * math.pi / 6, "5pi/6"), (math.pi, "pi")]
FREQS = [0.5, 0.75, 1.0]


def _one(args):
    omega, f, duration, engine, distance, max_time = args
    from soft_quad_gait.gaits import crawl_params
    from soft_quad_sim.config import SimConfig
    from soft_quad_sim.trial import run_trial

    p = crawl_params(omega, f)
    r = run_trial(p, duration_s=duration, config=SimConfig(engine=engine))
    out = {"omega": omega, "f": f, "outcome": r.outcome, "net": r.net_speed_mps, "peak": r.peak_speed_mps,
           "drift": r.lateral_drift_m, "cls": r.gait_class}
    if distance > 0 and r.outcome == "ok" and r.net_speed_mps > 0:
        t_need = min(max_time, 1.15 * distance / r.net_speed_mps)
        if t_need > duration:
            r2 = run_trial(p, duration_s=t_need, config=SimConfig(engine=engine))
            out.update(long_s=t_need, long_m=r2.net_displacement_m, long_outcome=r2.outcome)
        else:
            out.update(long_s=duration, long_m=r.net_displacement_m, long_outcome=r.outcome)
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--engine", default="pybullet")
    ap.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1))
    ap.add_argument("--distance", type=float, default=0.0,
                    help="also run each crawl until it covers this distance [m] (0 = no)")
    ap.add_argument("--max-time", type=float, default=600.0, help="longest such run [s]")
    a = ap.parse_args()
    jobs = [(w, f, a.duration, a.engine, a.distance, a.max_time) for f in FREQS for w, _ in OMEGAS]
    with ProcessPoolExecutor(max_workers=a.workers) as ex:
        rows = list(ex.map(_one, jobs))
    label = dict(OMEGAS)
    print(f"Crawls in {a.engine}, {a.duration:g} s each (net speed along the initial heading [cm/s]; "
          "peak = 1/30 s window; class = soft_quad_core.gait_class):")
    print()
    print("| omega_d | " + " | ".join(f"f = {f:g} Hz: net / peak [cm/s], class" for f in FREQS) + " |")
    print("|---|" + "---|" * len(FREQS))
    by = {(r["omega"], r["f"]): r for r in rows}
    for w, _ in OMEGAS:
        cells = []
        for f in FREQS:
            r = by[(w, f)]
            if r["outcome"] not in ("ok",):
                cells.append(r["outcome"])
            else:
                cells.append(f"{100 * r['net']:.1f} / {100 * r['peak']:.1f}, {r['cls']}")
        print(f"| {label[w]} | " + " | ".join(cells) + " |")
    print()
    print("| omega_d | " + " | ".join(f"f = {f:g} Hz: time for 3 m [s], drift [cm]" for f in FREQS) + " |")
    print("|---|" + "---|" * len(FREQS))
    for w, _ in OMEGAS:
        cells = []
        for f in FREQS:
            r = by[(w, f)]
            v = r["net"]
            t3 = f"{3.0 / v:.0f}" if r["outcome"] == "ok" and v > 1e-3 else "never"
            cells.append(f"{t3}, {100 * r['drift']:+.1f}")
        print(f"| {label[w]} | " + " | ".join(cells) + " |")
    if a.distance > 0:
        print()
        print("| omega_d | " + " | ".join(f"f = {f:g} Hz: covered [m] in [s]" for f in FREQS) + " |")
        print("|---|" + "---|" * len(FREQS))
        for w, _ in OMEGAS:
            cells = []
            for f in FREQS:
                r = by[(w, f)]
                cells.append(f"{r['long_m']:.2f} in {r['long_s']:.0f} ({r['long_outcome']})" if "long_m" in r
                             else "does not advance")
            print(f"| {label[w]} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
