"""Where the simulated robot stops trotting: the best trot against slope angle and roughness.

Prints two markdown tables (soft_quad_sim.terrain_study): the slopes 0-40 deg
(standing with the gait off, and the best trot: verdict, speed up the incline,
height gained, heel slip, belly contact) and the rough heightfields (RMS
height 0-8 cm). Each case is one 10 s trial; about 3 min of CPU in all.
Run niced (it is a batch job):

    nice -n 19 python benchmarks/terrain_table.py [--engine mujoco] [--workers 2] [--json out.json]
    nice -n 19 python benchmarks/terrain_table.py --gifs docs/   # also the GIFs of the best trot per kind
"""
from __future__ import annotations

import argparse
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from soft_quad_sim import terrain_study as TS
from soft_quad_sim.config import SimConfig

#: terrain of each GIF (docs/terrain_<kind>.gif)
GIF_SPECS = {"flat": "flat", "slope": TS.slope_spec(5.0), "clutter": "clutter:0.02", "rough": TS.rough_spec(0.01)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--engine", choices=("pybullet", "mujoco"), default="pybullet")
    ap.add_argument("--duration-s", type=float, default=10.0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--json", type=Path, default=None, help="also write the rows as JSON")
    ap.add_argument("--gifs", type=Path, default=None, metavar="DIR",
                    help="write terrain_<kind>.gif of the best trot on each kind into DIR")
    args = ap.parse_args(argv)
    with ProcessPoolExecutor(max_workers=max(1, args.workers)) as ex:
        sf = [ex.submit(TS.slope_case, d, args.engine, args.duration_s) for d in TS.SLOPE_DEG]
        rf = [ex.submit(TS.rough_case, a, args.engine, args.duration_s) for a in TS.ROUGH_AMPLITUDE_M]
        gf = {}
        if args.gifs is not None:
            args.gifs.mkdir(parents=True, exist_ok=True)
            gf = {k: ex.submit(TS.render_gif, spec, args.gifs / f"terrain_{k}.gif", args.engine)
                  for k, spec in GIF_SPECS.items()}
        slopes = [f.result() for f in sf]
        rough = [f.result() for f in rf]
        for k, f in gf.items():
            p = args.gifs / f"terrain_{k}.gif"
            print(f"[terrain_table] {p}: {f.result()} frames, {p.stat().st_size / 1e6:.2f} MB ({GIF_SPECS[k]})",
                  file=sys.stderr)
    mu = SimConfig().mu_effective
    print(f"## The best trot against slope angle ({args.engine}, trials of {args.duration_s:g} s)\n")
    print("\n".join(TS.slope_table(slopes, mu)))
    print(f"\n## The best trot against roughness ({args.engine}, trials of {args.duration_s:g} s)\n")
    print("\n".join(TS.rough_table(rough)))
    if args.json:
        args.json.write_text(json.dumps({"slopes": slopes, "rough": rough}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
