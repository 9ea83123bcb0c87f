"""Real-time factor of both engines on one core, in one run, and the best trot in each.

    python benchmarks/sim_speed.py [--duration 10] [--repeats 3] [--engines pybullet mujoco] [--mode position]

For each engine (SimConfig.engine) it runs run_trial(PAPER_BEST_TROT) for
``--duration`` s plus the 1 s settle, ``--repeats`` times, the engines
interleaved so that both see the same load, and prints:

* the real-time factor (simulated s / wall s) and the CPU-time factor
  (simulated s / CPU s of this process: less sensitive to other processes);
* the cost of one physics step standing with held targets (SimEngine.step),
  and the share of the engine's own step functions in it (cProfile): the
  ceiling the engine alone sets;
* the projected wall time of the Table IV grid on 2 cores: the ~3850 gaits
  the gait library accepts x (duration + 1 s) at the best CPU-time factor;
* the best trot's speed, drift and yaw rate beside the paper's (Table VI:
  44.4 cm/s PyBullet model, 39.8 cm/s prototype).

The ratio of the engines' factors is the figure to quote: both are measured
in the same minutes. The load average is printed. Goal for MuJoCo: >= 50x on
one core (aim 100x).
"""
import argparse
import cProfile
import os
import pstats
import time

from soft_quad_gait.gaits import PAPER_BEST_TROT
from soft_quad_sim.config import SimConfig
from soft_quad_sim.engine import make_engine
from soft_quad_sim.trial import run_trial

#: the engine's own step functions, as cProfile names them (MuJoCo's position mode: mj_step1 + mj_step2)
STEP_FUNCTIONS = {"pybullet": ("<built-in method pybullet.stepSimulation>",),
                  "mujoco": ("<built-in method mujoco._functions.mj_step>",
                             "<built-in method mujoco._functions.mj_step1>",
                             "<built-in method mujoco._functions.mj_step2>")}
#: Table IV points the gait library accepts (the others return before simulating)
VALID_GRID_POINTS = 3850


def step_cost_us(cfg, n=1000):
    """(us per SimEngine.step, us of it in the engine's step function), standing with held targets."""
    sim = make_engine(cfg)
    try:
        sim.step(240)
        t0 = time.process_time()
        sim.step(n)
        total = (time.process_time() - t0) / n * 1e6
        prof = cProfile.Profile(time.process_time)     # CPU time, as the total above
        prof.enable()
        sim.step(n)
        prof.disable()
        st = pstats.Stats(prof).stats
        inner = sum(v[2] for k, v in st.items() if k[2] in STEP_FUNCTIONS[cfg.engine])
        return total, inner / n * 1e6
    finally:
        sim.close()


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--engines", nargs="+", default=["pybullet", "mujoco"], choices=["pybullet", "mujoco"])
    ap.add_argument("--mode", default="position", choices=["position", "spring"])
    a = ap.parse_args()
    if a.repeats < 1 or not a.duration > 0:
        ap.error("--repeats must be >= 1 and --duration > 0")
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores; {a.mode} mode, dt = 1/240 s; "
          f"{a.duration:g} s best trot + 1 s settle, {a.repeats} repeats, engines interleaved")
    wall = {e: [] for e in a.engines}
    cpu = {e: [] for e in a.engines}
    last = {}
    for _ in range(a.repeats):
        for e in a.engines:
            cfg = SimConfig(engine=e, control_mode=a.mode)
            t0, c0 = time.perf_counter(), time.process_time()
            r = run_trial(PAPER_BEST_TROT, duration_s=a.duration, stop_on_fall=False, config=cfg)
            wall[e].append(r.sim_time_s / (time.perf_counter() - t0))
            cpu[e].append(r.sim_time_s / (time.process_time() - c0))
            last[e] = r
    for e in a.engines:
        cfg = SimConfig(engine=e, control_mode=a.mode)
        step_us, inner_us = step_cost_us(cfg)
        r = last[e]
        best_cpu = max(cpu[e])
        grid_min = VALID_GRID_POINTS * (a.duration + 1.0) / best_cpu / 2 / 60
        print(f"[{e}] real-time factor (one core): best {max(wall[e]):.1f}x (all "
              f"{', '.join(f'{x:.1f}' for x in wall[e])}); CPU-time factor best {best_cpu:.1f}x (all "
              f"{', '.join(f'{x:.1f}' for x in cpu[e])})")
        print(f"[{e}]   per step standing: {step_us:.0f} us CPU, of which ~{inner_us:.0f} us in the engine's step "
              f"(cProfile) -> ceiling {1e6 / 240 / inner_us:.0f}x")
        print(f"[{e}]   Table IV grid, the ~{VALID_GRID_POINTS} accepted gaits x {a.duration + 1:g} s on 2 cores: "
              f"~{grid_min:.1f} min (every trial run to the end; falls stop earlier)")
        print(f"[{e}]   best trot: {r.mean_speed_mps * 100:.1f} cm/s ({r.speed_bl_per_s:.2f} BL/s), outcome "
              f"{r.outcome}; lateral drift {r.lateral_drift_m:+.2f} m, yaw rate {r.yaw_rate_radps:+.3f} rad/s, "
              f"pitch max {r.pitch_max_rad:.2f} rad, slip {r.slip_m:.2f} m")
    print("paper: 44.4 cm/s PyBullet model, 39.8 cm/s prototype (Table VI)")
    if len(a.engines) > 1:
        ref = a.engines[0]
        print("CPU-time factor ratios: " + ", ".join(
            f"{e}/{ref} = {max(cpu[e]) / max(cpu[ref]):.1f}" for e in a.engines[1:]))


if __name__ == "__main__":
    main()
