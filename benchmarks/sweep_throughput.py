#!/usr/bin/env python3
"""Sweep throughput: trials per second with 1 and 2 local workers on a random
sample of the Table IV grid (real trial API), and the wall time of the whole
6125-point grid (measured with --full, else extrapolated from the 2-worker
rate -- say which when you quote it).

    python benchmarks/sweep_throughput.py --sample 60 --duration 10 [--engine mujoco]
    python benchmarks/sweep_throughput.py --full -o /tmp/table_iv.parquet [--engine mujoco]

The sample is drawn with a fixed seed from all 6125 points, so it has the
grid's mix of outcomes (IK failures are cheap, fallen trials stop early,
stable ones run the full duration).  Prints figures; asserts nothing.
"""
from __future__ import annotations

import argparse
import random
import tempfile
import time
from collections import Counter
from pathlib import Path

from soft_quad_sweep.executor import run_sweep
from soft_quad_sweep.grid import GridSpec
from soft_quad_sweep.storage import read_results
from soft_quad_sweep.two_stage import settings_with_engine


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sample", type=int, default=60, help="random grid points per worker count")
    ap.add_argument("--duration", type=float, default=10.0, help="trial duration [s] (paper: 10)")
    ap.add_argument("--workers", default="1,2", help="worker counts to measure")
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--engine", choices=("pybullet", "mujoco"), default=None,
                    help="simulator engine (default: the SimConfig's, pybullet)")
    ap.add_argument("--full", action="store_true", help="also run the whole Table IV grid on 2 workers")
    ap.add_argument("-o", "--output", default=None, help="result file for --full (resumable)")
    args = ap.parse_args()

    grid = list(GridSpec.table_iv().points())
    rng = random.Random(args.seed)
    sample = rng.sample(grid, min(args.sample, len(grid)))
    settings = {"duration_s": args.duration}
    if args.engine:
        settings = settings_with_engine(settings, args.engine)
    rates = {}
    cpu_rate = {}
    with tempfile.TemporaryDirectory() as td:
        for w in [int(x) for x in args.workers.split(",")]:
            out = Path(td) / f"bench_{w}.csv"
            s = run_sweep(sample, settings, out, backend="process", workers=w, progress=False)
            rates[w] = s.trials_per_s
            df = read_results(out)
            cpu = df["eval_cpu_s"].astype(float)
            ok = df[df["outcome"] == "ok"]
            rtf = ((ok["sim_time_s"].astype(float) / ok["eval_cpu_s"].astype(float)).median()
                   if len(ok) else float("nan"))
            cpu_rate[w] = len(df) / cpu.sum() if cpu.sum() > 0 else float("nan")
            print(f"workers={w}: {s.ran} trials in {s.wall_s:.1f} s -> {s.trials_per_s:.3f} trials/s; "
                  f"outcomes {dict(Counter(s.outcomes))}; CPU {cpu.sum():.1f} s = "
                  f"{cpu_rate[w]:.2f} trials per CPU-second; full trials run at {rtf:.1f}x real time "
                  f"per core (median, CPU time)", flush=True)
    best_w = max(rates)
    est = len(grid) / rates[best_w] if rates[best_w] > 0 else float("inf")
    print(f"Table IV grid ({len(grid)} trials, {args.duration:g} s each, {args.engine or 'pybullet'}) on {best_w} "
          f"workers: "
          f"extrapolated {est / 60:.1f} min from a {len(sample)}-point random sample")
    cr = cpu_rate.get(best_w, float("nan"))
    print(f"CPU-bound estimate (load-independent, {best_w} idle cores): "
          f"{len(grid) / (cr * best_w) / 60:.1f} min")
    if len(rates) > 1 and rates.get(1):
        print(f"speed-up {best_w} vs 1 worker: {rates[best_w] / rates[1]:.2f}x")
    if args.full:
        out = args.output or str(Path(tempfile.gettempdir()) / "table_iv_full.parquet")
        t0 = time.monotonic()
        s = run_sweep(grid, settings, out, backend="process", workers=2, progress=True)
        print(f"FULL Table IV grid measured: {s.text()}; wall {time.monotonic() - t0:.0f} s -> {out}")


if __name__ == "__main__":
    main()
