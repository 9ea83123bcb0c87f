"""The main job: the whole soft_quad graph in simulation, one command.

Starts the graph of :mod:`.sim_graph` (the launch file's graph too): ``sim``
(headless PyBullet, publishing ``/clock``), ``gait_generator``, ``pneumatics``
(sim backend), ``energy_monitor`` and ``recorder``, as separate processes on
sim time, each with its package's parameter file; runs for ``--duration-s``
of sim time (the sim holds there, and the run ends once the energy monitor
has integrated the supply samples up to that time, so the bag and the energy
end at the same sim time in every run); stops everything cleanly (SIGINT to every node together,
the recorder once the others have exited, so it closes the bag last); then summarises the bag
beside the paper's numbers and writes
``runs/<timestamp>/``:

* ``bag/``           the rosbag2 (MCAP) bag of every topic of the graph
* ``summary.json``   the analysis summary plus the paper's figures
* ``plots/*.png``    XY path, speed, power, limb curves, pressures
* ``gait.gif``       the gait, rendered headless: by the sim node while it runs in real time,
                     from the bag's odom and joint_states after a ``--fast`` run
* ``graph.log``      every node's output, prefixed with its name

The equivalent on a full ROS 2 install is ``ros2 launch soft_quad_bringup
soft_quad_sim.launch.py`` (the same graph, without the fixed duration and the
summary).
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import threading
import time
from datetime import datetime
from pathlib import Path

from soft_quad_core import constants as C

from . import sim_graph
from .graph import GraphError, GraphRunner, NodeSpec

#: The paper's figures the run is compared with (Tables VI, VII, Sec. V-C, V-G, Table II).
PAPER = {
    "peak_speed_pybullet_cm_s": 100.0 * C.SPEED_PYBULLET_MPS,   # Table VI (a peak speed: Sec. VI)
    "peak_speed_prototype_cm_s": 100.0 * C.SPEED_PROTOTYPE_MPS,  # Table VI
    "peak_speed_prototype_bl_s": C.SPEED_PROTOTYPE_BL_PER_S,     # abstract, Sec. VI
    "body_length_m": C.BODY_LENGTH_M,
    "cost_of_transport": C.COST_OF_TRANSPORT_PROTOTYPE,
}

PROFILES = ("trot", "turn-left", "turn-right", "crawl")
#: after the sim reached its end, wait at most this long [wall s] for the energy monitor to catch up
DRAIN_TIMEOUT_S = 10.0

#: which options each profile uses; any other gait option is refused for it
PROFILE_OPTIONS = {
    "trot": {"frequency_hz"},
    "turn-left": {"frequency_hz", "turn_radius_cm"},
    "turn-right": {"frequency_hz", "turn_radius_cm"},
    "crawl": {"frequency_hz", "omega_d"},
}
#: the gait options of the command line, their default and the GaitParams field they set
GAIT_OPTIONS = {
    "turn_radius_cm": ("--turn-radius-cm", 40.0, "turn_radius_m"),
    "omega_d": ("--omega-d", math.pi / 2, "omega_d_rad"),
    "frequency_hz": ("--frequency-hz", None, "frequency_hz"),
}


def gait_overrides(args) -> dict:
    """gait_generator settings (graph arguments) for the chosen profile."""
    p: dict = {}
    if args.profile == "trot":
        p["gait"] = "trot"
    elif args.profile in ("turn-left", "turn-right"):
        # The paper's turning experiments (Fig. 11, Table VII): inner stride
        # rho_I = 4 cm, and eq. (24) with the heel distance d = 8 cm that its
        # worked example implies (rho_O = 6 cm at lambda = 40 cm); see the
        # soft_quad_gait README for why d from the kinematics differs.
        p["gait"] = "trot"
        r = abs(args.turn_radius_cm) / 100.0
        p["turn_radius_m"] = r if args.profile == "turn-left" else -r
        p["stride_radius_m"] = 0.04
        p["heel_offset_m"] = 0.08
    elif args.profile == "crawl":
        # the crawl in its default posture (x_d = 7 cm, rho = 10 cm: the swing arc clears the
        # body, which rests on its belly while all four limbs swing at small omega_d); see the
        # soft_quad_gait README
        from soft_quad_gait.gaits import CRAWL_POSTURE
        p["gait"] = "crawl"
        p["omega_d_rad"] = float(args.omega_d)
        p.update(CRAWL_POSTURE)
    if args.frequency_hz is not None:
        p["frequency_hz"] = float(args.frequency_hz)
    return p


def gait_file_parameters() -> dict:
    """The GaitParams fields set in gait_generator's own parameter file (what the node starts from)."""
    from dataclasses import fields

    import yaml

    from soft_quad_gait.gaits import GaitParams

    names = {f.name for f in fields(GaitParams)}
    out: dict = {}
    f = sim_graph.config_file("soft_quad_gait", "gait_generator")
    if f.is_file():
        doc = yaml.safe_load(f.read_text()) or {}
        for key in ("/**", "gait_generator"):
            params = (doc.get(key) or {}).get("ros__parameters") or {}
            out.update({k: v for k, v in params.items() if k in names})
    return out


def effective_gait(args):
    """The GaitParams the gait generator will run: its parameter file, then this run's overrides.

    Validated by the gait library itself (``soft_quad_gait.gaits.validate_params``:
    Table IV's ranges, reachability, turn limits); raises its GaitError.
    """
    from soft_quad_gait.gaits import GaitParams, validate_params

    params = GaitParams.from_dict({**gait_file_parameters(), **gait_overrides(args)})
    validate_params(params)
    return params


def graph_values(args, out_dir: Path) -> dict:
    """The graph arguments (:data:`.sim_graph.ARGS`) of this run."""
    gait = gait_overrides(args)
    # the effective gait parameters go into the bag, so that the analysis can tell the
    # commanded parameters (D, f, ...) from what it measures
    effective = effective_gait(args).to_dict()
    meta = ([f"profile={args.profile}", f"duration_s={args.duration_s:g}", f"engine={args.engine}",
             f"terrain={args.terrain}"]
            + [f"{k}={v}" for k, v in effective.items()])
    return {**gait, "engine": args.engine, "terrain": args.terrain, "real_time_factor": 0.0 if args.fast else 1.0,
            "end_time_s": float(args.duration_s), "gui": bool(args.gui),
            # real time: the sim renders the GIF while it runs (real time leaves it the wall time);
            # --fast: rendered from the bag afterwards (render_gif_from_bag), the graph renders nothing
            "video": str(out_dir / "gait.gif") if args.video and not args.fast else "", "record": True,
            "bag": str(out_dir / "bag"), "metadata": meta,
            "foxglove": bool(getattr(args, "foxglove", False)),
            "foxglove_port": int(getattr(args, "foxglove_port", 8765)),
            "foxglove_host": str(getattr(args, "foxglove_host", "127.0.0.1"))}


def render_gif_from_bag(bag: Path, path: Path, workers: int | None = None) -> int:
    """``gait.gif`` from the bag's ``odom`` and ``joint_states`` (:mod:`soft_quad_sim.replay`); returns the frames.

    ``workers``: rendering processes (default: one per core, at most 2).
    """
    import bisect

    import numpy as np

    from soft_quad_analysis.summary import T_ODOM, BagData
    from soft_quad_sim import replay

    d = BagData(bag, topics=[T_ODOM, ("joint_states", "sensor_msgs/msg/JointState")])
    od, js = d.msgs["odom"], d.msgs["joint_states"]
    if not od or not js:
        raise RuntimeError(f"{bag} has no odom or no joint_states to render")
    t_odom = [t for t, _, _ in od]

    def states():
        for i in replay.frame_indices([t for t, _, _ in js], replay.DEFAULT_FPS):
            t, _, m = js[i]
            pose = od[max(0, bisect.bisect_right(t_odom, t + 1e-9) - 1)][2].pose.pose
            p, o = pose.position, pose.orientation
            yield (p.x, p.y, p.z), (o.x, o.y, o.z, o.w), dict(zip(m.name, np.asarray(m.position, float)))
    if workers is None:
        workers = min(2, os.cpu_count() or 1)
    return replay.render_gif(states(), path, replay.DEFAULT_FPS, workers=workers)


class GifAfterRun:
    """``--fast``: ``gait.gif`` rendered from the bag in a thread (its frames in worker processes) while
    the main job summarises and plots the bag; :meth:`report` waits for it and says how long it took."""

    def __init__(self, bag: Path, path: Path):
        self.t0 = time.monotonic()
        self.result: tuple[str, object] | None = None
        self.thread = threading.Thread(target=self._run, args=(bag, path), daemon=True)
        self.thread.start()

    def _run(self, bag, path):
        try:
            self.result = ("ok", render_gif_from_bag(bag, path))
        except Exception as e:  # noqa: BLE001 - the GIF is a convenience, like the plots
            self.result = ("error", e)
        self.wall_s = time.monotonic() - self.t0

    def report(self) -> None:
        self.thread.join()
        kind, value = self.result or ("error", "no result")
        if kind == "ok":
            print(f"[main_job] gait.gif: {value} frames rendered from the bag in {self.wall_s:.1f} s "
                  f"(--fast renders after the run, beside the summary; --no-video leaves it out)")
        else:
            print(f"[main_job] warning: gait.gif failed: {value}", file=sys.stderr)


def build_graph(args, out_dir: Path) -> list[NodeSpec]:
    """The graph of :mod:`.sim_graph` (the launch file's too) with this run's settings.

    ``--trace``: the sim and the gait generator also write their lockstep
    traces into the run folder (``trace_sim.csv``, ``trace_gait_generator.csv``).
    """
    specs = sim_graph.nodes(graph_values(args, out_dir))
    if getattr(args, "trace", False):
        for s in specs:
            if s.name in ("sim", "gait_generator"):
                s.params["trace_path"] = str(out_dir / f"trace_{s.name}.csv")
    return specs


class SimClockWatcher:
    """Follows ``/clock`` (rclpy, best effort) and the stamps of ``energy`` from the runner's own process."""

    def __init__(self):
        import rclpy
        from rclpy.context import Context
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from rosgraph_msgs.msg import Clock

        from soft_quad_core.rosnode import make_executor
        from soft_quad_msgs.msg import EnergyState

        self.ctx = Context()
        rclpy.init(context=self.ctx)
        self.node = rclpy.create_node("main_job_clock_watcher", context=self.ctx)
        self.sim_time_s: float | None = None
        self.first_wall: float | None = None
        self.first_sim_s: float | None = None
        # what rclpy's own TimeSource uses for /clock: best effort, depth 1
        qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
        self.node.create_subscription(Clock, "/clock", self._on_clock, qos)
        self.energy_stamp_s: float | None = None     # newest EnergyState stamp (sample time) [s]
        self.node.create_subscription(EnergyState, "energy", self._on_energy, 100)
        self.ex = make_executor(self.ctx)
        self.ex.add_node(self.node)
        self._stop = False
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _on_clock(self, msg) -> None:
        self.sim_time_s = msg.clock.sec + 1e-9 * msg.clock.nanosec
        if self.first_wall is None:
            self.first_wall = time.monotonic()
            self.first_sim_s = self.sim_time_s

    def _on_energy(self, msg) -> None:
        t = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        if self.energy_stamp_s is None or t > self.energy_stamp_s:
            self.energy_stamp_s = t

    def _spin(self) -> None:
        while not self._stop and self.ctx.ok():
            self.ex.spin_once(timeout_sec=0.05)

    def close(self) -> None:
        import rclpy
        self._stop = True
        self.thread.join(timeout=2)
        self.ex.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.ctx)


class RunTiming:
    """How fast the graph ran: the achieved real-time factor and each node's CPU per simulated second.

    The run is timed from the first ``/clock`` the main job sees (the sim has
    started stepping: start-up is over) to the moment sim time reaches the
    duration, so start-up and shutdown are not in the figure.
    """

    def __init__(self):
        self.t0 = time.monotonic()
        self.start: tuple[float, float] | None = None      # (wall, sim) at the first /clock
        self.end: tuple[float, float] | None = None        # (wall, sim) when the duration was reached
        self.cpu_start: dict[str, float] = {}
        self.cpu_end: dict[str, float] = {}
        self.total_wall_s = 0.0

    def figures(self) -> dict:
        out = {"total_wall_s": self.total_wall_s}
        if self.start is None or self.end is None:
            return out
        wall = self.end[0] - self.start[0]
        sim = self.end[1] - self.start[1]
        out.update({"startup_wall_s": self.start[0] - self.t0, "run_wall_s": wall, "run_sim_s": sim,
                    "real_time_factor": sim / wall if wall > 0 else float("nan")})
        if sim > 0 and self.cpu_end:
            out["cpu_s_per_sim_s"] = {k: (v - self.cpu_start.get(k, 0.0)) / sim for k, v in self.cpu_end.items()}
        return out

    def report(self, fast: bool) -> str:
        f = self.figures()
        if "real_time_factor" not in f:
            return f"[main_job] {f['total_wall_s']:.1f} s of wall time (the sim never started)"
        target = "as fast as possible" if fast else "real time, target 1.00x"
        line = (f"[main_job] {f['run_sim_s']:.2f} s of sim time in {f['run_wall_s']:.2f} s of wall time: "
                f"{f['real_time_factor']:.2f}x real time ({target}); start-up {f['startup_wall_s']:.1f} s, "
                f"total {f['total_wall_s']:.1f} s")
        cpu = f.get("cpu_s_per_sim_s")
        if cpu:
            line += ("\n[main_job] CPU per simulated second: "
                     + ", ".join(f"{k} {v:.3f} s" for k, v in sorted(cpu.items(), key=lambda kv: -kv[1]))
                     + f" (sum {sum(cpu.values()):.3f} s)")
        return line


def _num(d: dict, *path, default=float("nan")) -> float:
    for k in path:
        if not isinstance(d, dict) or d.get(k) is None:
            return default
        d = d[k]
    try:
        return float(d)
    except (TypeError, ValueError):
        return default


def terrain_summary(summary: dict, spec: str) -> dict:
    """The ground of the run and base_link's progress over it: up the incline and height gained
    (``soft_quad_core.measures.slope_progress`` between the mean odom positions of the first and the
    last second; the speed divides by the time between those windows' centres)."""
    from soft_quad_core.measures import slope_progress
    from soft_quad_sim.terrain import parse_spec

    t = parse_spec(spec)
    out = {"spec": t.spec(), "kind": t.kind, "slope_rad": t.slope_rad if t.kind == "slope" else 0.0,
           "uphill_rad": t.uphill_rad, "slope_progress_m": None, "slope_speed_mps": None, "height_gained_m": None}
    m = summary.get("motion") or {}
    if m.get("start_xyz_m") and m.get("end_xyz_m"):
        prog, dz = slope_progress([m["start_xyz_m"], m["end_xyz_m"]], out["slope_rad"], t.uphill_rad)
        T = (m.get("duration_s") or 0.0) - 1.0
        out.update(slope_progress_m=prog, height_gained_m=dz, slope_speed_mps=prog / T if T > 0 else None)
    return out


def terrain_line(t: dict) -> str:
    """One line of the run's progress over its ground (:func:`terrain_summary`)."""
    def cm(v, spec=".1f"):
        return "—" if v is None else format(100.0 * v, spec)
    return (f"  terrain {t['spec']}: base_link moved {cm(t['slope_progress_m'])} cm up the ground plane "
            f"({cm(t['slope_speed_mps'], '.2f')} cm/s), height gained {cm(t['height_gained_m'])} cm\n")


def headline(summary: dict) -> dict:
    """The figures the main job prints, all from the analysis summary of the bag.

    The measures are those of ``soft_quad_core.measures`` on the bag's ``odom``
    (``base_link``): the peak speed over a 30 fps video's frame period (what
    Table VI reports, Sec. V-C/VI) and over 1/60 s, the net speed along the
    initial heading, the path-length speed, and for turns the mean yaw rate,
    the achieved turn radius and the peak / mean angular speed per turn radius
    (Table VII's figure is the peak one). ``soft_quad_analysis summary`` on the
    run's bag gives the same numbers.
    """
    m = ("motion",)
    return {
        "peak_speed_cm_s": 100.0 * _num(summary, *m, "peak_speed_mps"),
        "peak_speed_bl_s": _num(summary, *m, "peak_speed_bl_per_s"),
        "peak_speed_60hz_cm_s": 100.0 * _num(summary, *m, "peak_speed_60hz_mps"),
        "peak_window_s": _num(summary, *m, "window_s"),
        "net_speed_cm_s": 100.0 * _num(summary, *m, "net_speed_mps"),
        "net_speed_bl_s": _num(summary, *m, "net_speed_bl_per_s"),
        "path_length_speed_cm_s": 100.0 * _num(summary, *m, "path_length_speed_mps"),
        "net_displacement_m": _num(summary, *m, "net_displacement_m"),
        "mean_yaw_rate_radps": _num(summary, *m, "mean_yaw_rate_radps"),
        "turn_radius_achieved_m": _num(summary, *m, "turn_radius_achieved_m"),
        "turn_radius_commanded_m": _num(summary, *m, "turn_radius_commanded_m"),
        "peak_angular_speed_per_turn_radius": _num(summary, *m, "peak_angular_speed_per_turn_radius"),
        "mean_angular_speed_per_turn_radius": _num(summary, *m, "mean_angular_speed_per_turn_radius"),
        "energy_j": _num(summary, "energy", "energy_j"),
        "energy_per_m_j": (_num(summary, "energy", "energy_j") / _num(summary, *m, "net_displacement_m")
                           if _num(summary, *m, "net_displacement_m") > 0 else float("nan")),
        "mean_power_w": _num(summary, "energy", "mean_power_w"),
        "cost_of_transport": _num(summary, "energy", "cost_of_transport"),
    }


def paper_figures(args, params) -> tuple[dict, str]:
    """The paper's figures for this run's gait, and the line that says where they come from.

    trot: Table VI (peak speed) and Table VIII's Trotting_1 (energy over 3.0 m, prototype) when
    the gait is the paper's best trot; turns: Table VII at lambda = 40, 50, 60 cm; crawls: Table
    IX (energy over 3.0 m, prototype) at f = 0.5, 0.75, 1.0 Hz and omega_d = 0, pi/2, pi. Any
    other gait has no figure in the paper, and the report says so instead of printing another
    gait's. Keys: ``table_vi`` (bool), ``table_vii`` (PyBullet, prototype), ``energy_per_m_j``
    (the prototype's energy over 3.0 m / 3.0 m).
    """
    from soft_quad_gait.gaits import PAPER_BEST_TROT

    from .reproduce import FIXED_DISTANCE_M, OMEGA_LABEL, TABLE_IX, TABLE_VII, TABLE_VIII

    def same(a, b):
        return abs(a - b) < 1e-6

    fig: dict = {}
    if args.profile == "trot":
        best = all(same(getattr(params, f), getattr(PAPER_BEST_TROT, f)) for f in
                   ("frequency_hz", "stride_radius_m", "duty_cycle", "x_d_m", "delta_t_s"))
        if not best:
            return fig, ("paper: no figures for this trot (Tables VI and VIII are for f = 0.8 Hz, "
                         "rho = 6 cm, D = 0.2, x_d = 10 cm, delta_t = 0.42 s)")
        fig["table_vi"] = True
        fig["energy_per_m_j"] = TABLE_VIII[0][3] * 1000.0 / FIXED_DISTANCE_M
        return fig, ("paper: Table VI (peak speed), Table VIII Trotting_1 (energy over 3.0 m, "
                     "prototype), Sec. V-G (CoT)")
    if args.profile.startswith("turn"):
        side = "left" if args.profile == "turn-left" else "right"
        r = args.turn_radius_cm
        key = next(((sd, rr) for sd, rr in TABLE_VII if sd == side and same(rr, r)), None)
        if key is None:
            return fig, (f"paper: no figures for a {side} turn of {r:g} cm "
                         f"(Table VII: lambda = 40, 50, 60 cm)")
        fig["table_vii"] = TABLE_VII[key]
        return fig, f"paper: Table VII ({side} turn, lambda = {r:g} cm)"
    # crawl; omega_d as typed (1.5708 for pi/2) matches to 0.5 mrad
    key = next(((f, w) for f, w in TABLE_IX if same(f, params.frequency_hz)
                and abs(w - params.omega_d_rad) < 5e-4), None)
    if key is None:
        return fig, (f"paper: no figures for a crawl at f = {params.frequency_hz:g} Hz, omega_d = "
                     f"{params.omega_d_rad:.4g} rad (Table IX: f = 0.5, 0.75, 1.0 Hz; "
                     f"omega_d = 0, pi/2, pi)")
    fig["energy_per_m_j"] = TABLE_IX[key] * 1000.0 / FIXED_DISTANCE_M
    return fig, (f"paper: Table IX (crawl, f = {key[0]:g} Hz, omega_d = {OMEGA_LABEL[key[1]]}; "
                 "energy over 3.0 m, prototype)")


def report_lines(h: dict, profile: str, paper: dict | None = None) -> list[str]:
    """The table the main job prints: each of our measures on its own row, the paper's figures for
    this gait (:func:`paper_figures`) beside it."""
    paper = paper or {}
    W = h["peak_window_s"]
    fps = f"{1.0 / W:.3g} fps" if math.isfinite(W) and W > 0 else "?"
    P = PAPER

    def row(name, ours, spec, pb="", proto="", note=""):
        v = f"{ours:{spec}}" if math.isfinite(ours) else "n/a"
        return f"  {name:42s} {v:>10s} {pb:>15s} {proto:>16s}  {note}".rstrip()

    # the paper's speeds are those of its best trot (Table VI): beside that trot only
    vi = bool(paper.get("table_vi"))
    lines = [f"  {'':42s} {'this run':>10s} {'paper PyBullet':>15s} {'paper prototype':>16s}",
             row(f"peak speed, {fps} window [cm/s]", h["peak_speed_cm_s"], ".1f",
                 f"{P['peak_speed_pybullet_cm_s']:.1f}" if vi else "",
                 f"{P['peak_speed_prototype_cm_s']:.1f}" if vi else "", "Table VI" if vi else ""),
             row("peak speed [body lengths/s]", h["peak_speed_bl_s"], ".2f",
                 f"{P['peak_speed_pybullet_cm_s'] / 100 / P['body_length_m']:.2f}" if vi else "",
                 f"{P['peak_speed_prototype_bl_s']:.2f}" if vi else "", "abstract, Sec. VI" if vi else ""),
             row("peak speed, 60 Hz window [cm/s]", h["peak_speed_60hz_cm_s"], ".1f"),
             row("net speed, along the initial heading [cm/s]", h["net_speed_cm_s"], ".2f"),
             row("net speed [body lengths/s]", h["net_speed_bl_s"], ".3f"),
             row("path-length speed [cm/s]", h["path_length_speed_cm_s"], ".2f")]
    if profile.startswith("turn"):
        lam = h["turn_radius_commanded_m"]
        pb, proto = paper.get("table_vii", (None, None))
        lines += [row("mean yaw rate [rad/s] (+ = left)", h["mean_yaw_rate_radps"], "+.3f"),
                  row("turn radius, achieved / commanded [m]", h["turn_radius_achieved_m"], "+.2f",
                      note=f"commanded {lam:+.2f} m" if math.isfinite(lam) else ""),
                  row("peak angular speed / turn radius [rad/(m s)]", h["peak_angular_speed_per_turn_radius"],
                      ".2f", "" if pb is None else f"{pb:.2f}", "" if proto is None else f"{proto:.2f}",
                      "Table VII" if pb is not None else ""),
                  row("mean angular speed / turn radius [rad/(m s)]", h["mean_angular_speed_per_turn_radius"],
                      ".3f")]
    e3 = paper.get("energy_per_m_j")
    lines += [row("energy, eq. (26) [J]", h["energy_j"], ".1f"),
              row("energy per metre (net) [J/m]", h["energy_per_m_j"], ".0f", "",
                  "" if e3 is None else f"{e3:.0f}",
                  "" if e3 is None else ("Table VIII, 3.0 m" if vi else "Table IX, 3.0 m")),
              row("mean pneumatic power [W]", h["mean_power_w"], ".1f"),
              row("cost of transport E/(m g d)", h["cost_of_transport"], ".1f", "",
                  f"{P['cost_of_transport']:.2f}" if vi else "", "mechanical CoT, not comparable" if vi else "")]
    return lines


def _print_report(h: dict, out_dir: Path, args, paper: dict, source: str) -> None:
    lines = ["", f"soft_quad main job: {args.profile}, {args.duration_s:g} s of sim time in {args.engine} "
             f"on {args.terrain} ground -> {out_dir}", ""]
    if args.terrain != "flat":
        lines += ["  (the paper's columns are its flat-ground figures; on a slope the speeds are horizontal: "
                  "see summary.json's terrain entry for the progress along the incline)", ""]
    lines += report_lines(h, args.profile, paper)
    lines += ["", f"  {source}",
              "  speeds of base_link from the bag's odom (soft_quad_core.measures): the peak over a window, "
              "the net displacement along the initial heading / time, the path traced at the window period / time",
              f"  bag: {out_dir / 'bag'}   summary: {out_dir / 'summary.json'}   plots: {out_dir / 'plots'}", ""]
    print("\n".join(lines))


def parse_args(argv=None):
    ap = argparse.ArgumentParser(
        prog="scripts/run.sh",
        description="Run the whole soft_quad graph in simulation and compare with the paper.")
    ap.add_argument("--profile", choices=PROFILES, default="trot",
                    help="trot (the paper's best straight trot), turn-left/turn-right, crawl")
    ap.add_argument("--turn-radius-cm", type=float, default=None,
                    help="turn radius lambda [cm], turn profiles only (default 40; Table VII: 40, 50, 60)")
    ap.add_argument("--omega-d", type=float, default=None,
                    help="crawl phase shift omega_d [rad] in [0, pi], crawl only (default pi/2; "
                         "3.1416 is taken as pi)")
    ap.add_argument("--frequency-hz", type=float, default=None,
                    help="limb actuation frequency f [Hz] (default: gait_generator's parameter file, 0.8)")
    ap.add_argument("--duration-s", type=float, default=10.0, help="sim time to run [s]")
    speed = ap.add_mutually_exclusive_group()
    speed.add_argument("--fast", action="store_true", help="as fast as possible (default: real time)")
    speed.add_argument("--realtime", action="store_true", help="real time (the default)")
    ap.add_argument("--engine", choices=("pybullet", "mujoco"), default="pybullet",
                    help="physics engine of the sim node: pybullet (the paper's, default) or mujoco "
                         "(the same robot, several times faster)")
    ap.add_argument("--terrain", default="flat", metavar="SPEC",
                    help="the ground, KIND[:VALUE][,key=value...]: flat (default), slope:ANGLE_RAD "
                         "(slope:0.17 = 10 deg uphill along the start heading), clutter:MAX_BOX_HEIGHT_M, "
                         "rough:RMS_HEIGHT_M; keys are soft_quad_sim.terrain.Terrain fields, e.g. "
                         "rough:0.01,correlation_m=0.05,seed=3 or slope:0.17,friction=0.8")
    ap.add_argument("--gui", action="store_true", help="the engine's GUI window (needs a display)")
    ap.add_argument("--no-video", dest="video", action="store_false",
                    help="do not write gait.gif (real time: rendered while the sim runs; --fast: from the bag "
                         "after the run, about 0.8 s of wall time per simulated second)")
    ap.add_argument("--out", type=Path, default=None, help="run folder (default runs/<timestamp>)")
    ap.add_argument("--timeout-s", type=float, default=None,
                    help="wall-time limit (default: 30 s + 4 x duration)")
    ap.add_argument("--verbose", action="store_true", help="echo every node's output")
    ap.add_argument("--foxglove", action="store_true",
                    help="also start foxglove_bridge: the live graph in Foxglove at ws://HOST:PORT (printed)")
    ap.add_argument("--foxglove-port", type=int, default=8765, help="its port (default 8765)")
    ap.add_argument("--foxglove-host", default="127.0.0.1",
                    help="its interface (default 127.0.0.1, this machine only; 0.0.0.0 for all)")
    ap.add_argument("--trace", action="store_true",
                    help="write the lockstep traces of sim and gait_generator (trace_*.csv, for "
                         "benchmarks/graph_speed.py)")
    ap.add_argument("--dry-run", action="store_true",
                    help="check the options, print the gait and the paper's figures it is compared with, "
                         "and exit without starting anything")
    args = ap.parse_args(argv)
    # options the profile does not use are refused, not silently ignored
    for name, (flag, default, _field) in GAIT_OPTIONS.items():
        if getattr(args, name) is not None and name not in PROFILE_OPTIONS[args.profile]:
            users = [p for p in PROFILES if name in PROFILE_OPTIONS[p]]
            ap.error(f"{flag} does not apply to --profile {args.profile} (it is for "
                     f"{', '.join(users)}); leave it out")
        if getattr(args, name) is None:
            setattr(args, name, default)
    for name in ("duration_s", "turn_radius_cm"):
        v = getattr(args, name)
        if not math.isfinite(v) or v <= 0:
            ap.error(f"--{name.replace('_', '-')} must be a positive finite number, got {v}")
    if not 1 <= args.foxglove_port <= 65535:
        ap.error(f"--foxglove-port must be in 1..65535, got {args.foxglove_port}")
    if args.timeout_s is not None and not (math.isfinite(args.timeout_s) and args.timeout_s > 0):
        ap.error(f"--timeout-s must be a positive finite number, got {args.timeout_s}")
    from soft_quad_sim.terrain import parse_spec
    try:   # the ground, before any node starts; normalised to its canonical spec
        args.terrain = parse_spec(args.terrain).spec()
    except ValueError as e:
        ap.error(f"--terrain: {e}")
    if math.isfinite(args.omega_d) and math.pi < args.omega_d <= math.pi + 1e-3:
        args.omega_d = math.pi   # pi typed with a few digits
    # every gait option against the gait library's own ranges and checks, before any node starts
    from soft_quad_gait.gaits import GaitError
    try:
        effective_gait(args)
    except GaitError as e:
        flags = [flag for n, (flag, _d, field) in GAIT_OPTIONS.items()
                 if n in PROFILE_OPTIONS[args.profile] and str(e).startswith(field)]
        given = ", ".join(f"{flag} {getattr(args, n):g}" for n, (flag, _d, _f) in GAIT_OPTIONS.items()
                          if n in PROFILE_OPTIONS[args.profile] and getattr(args, n) is not None)
        ap.error(f"{flags[0]}: {e}" if flags else
                 f"the {args.profile} gait{' with ' + given if given else ''} is invalid: {e}")
    return args


def main(argv=None) -> int:
    args = parse_args(argv)
    if args.dry_run:
        params = effective_gait(args)
        _paper, source = paper_figures(args, params)
        from soft_quad_analysis.summary import format_gait_parameters
        print(f"[main_job] dry run: profile {args.profile}, {args.duration_s:g} s of sim time, "
              f"terrain {args.terrain}, "
              f"{'as fast as possible' if args.fast else 'real time'}{', GUI' if args.gui else ''}\n"
              f"  gait: {format_gait_parameters(params.to_dict())}\n  {source}")
        return 0
    root = Path(os.environ.get("SOFT_QUAD_ROOT", Path.cwd()))
    out_dir = args.out or root / "runs" / datetime.now().strftime("%Y%m%d-%H%M%S")
    if (out_dir / "bag").exists():
        print(f"error: {out_dir / 'bag'} exists already; choose another --out", file=sys.stderr)
        return 2
    out_dir.mkdir(parents=True, exist_ok=True)
    timeout_s = args.timeout_s or 30.0 + 4.0 * args.duration_s

    try:
        specs = build_graph(args, out_dir)
    except Exception as e:  # missing package share folder: not built
        print(f"error: {e}\n(run scripts/setup.sh and source scripts/env.sh)", file=sys.stderr)
        return 2
    runner = GraphRunner(specs, log_path=out_dir / "graph.log", echo=args.verbose)
    # this process's own participant (the clock watcher) on the graph's middleware settings too
    os.environ.update(sim_graph.graph_env())
    watcher = SimClockWatcher()
    runner.install_signal_handlers()
    status = "error"
    timing = RunTiming()

    # the sim holds at --duration-s (end_time_s); the run is over when the energy monitor has
    # integrated the supply samples up to its last period boundary within the duration, so that
    # the bag and the energy end at the same sim time in every run, however fast it ran
    energy_end_s = math.floor(args.duration_s * sim_graph.ENERGY_RATE_HZ + 1e-6) / sim_graph.ENERGY_RATE_HZ

    def done() -> bool:
        if watcher.first_wall is not None and timing.start is None:
            timing.start = (watcher.first_wall, watcher.first_sim_s)
            timing.cpu_start = runner.cpu_times()
        t = watcher.sim_time_s
        if timing.end is None and t is not None and t >= args.duration_s:
            timing.end = (time.monotonic(), t)
            timing.cpu_end = runner.cpu_times()
        if timing.end is None:
            return False
        e = watcher.energy_stamp_s
        if e is not None and e >= energy_end_s - 1e-6:
            return True
        if time.monotonic() - timing.end[0] > DRAIN_TIMEOUT_S:
            print(f"[main_job] warning: no energy message at {energy_end_s:g} s of sim time "
                  f"{DRAIN_TIMEOUT_S:g} s after the sim reached its end (last: {e}); stopping anyway",
                  file=sys.stderr)
            return True
        return False

    try:
        print(f"[main_job] starting {', '.join(s.name for s in specs)} (log: {out_dir / 'graph.log'})")
        if args.foxglove:
            print(f"[main_job] Foxglove: open ws://{args.foxglove_host}:{args.foxglove_port} (Open connection -> "
                  f"Foxglove WebSocket; layout docs/foxglove_layout.json)", flush=True)
        runner.start()
        status = runner.wait(done, timeout_s=timeout_s, poll_s=0.02)
        if status == "timeout":
            print(f"[main_job] error: sim time reached {watcher.sim_time_s} s of {args.duration_s} s "
                  f"within the {timeout_s:.0f} s wall-time limit", file=sys.stderr)
        elif status == "interrupted":
            print("[main_job] interrupted: stopping the graph", file=sys.stderr)
    except GraphError as e:
        print(f"[main_job] error: {e}", file=sys.stderr)
        status = "failed"
    finally:
        codes = runner.stop()
        runner.close()
        watcher.close()
        runner.restore_signal_handlers()
    wall = time.monotonic() - timing.t0
    timing.total_wall_s = wall
    bad = {k: v for k, v in codes.items() if v not in (0, None, -2, 130)}
    if bad:
        print(f"[main_job] warning: nodes exited uncleanly: {bad} (see {out_dir / 'graph.log'})", file=sys.stderr)
    if status not in ("done", "interrupted"):
        print(timing.report(args.fast))
        return 1

    from soft_quad_analysis import plots
    from soft_quad_analysis import summary as summ
    bag = out_dir / "bag"
    gif = GifAfterRun(bag, out_dir / "gait.gif") if args.video and args.fast else None
    try:
        s = summ.summarize(bag)
    except Exception as e:
        print(f"[main_job] error: could not summarise {bag}: {e}", file=sys.stderr)
        if gif is not None:
            gif.report()
        print(timing.report(args.fast))
        return 1
    h = headline(s)
    paper, source = paper_figures(args, effective_gait(args))
    s["headline"] = h
    s["paper"] = {**PAPER, "compared_with": source, "figures": paper}
    s["terrain"] = terrain_summary(s, args.terrain)
    s["run"] = {"profile": args.profile, "engine": args.engine, "terrain": args.terrain,
                "duration_s": args.duration_s,
                "wall_time_s": wall,
                "real_time": not args.fast, "node_exit_codes": codes, "timing": timing.figures()}
    (out_dir / "summary.json").write_text(summ.to_json(s))
    try:
        plots.plot_bag(bag, out_dir / "plots")
    except Exception as e:  # plots are a convenience; the summary stands without them
        print(f"[main_job] warning: plots failed: {e}", file=sys.stderr)
    if gif is not None:
        gif.report()
    _print_report(h, out_dir, args, paper, source)
    if args.terrain != "flat":
        print(terrain_line(s["terrain"]))
    print(timing.report(args.fast))
    return 0 if status == "done" else 130


if __name__ == "__main__":
    sys.exit(main())
