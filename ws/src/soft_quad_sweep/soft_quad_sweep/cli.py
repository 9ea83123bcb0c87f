"""``soft_quad_sweep`` command line: run / report / optimise / grid / gait-map.

Examples::

    soft_quad_sweep grid                                  # Table IV: 6125 points
    soft_quad_sweep run -o table_iv.parquet               # all cores, resumable
    soft_quad_sweep run -o small.csv --axis rho=0.05,0.06 --axis f=0.8 --fixed D=0.2 --fixed x_d=0.1 --fixed delta_t=.42
    soft_quad_sweep run -o t.parquet --scheduler tcp://10.0.0.5:8786
    soft_quad_sweep run -o t.parquet --slurm --slurm-jobs 8 --slurm-cores 32 --slurm-walltime 04:00:00
    soft_quad_sweep run -o eq20.csv --delta-t-mode eq20 --k-minus-d 0.3333
    soft_quad_sweep run -o table_iv_mujoco.parquet --engine mujoco      # the grid in minutes
    soft_quad_sweep run -o mj.parquet --engine mujoco --confirm pybullet --report rep/
    soft_quad_sweep run -o rough.csv --terrain rough:0.01,seed=3 --axis frequency_hz=0.65,0.8   # on rough ground
    soft_quad_sweep report table_iv.parquet -d report/
    soft_quad_sweep optimise --objective speed --trials 60 --seed 1 -o best_speed.yaml
    soft_quad_sweep gait-map -o gait_map.json --work gait_map_work/   # gait_generator's cmd_vel map

Axes that are not named keep their Table IV values: name them with --axis or
hold them with --fixed. `run` prints the grid size before it starts and, on
a terminal, asks before more than 100 trials (--yes: do not ask).

Exit codes: 0 done, 1 not confirmed, 2 bad input (message on stderr), 130
interrupted (rerun the same command to resume).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
from pathlib import Path

from .gait_map import CRITERIA as GM_CRITERIA
from .grid import GridError, GridSpec, apply_cli_overrides
from .storage import ResultFileError, format_for


def _positive_float(s):
    try:
        v = float(s)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{s!r} is not a number") from None
    if not math.isfinite(v) or v <= 0:
        raise argparse.ArgumentTypeError(f"{s!r} must be a finite number > 0")
    return v


def _nonneg_float(s):
    try:
        v = float(s)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{s!r} is not a number") from None
    if not math.isfinite(v) or v < 0:
        raise argparse.ArgumentTypeError(f"{s!r} must be a finite number >= 0")
    return v


def _positive_int(s):
    try:
        v = int(s)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{s!r} is not an integer") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"{s!r} must be >= 1")
    return v


def _add_grid_args(p):
    g = p.add_argument_group("grid (default: the paper's Table IV, 6125 points)")
    g.add_argument("--grid", metavar="YAML", help="grid definition file (see config/table_iv.yaml)")
    g.add_argument("--axis", action="append", default=[], metavar="NAME=VALUES",
                   help="sweep NAME over VALUES: a,b,c or start:stop:count (SI units; names are "
                        "GaitParams fields or rho, D, x_d, f, delta_t, lambda, omega_d)")
    g.add_argument("--fixed", action="append", default=[], metavar="NAME=VALUE",
                   help="hold NAME at VALUE (removes it from the axes)")
    g.add_argument("--delta-t-mode", choices=["grid", "eq20"], default=None,
                   help="eq20: derive delta_t = tau (k - D) (eq. 20) instead of gridding it")
    g.add_argument("--k", default=None, metavar="VALUES", help="eq20: constant k (or a list = an axis)")
    g.add_argument("--k-minus-d", default=None, metavar="VALUES",
                   help="eq20: k = D + c; default c = 1/3 (reproduces Table IV's delta_t column)")


def _add_trial_args(p):
    t = p.add_argument_group("trials")
    t.add_argument("--duration", type=_positive_float, default=10.0, metavar="S",
                   help="simulated seconds per trial (default 10, as the paper's 10 s runs)")
    t.add_argument("--settle", type=_nonneg_float, default=None, metavar="S",
                   help="settle time before the gait starts (default: run_trial's)")
    t.add_argument("--no-stop-on-fall", action="store_true",
                   help="run fallen trials to the end (default: stop at the fall)")
    t.add_argument("--sim-config", metavar="YAML", help="SimConfig YAML (default: the paper's robot)")
    t.add_argument("--engine", choices=("pybullet", "mujoco"), default=None,
                   help="simulator engine (default: the SimConfig's, pybullet): pybullet is the paper's "
                        "engine, mujoco the same robot several times faster")
    t.add_argument("--terrain", default=None, metavar="SPEC",
                   help="the ground of every trial, KIND[:VALUE][,key=value...] (soft_quad_sim.terrain): "
                        "flat, slope:0.17 (rad), clutter:0.02 (max box height m), rough:0.01 (RMS height m), "
                        "e.g. rough:0.01,seed=3 (default: the SimConfig's, flat)")
    t.add_argument("--trial-fn", default=None, metavar="MODULE:FUNC",
                   help=argparse.SUPPRESS)  # developer hook; default soft_quad_sim.trial:run_trial


def _add_exec_args(p):
    e = p.add_argument_group("execution")
    e.add_argument("-j", "--workers", type=_positive_int, default=None,
                   help="local worker processes (default: all cores)")
    e.add_argument("--backend", choices=["process", "dask", "serial"], default=None,
                   help="default: process, or dask when --scheduler is given")
    e.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                   help="run on this running Dask distributed scheduler (SLURM: see --slurm)")
    e.add_argument("--no-progress", action="store_true", help="no progress bar")


#: --slurm-* option -> SlurmOptions field
SLURM_FIELDS = {"slurm_partition": "partition", "slurm_jobs": "jobs", "slurm_cores": "cores",
                "slurm_memory": "memory", "slurm_walltime": "walltime", "slurm_account": "account",
                "slurm_prologue": "prologue", "slurm_log_dir": "log_dir",
                "slurm_interface": "interface"}


def _add_slurm_args(p):
    from .slurm import SlurmOptions

    d = SlurmOptions()
    s = p.add_argument_group(
        "SLURM (--slurm: Dask workers as SLURM batch jobs through dask-jobqueue; run on a login "
        "node or inside an sbatch job; jobs that end are replaced; a rerun resumes)")
    s.add_argument("--slurm", action="store_true",
                   help="run the trials on Dask workers submitted with sbatch (one worker process "
                        "per core, one thread each)")
    s.add_argument("--slurm-partition", metavar="NAME", default=None,
                   help="partition of the worker jobs (default: the cluster's default partition)")
    s.add_argument("--slurm-jobs", type=_positive_int, default=None, metavar="N",
                   help=f"worker jobs kept running (default {d.jobs})")
    s.add_argument("--slurm-cores", type=_positive_int, default=None, metavar="N",
                   help=f"cores per job = worker processes per job (default {d.cores})")
    s.add_argument("--slurm-memory", metavar="SIZE", default=None,
                   help="memory per job, e.g. 16GB or 2GiB (default: 2 GiB per core)")
    s.add_argument("--slurm-walltime", metavar="HH:MM:SS", default=None,
                   help=f"time limit of each job, SLURM's format (default {d.walltime})")
    s.add_argument("--slurm-account", metavar="NAME", default=None,
                   help="account charged (sbatch -A; default: yours)")
    s.add_argument("--slurm-prologue", metavar="LINE", action="append", default=None,
                   help="shell line a job runs before its workers start (repeatable; default: "
                        "source the workspace's scripts/env.sh this command runs from)")
    s.add_argument("--slurm-log-dir", metavar="DIR", default=None,
                   help="worker job logs (default: OUTPUT-NAME.slurm-logs/ next to the output)")
    s.add_argument("--slurm-interface", metavar="IFACE", default=None,
                   help="network interface the workers reach this client on, e.g. ib0 "
                        "(default: the host's address)")


def slurm_options(args):
    """The SlurmOptions of ``run``'s arguments (None without --slurm); bad combinations raise GridError."""
    given = [k for k in SLURM_FIELDS if getattr(args, k, None) is not None]
    if not args.slurm:
        if given:
            raise GridError(f"--{given[0].replace('_', '-')} needs --slurm")
        return None
    if args.scheduler:
        raise GridError("--slurm starts its own scheduler: drop --scheduler")
    if args.backend is not None:
        raise GridError("--slurm is a backend of its own: drop --backend")
    if args.workers is not None:
        raise GridError("-j/--workers sets local processes; with --slurm use --slurm-jobs and --slurm-cores")
    from .slurm import SlurmOptions
    opts = SlurmOptions(**{f: getattr(args, k) for k, f in SLURM_FIELDS.items() if getattr(args, k) is not None})
    return opts.validate()


def build_grid(args) -> GridSpec:
    grid = GridSpec.from_yaml(args.grid) if args.grid else GridSpec.table_iv()
    if args.delta_t_mode or args.k is not None or args.k_minus_d is not None:
        grid.set_delta_t(args.delta_t_mode or "eq20", k=args.k, k_minus_d=args.k_minus_d)
    return apply_cli_overrides(grid, args.axis, args.fixed)


def trial_settings(args) -> dict:
    s = {"duration_s": args.duration, "stop_on_fall": not args.no_stop_on_fall,
         "settle_s": args.settle, "sim_config": None}
    if args.sim_config:
        from soft_quad_sim.config import SimConfig
        try:
            s["sim_config"] = SimConfig.from_yaml(args.sim_config).to_dict()
        except (OSError, ValueError, TypeError) as e:
            raise GridError(f"--sim-config {args.sim_config}: {e}") from None
    if args.engine:
        from .two_stage import settings_with_engine
        s = settings_with_engine(s, args.engine)
    if getattr(args, "terrain", None):
        s = settings_with_terrain(s, args.terrain)
    if args.trial_fn:
        s["trial_fn"] = args.trial_fn
    return s


def settings_with_terrain(settings: dict, spec: str) -> dict:
    """The trial settings with ``SimConfig.terrain`` set from a terrain spec (GridError if it is bad)."""
    from soft_quad_sim.config import SimConfig
    from soft_quad_sim.terrain import parse_spec

    try:
        terrain = parse_spec(spec)
    except ValueError as e:
        raise GridError(f"--terrain: {e}") from None
    base = settings.get("sim_config")
    cfg = SimConfig.from_dict(base) if isinstance(base, dict) else SimConfig()
    cfg.terrain = terrain
    cfg.validate()
    return {**settings, "sim_config": cfg.to_dict()}


#: `run` asks before a grid larger than this when it is attached to a terminal
CONFIRM_ABOVE_POINTS = 100


def describe_grid(grid) -> str:
    """``250 points = rho[2] x D[5] x ...`` with the axes that kept their Table IV values named."""
    from .paper import LABELS

    axes = " x ".join(f"{LABELS.get(n, (n,))[0]}[{len(v)}]" for n, v in grid.axes.items())
    return f"{len(grid)} points = {axes}; delta_t: {grid.delta_t_mode}"


def cmd_grid(args) -> int:
    grid = build_grid(args)
    print(describe_grid(grid))
    if args.list:
        for i, p in enumerate(grid.points()):
            print(i, json.dumps(p, sort_keys=True))
    if args.write:
        import yaml
        Path(args.write).write_text(yaml.safe_dump(grid.to_dict(), sort_keys=False))
        print(f"wrote {args.write}")
    return 0


def cmd_run(args) -> int:
    from .executor import run_sweep

    format_for(args.output)  # fail before any work on a bad name
    grid = build_grid(args)
    settings = trial_settings(args)
    slurm = slurm_options(args)
    if slurm is not None:
        from .slurm import require_sbatch
        require_sbatch()
    backend = "slurm" if slurm else args.backend or ("dask" if args.scheduler else "process")
    if args.scheduler and backend != "dask":
        raise GridError("--scheduler needs --backend dask (or no --backend)")
    where = f", {args.scheduler}" if args.scheduler else f", {slurm.describe()}" if slurm else ""
    print(f"sweep: {describe_grid(grid)} -> {args.output} ({backend}{where}); "
          f"trial {settings['duration_s']} s", file=sys.stderr, flush=True)
    if args.confirm_top is not None and not args.confirm:
        raise GridError("--confirm-top needs --confirm ENGINE")
    confirm_out = None
    if args.confirm:
        from .two_stage import confirm_output_path, settings_with_engine
        confirm_out = Path(args.confirm_output) if args.confirm_output else confirm_output_path(args.output,
                                                                                                  args.confirm)
        format_for(confirm_out)
        confirm_settings = settings_with_engine(settings, args.confirm)
    if not confirm(len(grid), args):
        print("sweep: not started (answer y, or pass --yes; --fixed NAME=VALUE holds an axis)",
              file=sys.stderr)
        return 1
    run_kw = dict(backend=backend, workers=args.workers, scheduler=args.scheduler,
                  progress=not args.no_progress, mp_context=args.mp_context, slurm=slurm)
    points = list(grid.points())
    if args.shuffle is not None:
        # a seeded order: the keys do not depend on it (resuming works), and a run stopped part-way
        # is a uniform sample of the grid rather than its first axes' low values
        import random
        random.Random(args.shuffle).shuffle(points)
    summary = run_sweep(points, settings, args.output, limit=args.limit, **run_kw)
    print(summary.text())
    if summary.interrupted:
        return 130
    if args.confirm:
        from .two_stage import select_for_confirmation
        if args.limit is not None and summary.total > summary.skipped + summary.ran:
            print("confirmation skipped: the screen is not complete (--limit); rerun to go on", file=sys.stderr)
            return 0
        points = select_for_confirmation(args.output, top=args.confirm_top)
        what = f"the {len(points)} fastest stable" if args.confirm_top is not None else f"all {len(points)} stable"
        print(f"confirm: {what} gaits in {args.confirm} -> {confirm_out}", file=sys.stderr)
        csum = run_sweep(points, confirm_settings, confirm_out, **run_kw)
        print("confirm: " + csum.text())
        if csum.interrupted:
            return 130
    if args.report:
        from .report import make_report
        make_report(args.output, args.report, confirm=confirm_out)
        print(f"report: {args.report}/report.md")
    return 0


def confirm(points: int, args) -> bool:
    """On a terminal, ask before a grid of more than CONFIRM_ABOVE_POINTS points (not with --yes)."""
    if args.yes or args.limit is not None and args.limit <= CONFIRM_ABOVE_POINTS:
        return True
    if points <= CONFIRM_ABOVE_POINTS or not (sys.stdin.isatty() and sys.stderr.isatty()):
        return True
    print(f"sweep: {points} trials (more than {CONFIRM_ABOVE_POINTS}); axes not named with --axis keep "
          f"their Table IV values. Run them? [y/N] ", end="", file=sys.stderr, flush=True)
    try:
        answer = sys.stdin.readline()
    except (OSError, KeyboardInterrupt):
        return False
    return answer.strip().lower() in ("y", "yes")


def cmd_report(args) -> int:
    from soft_quad_core.gait_class import Thresholds

    from .report import make_report

    try:
        th = Thresholds.from_dict({**Thresholds().to_dict(), **dict(_kv(x) for x in args.threshold)})
    except (TypeError, ValueError) as e:
        raise GridError(f"--threshold: {e}") from None
    rep = make_report(args.results, args.dir, min_speed_mps=args.min_speed, top=args.top,
                      heatmaps=not args.no_heatmaps, confirm=args.confirm, criterion=args.criterion,
                      thresholds=th, title=args.title, preamble=args.note)
    print(rep["markdown"] if args.print else f"wrote {args.dir}/report.md, report.json and "
          f"{len(rep['heatmaps'])} heatmaps")
    return 0


def _kv(s: str):
    k, sep, v = s.partition("=")
    if not sep:
        raise GridError(f"--threshold {s!r}: expected NAME=VALUE")
    try:
        return k.strip(), float(v)
    except ValueError:
        raise GridError(f"--threshold {s!r}: {v!r} is not a number") from None


def cmd_optimise(args) -> int:
    from .optimise import optimise

    settings = trial_settings(args)
    res = optimise(objective=args.objective, n_trials=args.trials, seed=args.seed,
                   settings=settings, output_yaml=args.output, workdir=args.workdir,
                   workers=args.workers or 1, bounds=args.bound, fixed=args.fixed,
                   delta_t_mode=args.delta_t_mode or "grid", progress=not args.no_progress,
                   min_speed_mps=args.min_speed)
    print(json.dumps(res["summary"], indent=2, sort_keys=True))
    s = res["summary"]
    print(f"optimise: best {s['best'] or 'none (no stable gait)'} over {s['trials']} trials"
          + (f" -> {s['output']}" if s.get("output") else ""), file=sys.stderr)
    return 0 if res["best"] is not None else 1


def cmd_gait_map(args) -> int:
    import shlex

    from . import gait_map as GM
    from .executor import run_sweep
    from .storage import read_rows

    if args.quick:
        speeds, levers, bends = GM.QUICK["speed_settings"], GM.QUICK["turn_levers"], GM.QUICK["bends"]
    else:
        speeds, levers, bends = GM.SPEED_SETTINGS, GM.TURN_LEVERS, GM.BEND_LEVELS_RAD
    points = GM.grid_points(speeds, levers, bends, backward=not args.quick, reference=not args.quick)
    settings = {"duration_s": args.duration, "stop_on_fall": True, "settle_s": None, "sim_config": None,
                "trial_fn": GM.TRIAL_FN}
    if args.sim_config:
        from soft_quad_sim.config import SimConfig
        try:
            settings["sim_config"] = SimConfig.from_yaml(args.sim_config).to_dict()
        except (OSError, ValueError, TypeError) as e:
            raise GridError(f"--sim-config {args.sim_config}: {e}") from None
    work = Path(args.work)
    work.mkdir(parents=True, exist_ok=True)
    trials = work / "trials.csv"
    print(f"gait-map: {len(points)} trials of {args.duration:g} s -> {trials} (resumable), then {args.output}",
          file=sys.stderr)
    summary = run_sweep(points, settings, trials, backend="serial" if args.workers == 1 else "process",
                        workers=args.workers, progress=not args.no_progress)
    print(summary.text(), file=sys.stderr)
    if summary.interrupted:
        return 130
    from .evaluate import settings_for_key, settings_hash
    want = settings_hash(settings_for_key(settings))
    rows = [r for r in read_rows(trials) if r.get("settings_hash") == want]
    doc = GM.build_map(rows, speeds, levers, {
        "command": "soft_quad_sweep " + " ".join(shlex.quote(a) for a in args.argv),
        "duration_s": args.duration, "sim_config": settings["sim_config"] or "SimConfig() defaults",
        "engine": (settings["sim_config"] or {}).get("engine", "pybullet"),
        "commit": GM.git_commit(Path(__file__).resolve().parent)}, criterion=args.criterion)
    out = Path(args.output)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(doc, indent=1, sort_keys=False) + "\n")
    from soft_quad_gait.gait_map import GaitMap, GaitMapError
    try:
        gm = GaitMap(doc, source=str(out))
    except GaitMapError as e:
        print(f"soft_quad_sweep: the measured map is not usable: {e}", file=sys.stderr)
        return 1
    print(f"wrote {out}\n{gm.describe()}\n\n{gm.envelope.table()}")
    return 0


def make_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="soft_quad_sweep", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)

    p = sub.add_parser("grid", help="show (or write) the grid a run would evaluate")
    _add_grid_args(p)
    p.add_argument("--list", action="store_true", help="print every point")
    p.add_argument("--write", metavar="YAML", help="write the grid definition")
    p.set_defaults(func=cmd_grid)

    p = sub.add_parser("run", help="evaluate a grid with the trial API, resumable")
    _add_grid_args(p)
    _add_trial_args(p)
    _add_exec_args(p)
    _add_slurm_args(p)
    p.add_argument("-o", "--output", required=True, metavar="FILE",
                   help="results: NAME.csv (one file) or NAME.parquet (a directory of parts); "
                        "an existing file is resumed")
    p.add_argument("--limit", type=_positive_int, default=None, help="run at most N remaining trials")
    p.add_argument("-y", "--yes", action="store_true",
                   help=f"do not ask before more than {CONFIRM_ABOVE_POINTS} trials on a terminal")
    p.add_argument("--report", metavar="DIR", help="write the report to DIR when done")
    p.add_argument("--shuffle", type=int, default=None, metavar="SEED",
                   help="run the points in an order shuffled with SEED (a run stopped part-way is then a "
                        "uniform sample of the grid; resuming works with any order)")
    c = p.add_argument_group("two-stage sweep (screen in --engine, confirm in another engine)")
    c.add_argument("--confirm", choices=("pybullet", "mujoco"), default=None, metavar="ENGINE",
                   help="after the run, re-run its stable gaits in ENGINE (pybullet or mujoco); the "
                        "report marks the gaits stable in both")
    c.add_argument("--confirm-top", type=_positive_int, default=None, metavar="N",
                   help="confirm only the N fastest stable gaits")
    c.add_argument("--confirm-output", metavar="FILE", default=None,
                   help="results of the confirmation (default: <output>.confirm-<ENGINE>.<ext>)")
    p.add_argument("--mp-context", choices=["forkserver", "spawn", "fork"], default=None,
                   help=argparse.SUPPRESS)
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("report", help="Table V-style stable region, fastest gaits, heatmaps")
    p.add_argument("results", help="a result file of `run`")
    p.add_argument("-d", "--dir", default="sweep_report", help="output directory")
    p.add_argument("--min-speed", type=_nonneg_float, default=None, metavar="M/S",
                   help="a stable gait must also move forward at least this fast (default 0.02)")
    p.add_argument("--top", type=_positive_int, default=10, help="fastest stable gaits listed")
    p.add_argument("--no-heatmaps", action="store_true")
    p.add_argument("--confirm", metavar="FILE", default=None,
                   help="results of a confirmation run (run --confirm): mark the gaits stable in both engines")
    p.add_argument("--criterion", choices=["auto", "trot", "outcome"], default="auto",
                   help="stable = classified trot by soft_quad_core.gait_class (trot), or outcome ok and "
                        "--min-speed (outcome); auto: trot when the rows carry the gait-class quantities")
    p.add_argument("--threshold", action="append", default=[], metavar="NAME=VALUE",
                   help="a gait_class.Thresholds field for the trot criterion (SI units; default its defaults)")
    p.add_argument("--title", default=None, help="the report's heading (markdown, default '# Sweep report: FILE')")
    p.add_argument("--note", default=None, help="a paragraph under the heading (how the results were made)")
    p.add_argument("--print", action="store_true", help="print the markdown report")
    p.set_defaults(func=cmd_report)

    p = sub.add_parser("optimise", aliases=["optimize"],
                       help="Optuna search for the fastest stable trot or the lowest CoT")
    _add_trial_args(p)
    p.add_argument("--objective", choices=["speed", "cot"], default="speed",
                   help="speed: maximise the mean forward speed [m/s] of a stable trot; cot: minimise "
                        "its cost of transport E/(m g d) [-] (energy from the supply model); "
                        "default speed")
    p.add_argument("--trials", type=_positive_int, default=50,
                   help="gaits evaluated, each one simulated trial (default 50)")
    p.add_argument("--seed", type=int, default=0,
                   help="seed of the TPE sampler: the same seed, -j, trials, bounds and settings "
                        "give the same study (default 0)")
    p.add_argument("-j", "--workers", type=_positive_int, default=None,
                   help="trials evaluated in parallel per batch (results depend on it; default 1)")
    p.add_argument("--bound", action="append", default=[], metavar="NAME=LO:HI",
                   help="search range of a parameter (SI); default: the paper's Sec. IV-C ranges")
    p.add_argument("--fixed", action="append", default=[], metavar="NAME=VALUE",
                   help="hold NAME at VALUE (SI) instead of searching it")
    p.add_argument("--delta-t-mode", choices=["grid", "eq20"], default=None,
                   help="eq20: search k - D instead of delta_t")
    p.add_argument("--min-speed", type=_nonneg_float, default=None, metavar="M/S",
                   help="a stable gait must also move forward at least this fast (default 0.02)")
    p.add_argument("-o", "--output", default="best_gait.yaml",
                   help="gait_generator parameter YAML of the best gait (default best_gait.yaml)")
    p.add_argument("--workdir", default=None,
                   help="keeps every evaluated trial (trials.csv; reused on a rerun)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_optimise)

    p = sub.add_parser("gait-map", help="measure the cmd_vel gait map of gait_generator (speed x turn levers)",
                       description="Sweep the gait map's levers (speed settings x differential stride x body "
                                   "bend, backward walking, the paper's eq. 24 turns for reference) with the "
                                   "trial API and write the map (soft_quad_gait/data/gait_map_pybullet.json "
                                   "format). Resumable: rerun the same command after an interruption.")
    p.add_argument("-o", "--output", required=True, metavar="JSON", help="the map file to write")
    p.add_argument("--work", default="gait_map_work", metavar="DIR",
                   help="keeps every trial (trials.csv; reused on a rerun; default gait_map_work/)")
    p.add_argument("--duration", type=_positive_float, default=14.0, metavar="S",
                   help="simulated seconds per trial (default 14; measured over the last whole cycles)")
    p.add_argument("--sim-config", metavar="YAML", help="SimConfig YAML (default: the paper's robot)")
    p.add_argument("-j", "--workers", type=_positive_int, default=None,
                   help="local worker processes (default: all cores)")
    p.add_argument("--quick", action="store_true", help="a 10-trial grid (tests, a smoke check)")
    p.add_argument("--criterion", choices=GM_CRITERIA, default="gait_class",
                   help="which trials the map may use: gait_class = labelled 'trot' by "
                        "soft_quad_core.gait_class (default); outcome = ended ok (no fall, no instability)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_gait_map)
    return ap


def main(argv=None) -> int:
    ap = make_parser()
    args = ap.parse_args(argv)
    args.argv = list(sys.argv[1:] if argv is None else argv)
    try:
        return args.func(args)
    except (GridError, ValueError, ResultFileError) as e:
        print(f"soft_quad_sweep: error: {e}", file=sys.stderr)
        return 2
    except ModuleNotFoundError as e:
        print(f"soft_quad_sweep: error: {e} (is the workspace sourced? "
              f"`source scripts/env.sh`)", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        try:
            sys.stdout = open(os.devnull, "w")
        except OSError:
            pass
        return 0


if __name__ == "__main__":
    sys.exit(main())
