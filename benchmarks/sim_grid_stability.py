"""Table IV grid stability check: outcome counts of run_trial over the grid (or a random sample).

    python benchmarks/sim_grid_stability.py [--sample 400] [--duration 5] [--workers 2] [--mode position]

Every point of Table IV (rho x D x x_d x f x Delta t = 7 x 5 x 5 x 7 x 5 = 6125
gaits) or a seeded random sample of them is run with ``stop_on_fall=False``;
prints the counts per outcome ("ok", "fell", "ik_failed", "invalid",
"unstable") and lists every "unstable" one (NaN or explosion), which must be
none. ``--sample 0`` runs the whole grid.
"""
import argparse
import collections
import itertools
import multiprocessing as mp
import os
import random
import sys
import time

TABLE_IV = {
    "stride_radius_m": [0.04, 0.05, 0.06, 0.07, 0.08, 0.09, 0.10],
    "duty_cycle": [0.1, 0.2, 0.3, 0.4, 0.5],
    "x_d_m": [0.07, 0.08, 0.09, 0.10, 0.11],
    "frequency_hz": [0.25, 0.35, 0.50, 0.65, 0.80, 0.95, 1.25],
    "delta_t_s": [1.67, 0.95, 0.67, 0.51, 0.42],
}


def _one(args):
    point, duration, mode = args
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)                     # Bullet prints warnings on fd 1
    from soft_quad_gait.gaits import GaitParams
    from soft_quad_sim.config import SimConfig
    from soft_quad_sim.trial import run_trial
    r = run_trial(GaitParams(**point), duration_s=duration, stop_on_fall=False,
                  config=SimConfig(control_mode=mode))
    return point, r.outcome, r.message, r.wall_time_s


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sample", type=int, default=400, help="random points (0 = the whole grid)")
    ap.add_argument("--duration", type=float, default=5.0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--mode", default="position")
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args()
    names = list(TABLE_IV)
    pts = [dict(zip(names, v)) for v in itertools.product(*TABLE_IV.values())]
    if a.sample:
        pts = random.Random(a.seed).sample(pts, min(a.sample, len(pts)))
    t0 = time.perf_counter()
    counts = collections.Counter()
    unstable = []
    with mp.get_context("spawn").Pool(a.workers) as pool:
        for point, outcome, msg, _ in pool.imap_unordered(_one, [(p, a.duration, a.mode) for p in pts], chunksize=4):
            counts[outcome] += 1
            if outcome == "unstable":
                unstable.append((point, msg))
    wall = time.perf_counter() - t0
    print(f"{len(pts)} Table IV points x {a.duration:g} s, mode {a.mode}, {a.workers} workers, {wall:.0f} s wall")
    print("outcomes: " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())))
    for p, m in unstable:
        print("UNSTABLE", p, m)
    sys.exit(1 if unstable else 0)


if __name__ == "__main__":
    main()
