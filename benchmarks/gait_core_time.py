"""Time of the gait core: one trajectory sample and one 100-point cycle, all five modules.

    source scripts/env.sh && python benchmarks/gait_core_time.py [--repeat 2000]

Prints the median and p90 over repeats (time.perf_counter) for:
  * Gait.sample(t)               one sample, 5 modules (IK of 4 heels + body)
  * Gait.sample_array(100 pts)   the paper's 100-point cycle, 5 modules
  * inverse_kinematics, 400 heels (the IK alone for a cycle of 4 limbs)
  * GaitGenerator.step(t)        what the node calls per published sample
  * Gait(params) construction    validation (best trot; turn lambda = 1.5 m)
"""
import argparse
import statistics
import time

import numpy as np

from soft_quad_gait.gaits import PAPER_BEST_TROT, Gait, GaitParams
from soft_quad_gait.generator import GaitGenerator
from soft_quad_gait.kinematics import inverse_kinematics


def bench(fn, repeat):
    for _ in range(min(50, repeat)):
        fn()
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    ts.sort()
    return statistics.median(ts), ts[int(0.9 * (len(ts) - 1))]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=2000)
    a = ap.parse_args()
    g = Gait(PAPER_BEST_TROT)
    turn = Gait(GaitParams(turn_radius_m=1.5))
    t100 = np.arange(100) * g.period_s / 100
    x, y = g.heel_targets(t100)
    gen = GaitGenerator(PAPER_BEST_TROT)
    clock = {"t": 0.0}

    def gstep():
        clock["t"] += 0.01
        gen.step(clock["t"])

    rows = [
        ("Gait.sample(t), 5 modules", lambda: g.sample(0.37), a.repeat),
        ("Gait.sample(t), turning", lambda: turn.sample(0.37), a.repeat),
        ("Gait.sample_array(100-point cycle), 5 modules", lambda: g.sample_array(t100), a.repeat),
        ("inverse_kinematics, 400 heels", lambda: inverse_kinematics(x, y), a.repeat),
        ("GaitGenerator.step(t)", gstep, a.repeat),
        ("Gait(PAPER_BEST_TROT) construction", lambda: Gait(PAPER_BEST_TROT), max(20, a.repeat // 20)),
        ("Gait(turn 1.5 m) construction", lambda: Gait(GaitParams(turn_radius_m=1.5)), max(20, a.repeat // 20)),
    ]
    print(f"{'what':48s} {'median':>10s} {'p90':>10s}")
    for name, fn, rep in rows:
        med, p90 = bench(fn, rep)
        print(f"{name:48s} {med * 1e6:8.1f} us {p90 * 1e6:8.1f} us")


if __name__ == "__main__":
    main()
