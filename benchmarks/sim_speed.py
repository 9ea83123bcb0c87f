"""Real-time factor of the full quadruped trotting on one core, and the best trot's speed.

    python benchmarks/sim_speed.py [--duration 10] [--repeats 3]

Prints the real-time factor (simulated s / wall s, one process, DIRECT) of
run_trial(PAPER_BEST_TROT) including the settle phase, the projected time of
the Table IV grid (6125 gaits x 10 s) on 2 cores, and the best trot's speed
beside the paper's (Table VI: 44.4 cm/s PyBullet model, 39.8 cm/s prototype).
"""
import argparse
import time

from soft_quad_gait.gaits import PAPER_BEST_TROT
from soft_quad_sim.trial import run_trial


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args()
    rtfs = []
    for _ in range(a.repeats):
        t0 = time.perf_counter()
        r = run_trial(PAPER_BEST_TROT, duration_s=a.duration, stop_on_fall=False)
        wall = time.perf_counter() - t0
        rtfs.append(r.sim_time_s / wall)
    best = max(rtfs)
    grid_wall_min = 6125 * (a.duration + 1.0) / best / 2 / 60
    print(f"real-time factor (one core, {a.duration:g} s trot + 1 s settle): "
          f"best {best:.1f}x, all {', '.join(f'{x:.1f}' for x in rtfs)}  (goal >= 25x)")
    print(f"Table IV grid (6125 x {a.duration:g} s) on 2 cores: ~{grid_wall_min:.1f} min")
    print(f"best trot speed: {r.mean_speed_mps * 100:.1f} cm/s ({r.speed_bl_per_s:.2f} BL/s), outcome {r.outcome}; "
          f"paper: 44.4 cm/s PyBullet model, 39.8 cm/s prototype (Table VI)")
    print(f"  lateral drift {r.lateral_drift_m:+.2f} m, yaw rate {r.yaw_rate_radps:+.3f} rad/s, "
          f"pitch max {r.pitch_max_rad:.2f} rad, slip {r.slip_m:.2f} m")


if __name__ == "__main__":
    main()
