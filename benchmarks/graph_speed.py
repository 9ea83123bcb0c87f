"""The main job's speed: marginal real-time factor in both modes, and the lockstep cycle breakdown.

    source scripts/env.sh
    flock /tmp/soft_quad_cpu.lock python benchmarks/graph_speed.py [--fast 10 40] [--realtime 10 70]
        [--video] [--repo PATH] [--keep DIR]

For each mode the main job (``scripts/run.sh --no-video``, trot) runs twice,
for a short and a long sim duration; the marginal real-time factor is the
difference of the sim durations over the difference of the total wall times
(start-up, shutdown and the summary cancel). Beside it: the real-time factor
the main job measured itself (from the first ``/clock`` to the end) and the
CPU each node spent per simulated second. ``--video`` adds the fast pair with
the GIF (under ``--fast`` rendered from the bag after the graph has stopped:
the main job's wall time grows, the graph's does not). ``--repo`` runs
another checkout's ``scripts/run.sh`` (e.g. an older commit, for a before /
after comparison; figures it does not produce are left out).

The long fast run is traced (``--trace``): from the sim's and the gait
generator's CLOCK_MONOTONIC stamps the breakdown of one lockstep cycle is
printed: where the sim's wall time goes per controller period (10 ms of sim
time), and the hand-off: ``/clock`` published by the sim -> received by the
generator -> its samples published -> received by the sim, with how far
ahead of the sim's time the samples arrived and how often the sim had to
wait. Before and after the runs it measures the sim alone in the same minutes (the
best trot, ``run_trial`` for 10 s of PyBullet in a process of its own): the
host's speed varies during a day by tens of percent, and the ratio of the
graph's factor to the sim alone's is the figure that carries over between
measurements. ROS_DOMAIN_ID defaults to 39, discovery to localhost.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
PERIOD_S = 0.01     # the controller's sample period (sim_graph.CONTROL_RATE_HZ)


def run(repo: Path, out: Path, duration: float, fast: bool, video: bool, trace: bool) -> dict:
    cmd = ["bash", str(repo / "scripts" / "run.sh"), "--duration-s", f"{duration:g}", "--out", str(out)]
    cmd += ["--fast"] if fast else []
    cmd += [] if video else ["--no-video"]
    cmd += ["--trace"] if trace else []
    t0 = time.monotonic()
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=120 + 10 * duration)
    wall = time.monotonic() - t0
    if p.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed ({p.returncode}):\n{p.stdout[-2000:]}\n{p.stderr[-2000:]}")
    r = {"wall_s": wall, "duration_s": duration, "out": out}
    try:
        r["timing"] = json.loads((out / "summary.json").read_text())["run"].get("timing", {})
    except (OSError, KeyError, ValueError):
        r["timing"] = {}
    m = re.search(r"lockstep profile: (\{.*\})", (out / "graph.log").read_text())
    r["profile"] = json.loads(m.group(1)) if m else None
    return r


_SIM_ALONE = """
import json, time
from soft_quad_gait.gaits import PAPER_BEST_TROT
from soft_quad_sim.config import SimConfig
from soft_quad_sim.trial import run_trial
t0, c0 = time.perf_counter(), time.process_time()
r = run_trial(PAPER_BEST_TROT, duration_s=10.0, stop_on_fall=False, config=SimConfig())
print(json.dumps({"wall_rtf": r.sim_time_s / (time.perf_counter() - t0),
                  "cpu_rtf": r.sim_time_s / (time.process_time() - c0)}))
"""


def sim_alone(repo: Path) -> dict | None:
    """Real-time and CPU-time factor of the PyBullet sim alone (trial API, best trot, 10 s), in a new process."""
    cmd = f'source "{repo}/scripts/env.sh" >/dev/null 2>&1 && exec python -c "$0"'
    p = subprocess.run(["bash", "-c", cmd, _SIM_ALONE], capture_output=True, text=True, timeout=300)
    try:
        return json.loads(p.stdout.strip().splitlines()[-1])
    except (IndexError, ValueError):
        return None


def pair(repo, root, name, short, long, fast, video, trace_long=False) -> dict:
    a = run(repo, root / f"{name}_{short:g}", short, fast, video, False)
    b = run(repo, root / f"{name}_{long:g}", long, fast, video, trace_long)
    rtf = (long - short) / (b["wall_s"] - a["wall_s"])
    ta, tb = a["timing"], b["timing"]
    graph = None
    if "run_wall_s" in ta and "run_wall_s" in tb:
        graph = (tb["run_sim_s"] - ta["run_sim_s"]) / (tb["run_wall_s"] - ta["run_wall_s"])
    return {"name": name, "short": a, "long": b, "marginal_rtf": rtf, "graph_marginal_rtf": graph}


def _pct(a, q):
    return float(np.percentile(a, q)) if len(a) else float("nan")


def handoff(out: Path) -> dict | None:
    """Hand-off latencies from the traces of the sim and the gait generator [ms of wall time]."""
    sys.path.insert(0, str(REPO / "ws" / "src" / "soft_quad_core"))
    from soft_quad_core.timing import EventTrace
    fs, fg = out / "trace_sim.csv", out / "trace_gait_generator.csv"
    if not (fs.exists() and fg.exists()):
        return None
    s, g = EventTrace.read(fs), EventTrace.read(fg)
    clock, cmd = {}, {}
    for r in s:                      # the first time each clock value was published / stamp received
        if r["event"] == "clock":
            clock.setdefault(r["a_ns"], r["b_ns"])
        elif r["event"] == "cmd":
            cmd.setdefault(r["a_ns"], r["b_ns"])
    ticks: dict[int, list] = {}
    for r in g:
        ticks.setdefault(r["clock_ns"], []).append(r)
    tx, proc, rx, per = [], [], [], []
    for c, rows in ticks.items():
        rx_mono = rows[0]["clock_rx_mono_ns"]
        if c in clock and rx_mono:
            tx.append((rx_mono - clock[c]) / 1e6)
            proc.append((rows[-1]["mono_ns"] - rx_mono) / 1e6)
        if rows[-1]["stamp_ns"] in cmd:
            rx.append((cmd[rows[-1]["stamp_ns"]] - rows[-1]["mono_ns"]) / 1e6)
        per.append(len(rows))
    return {"clock_to_generator": tx, "generator_compute": proc, "samples_to_sim": rx,
            "samples_per_publish": per, "ticks": len(ticks), "clocks": len(clock)}


def fmt_stats(a) -> str:
    a = np.asarray(a, dtype=float)
    if not len(a):
        return "n/a"
    return f"p50 {np.median(a):6.2f}  p95 {_pct(a, 95):6.2f}  max {a.max():6.1f}  (n = {len(a)})"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--fast", type=float, nargs=2, default=[10.0, 40.0], metavar=("SHORT", "LONG"),
                    help="sim durations of the --fast pair [s]")
    ap.add_argument("--realtime", type=float, nargs=2, default=[10.0, 70.0], metavar=("SHORT", "LONG"),
                    help="sim durations of the real-time pair [s]; 0 0 skips it")
    ap.add_argument("--video", action="store_true", help="also the --fast pair with the GIF")
    ap.add_argument("--repo", type=Path, default=REPO, help="checkout whose scripts/run.sh to run")
    ap.add_argument("--keep", type=Path, default=None, help="keep the run folders here")
    args = ap.parse_args()
    os.environ.setdefault("ROS_DOMAIN_ID", "39")
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    root = args.keep or Path(tempfile.mkdtemp(prefix="graph_speed_"))
    root.mkdir(parents=True, exist_ok=True)
    # the runs below must not rebuild anything (scripts/run.sh sets up first; a no-op when built)
    subprocess.run(["bash", str(args.repo / "scripts" / "setup.sh")], capture_output=True, check=False)
    load0 = os.getloadavg()
    helptext = subprocess.run(["bash", str(args.repo / "scripts" / "run.sh"), "--help"], capture_output=True,
                              text=True).stdout
    alone = [sim_alone(args.repo)]
    pairs = [pair(args.repo, root, "fast", *args.fast, fast=True, video=False, trace_long="--trace" in helptext)]
    if args.video:
        pairs.append(pair(args.repo, root, "fast_video", *args.fast, fast=True, video=True))
    if args.realtime[1] > args.realtime[0] > 0:
        pairs.append(pair(args.repo, root, "realtime", *args.realtime, fast=False, video=False))
    alone.append(sim_alone(args.repo))
    load1 = os.getloadavg()

    print(f"graph_speed: {args.repo} (load average {load0[0]:.1f} before, {load1[0]:.1f} after; "
          f"2 cores; run it under flock /tmp/soft_quad_cpu.lock)")
    print("\nmain job, trot; marginal real-time factor = (long - short sim s) / (long - short wall s), of the")
    print("whole main job (what you wait for: the graph, then the summary and plots of the bag) and of the")
    print("graph alone (first /clock to the end, the main job's own timing)")
    print(f"  {'mode':12s} {'short':>14s} {'long':>14s} {'main job':>9s} {'graph':>8s} {'in-run (long)':>14s}")
    for p in pairs:
        a, b = p["short"], p["long"]
        inrun = b["timing"].get("real_time_factor")
        g = p["graph_marginal_rtf"]
        print(f"  {p['name']:12s} {a['duration_s']:5.0f} s {a['wall_s']:6.1f} s {b['duration_s']:5.0f} s "
              f"{b['wall_s']:6.1f} s {p['marginal_rtf']:8.2f}x "
              + (f"{g:7.3f}x" if g else f"{'n/a':>8s}") + (f"{inrun:13.3f}x" if inrun else f"{'n/a':>14s}"))
        tb = b["timing"]
        if "run_wall_s" in tb:
            stop = tb["total_wall_s"] - tb["startup_wall_s"] - tb["run_wall_s"]
            rest = b["wall_s"] - tb["total_wall_s"]
            print(f"  {'':12s} long run: start-up {tb['startup_wall_s']:.1f} s, graph {tb['run_wall_s']:.1f} s, "
                  f"drain + stop {stop:.1f} s, the rest (set-up check, summary, plots) {rest:.1f} s")
    alone = [a for a in alone if a]
    if alone:
        w = float(np.mean([a["wall_rtf"] for a in alone]))
        print("\nthe PyBullet sim alone (run_trial, best trot, 10 s; before / after): "
              + " / ".join(f"{a['wall_rtf']:.1f}x wall, {a['cpu_rtf']:.1f}x CPU" for a in alone))
        g = pairs[0]["graph_marginal_rtf"]
        if g:
            print(f"  --fast graph marginal / sim alone (wall, mean): {g / w:.2f}")
    fast = pairs[0]["long"]
    cpu = fast["timing"].get("cpu_s_per_sim_s")
    if cpu:
        print("\nCPU per simulated second (--fast, long run) [s]: "
              + ", ".join(f"{k} {v:.3f}" for k, v in sorted(cpu.items(), key=lambda kv: -kv[1]))
              + f"; sum {sum(cpu.values()):.3f} (2 cores: {2 / sum(cpu.values()):.1f}x at most)")
    prof = fast["profile"]
    if prof:
        n = prof["sim_s"] / PERIOD_S
        per = {k: prof[k]["total"] / n for k in ("physics_ms", "publish_ms", "receive_ms", "wait_ms")}
        wall = prof["wall_s"] * 1e3 / n
        print(f"\nlockstep cycle (--fast, long run): one controller period = {PERIOD_S * 1e3:.0f} ms of sim "
              f"time took {wall:.2f} ms of the sim's wall time ({prof['real_time_factor']:.2f}x):")
        print(f"  physics (~{prof['steps'] / n:.1f} steps)          {per['physics_ms']:6.3f} ms")
        print(f"  publishing (/clock, odom, joint_states, foot_contacts) {per['publish_ms']:6.3f} ms")
        print(f"  receiving limb_curves                   {per['receive_ms']:6.3f} ms")
        print(f"  waiting for the controller              {per['wait_ms']:6.3f} ms "
              f"({prof['wait_ms']['count']} waits, p50 {prof['wait_ms']['p50']:.2f} ms, "
              f"max {prof['wait_ms']['max']:.1f} ms)")
        rest = wall - sum(per.values())
        print(f"  the rest (executor, other callbacks, preemption) {rest:6.3f} ms")
        ld = prof["lead_ms"]
        print(f"  samples arrived {ld['p50']:.0f} ms (p50) of sim time ahead of the sim, min {ld['min']:.1f} ms; "
              f"/clock messages {prof['clock_msgs'] / prof['sim_s']:.0f} per sim s")
    h = handoff(fast["out"])
    if h:
        print(f"\nhand-off (wall time, ms; {h['ticks']} publishing ticks of the generator, "
              f"{np.mean(h['samples_per_publish']):.1f} samples each):")
        print(f"  sim publishes /clock -> generator has it   {fmt_stats(h['clock_to_generator'])}")
        print(f"  generator: clock -> last sample published  {fmt_stats(h['generator_compute'])}")
        print(f"  generator publishes -> sim takes it        {fmt_stats(h['samples_to_sim'])}")
    print(f"\nrun folders: {root}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
