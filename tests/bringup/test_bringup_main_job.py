"""scripts/run.sh end to end: the whole graph as separate processes on sim
time; the robot moved forward, the bag is complete (read back by two
independent readers), summary.json, plots and the GIF were written; the
README's analysis examples run as written on that run folder; SIGINT is
forwarded and still leaves a complete bag; bad options fail before any node
starts."""
import json
import os
import re
import shutil
import signal
import subprocess
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
RUN = REPO / "scripts" / "run.sh"

EXPECTED_TOPICS = {"/limb_curves", "/pma_pressures", "/regulator_voltages", "/supply/pressure",
                   "/supply/flow", "/energy", "/odom", "/joint_states", "/foot_contacts", "/clock"}


def _read_with_rosbags(bag: Path):
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    counts, xs = {}, []
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as r:
        for conn, _t, raw in r.messages():
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
            if conn.topic == "/odom":
                xs.append(r.deserialize(raw, conn.msgtype).pose.pose.position.x)
    return counts, xs


def _read_with_mcap(bag: Path):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    counts = {}
    with open(next(bag.glob("*.mcap")), "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _schema, channel, _message, _decoded in reader.iter_decoded_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
    return counts


def _odometry(bag: Path) -> dict:
    """stamp [ns] -> (x, y, yaw-ish quaternion z) of every /odom message."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    out = {}
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as r:
        for conn, _t, raw in r.messages(connections=[c for c in r.connections if c.topic == "/odom"]):
            m = r.deserialize(raw, conn.msgtype)
            p, q = m.pose.pose.position, m.pose.pose.orientation
            out[m.header.stamp.sec * 10**9 + m.header.stamp.nanosec] = (p.x, p.y, p.z, q.z, q.w)
    return out


def _limb_curve_stamps(bag: Path) -> list[int]:
    from rosbags.highlevel import AnyReader

    from soft_quad_analysis.bagio import default_typestore
    out = []
    with AnyReader([bag], default_typestore=default_typestore()) as r:
        for conn, _t, raw in r.messages(connections=[c for c in r.connections if c.topic == "/limb_curves"]):
            h = r.deserialize(raw, conn.msgtype).header
            out.append(h.stamp.sec * 10**9 + h.stamp.nanosec)
    return sorted(out)


def _recorder_counts(bag: Path) -> dict:
    import yaml
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    return {k.rsplit(".", 1)[1]: json.loads(v) for k, v in meta["custom_data"].items()
            if k.startswith("soft_quad.recorder.")}


def readme_analysis_commands() -> list[str]:
    """The `soft_quad_analysis ...` lines of the README's bash blocks, comments stripped."""
    text = (REPO / "README.md").read_text()
    cmds = []
    for block in re.findall(r"```bash\n(.*?)```", text, re.S):
        for line in block.splitlines():
            line = line.split("#", 1)[0].strip()
            if line.startswith("soft_quad_analysis "):
                cmds.append(line)
    return cmds


def run_readme_analysis_examples(root: Path, ts: str) -> dict[str, str]:
    """Run the README's analysis examples as written in ``root`` (where runs/<ts> is)."""
    cmds = readme_analysis_commands()
    assert any(c.startswith("soft_quad_analysis summary runs/<ts>") for c in cmds), cmds
    # the second run of `compare` and the recorder's bag folder of the README, from this run
    other = ts + "-copy"
    shutil.copytree(root / "runs" / ts, root / "runs" / other)
    shutil.copytree(root / "runs" / ts / "bag", root / "runs" / "trot1")
    outs = {}
    for cmd in cmds:
        line = cmd.replace("<other ts>", other).replace("<ts>", ts)
        p = subprocess.run(["bash", "-o", "pipefail", "-c", line], cwd=root, capture_output=True,
                           text=True, timeout=180)
        assert p.returncode in (0, 141) and p.stdout.strip(), (line, p.returncode, p.stdout, p.stderr)
        assert "error" not in p.stderr.lower(), (line, p.stderr)
        outs[cmd] = p.stdout
    return outs


def test_run_sh_trot_end_to_end(ros_domain, tmp_path):
    # as the README's Quick start types it (6 s instead of 10 s of sim time), into a folder laid
    # out as the default runs/<ts> (outside the repository)
    out = tmp_path / "runs" / time.strftime("%Y%m%d-%H%M%S")
    t0 = time.monotonic()
    p = subprocess.run(["bash", str(RUN), "--duration-s", "6", "--out", str(out)], capture_output=True,
                       text=True, timeout=240, env=dict(os.environ))
    wall = time.monotonic() - t0
    log = (out / "graph.log").read_text() if (out / "graph.log").exists() else ""
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:] + log[-3000:]
    assert "paper PyBullet" in p.stdout
    # the achieved real-time factor, at the end
    last = [x for x in p.stdout.splitlines() if x.strip()][-2:]
    assert any("x real time (real time, target 1.00x)" in x for x in last), last
    assert "CPU per simulated second" in last[-1], last
    # the peak speed beside Table VI on one row, the net speed on its own row, each labelled
    peak_row = next(x for x in p.stdout.splitlines() if "peak speed, 30 fps window [cm/s]" in x)
    assert "44.4" in peak_row and "39.8" in peak_row and "Table VI" in peak_row, peak_row
    net_row = next(x for x in p.stdout.splitlines() if "net speed, along the initial heading [cm/s]" in x)
    assert "44.4" not in net_row, net_row
    assert "paper: Table VI (peak speed), Table VIII Trotting_1" in p.stdout
    # every node stopped cleanly on SIGINT (no escalation)
    assert "did not stop" not in log, log[-3000:]
    s = json.loads((out / "summary.json").read_text())
    assert s["run"]["node_exit_codes"] == {k: 0 for k in s["run"]["node_exit_codes"]}
    bag = out / "bag"
    assert (bag / "metadata.yaml").exists()
    counts, xs = _read_with_rosbags(bag)
    assert EXPECTED_TOPICS <= set(counts), sorted(EXPECTED_TOPICS - set(counts))
    assert _read_with_mcap(bag) == counts
    from soft_quad_bringup.sim_graph import CLOCK_PERIOD_S
    assert counts["/clock"] >= 6 / CLOCK_PERIOD_S  # one per clock_period_s of sim time
    assert xs[-1] - xs[0] > 0.01, f"the robot did not move forward: x {xs[0]:.3f} -> {xs[-1]:.3f} m"
    # the sim runs in lockstep with the gait generator, so the motion does not hang on the machine's
    # load: 4.44-4.56 cm/s in 7 runs, six of them two at a time
    h = s["headline"]
    assert h["net_speed_cm_s"] > 2.0, h
    assert h["peak_speed_cm_s"] > h["net_speed_cm_s"] and h["peak_speed_60hz_cm_s"] >= h["peak_speed_cm_s"], h
    # `soft_quad_analysis summary --json` on the run's bag gives the printed figures
    cli = subprocess.run([str(REPO / "ws/install/soft_quad_analysis/lib/soft_quad_analysis/soft_quad_analysis"),
                          "summary", str(bag), "--json"], capture_output=True, text=True, timeout=120)
    assert cli.returncode == 0, cli.stderr
    m = json.loads(cli.stdout)["motion"]
    assert f"{100 * m['peak_speed_mps']:.1f}" in peak_row and f"{h['peak_speed_cm_s']:.1f}" in peak_row
    assert f"{100 * m['net_speed_mps']:.2f}" in net_row
    for k in ("peak_speed_mps", "peak_speed_60hz_mps", "net_speed_mps", "path_length_speed_mps"):
        assert 100 * m[k] == pytest.approx(h[k.replace("_mps", "_cm_s")], rel=1e-12), k
    assert s["energy"]["energy_j"] > 0
    assert sorted(q.name for q in (out / "plots").glob("*.png")), "no plots"
    gif = out / "gait.gif"
    assert gif.exists() and gif.stat().st_size > 10_000
    # the bag carries the gait's parameters: D is the parameter, the duty factor is measured
    assert s["gait"]["parameters"]["duty_cycle"] == 0.2 and s["gait"]["parameters"]["gait"] == "trot"
    assert s["gait"]["measured"]["duty_factor"] == pytest.approx(0.2 + 0.42 * 0.8, abs=0.02)
    # the energy monitor and eq. (26) from the bag agree over the same window
    e = s["energy"]
    assert abs(e["topic_minus_eq26_same_window_j"]) <= 0.01 * e["energy_eq26_same_window_j"], e
    h = s["headline"]
    print(f"run.sh 6 s sim in {wall:.1f} s wall; peak speed {h['peak_speed_cm_s']:.1f} cm/s, "
          f"net speed {h['net_speed_cm_s']:.2f} cm/s; energy monitor - eq. (26) from the bag "
          f"{e['topic_minus_eq26_same_window_j']:+.3f} J")

    outs = run_readme_analysis_examples(tmp_path, out.name)
    summ = outs["soft_quad_analysis summary runs/<ts>"]
    assert summ.startswith(f"run: runs/{out.name}"), summ
    assert "D = 0.2" in summ and "duty factor 0.5" in summ and "energy monitor (EnergyState.energy" in summ
    assert re.search(r"recorder: \d+ of \d+ messages written on \d+ topics, 0 lost", summ), summ
    comp = next(v for k, v in outs.items() if k.startswith("soft_quad_analysis compare"))
    assert "D (param)" in comp and "duty factor (measured)" in comp
    assert comp.splitlines()[1].startswith(out.name), comp
    assert (out / "plots" / "pressures.png").exists() and (out / "csv" / "limb_curves.csv").exists()
    assert "theta.FR" in (out / "csv" / "limb_curves.csv").read_text().splitlines()[0]

    # lockstep: two --fast runs give the same odometry at the same stamps, and the same as this
    # real-time run, however loaded the machine; a --fast bag holds every limb_curves sample
    fast = []
    for k in (1, 2):
        o = tmp_path / f"fast{k}"
        p = subprocess.run(["bash", str(RUN), "--duration-s", "6", "--fast", "--no-video", "--out", str(o)],
                           capture_output=True, text=True, timeout=240, env=dict(os.environ))
        assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
        assert "x real time (as fast as possible)" in p.stdout
        fast.append(o / "bag")
    # every sample of the 6 s (100 Hz, the generator's grid of 10 ms), and the recorder lost
    # nothing and wrote everything it received
    stamps = _limb_curve_stamps(fast[0])
    grid = [stamps[0] + 10_000_000 * k for k in range((6_000_000_000 - stamps[0]) // 10_000_000 + 1)]
    assert stamps[0] <= 20_000_000 and not sorted(set(grid) - set(stamps)), sorted(set(grid) - set(stamps))[:10]
    rc = _recorder_counts(fast[0])
    assert set(rc["lost"].values()) <= {0} and rc["received"] == rc["written"], rc
    for x, y in ((fast[0], fast[1]), (bag, fast[0])):
        a, b = _odometry(x), _odometry(y)
        common = [t for t in sorted(set(a) & set(b)) if t <= 5_500_000_000]     # the end depends on the stop
        assert len(common) >= 0.95 * 5.5 * 60, (x, y, len(a), len(b), len(common))
        worst = max(max(abs(u - v) for u, v in zip(a[t], b[t])) for t in common)
        assert worst < 1e-9, f"odometry of {x} and {y} differs by up to {worst:.3g}"


def test_run_sh_forwards_sigint(ros_domain, tmp_path):
    out = tmp_path / "run"
    p = subprocess.Popen(["bash", str(RUN), "--duration-s", "600", "--no-video", "--out", str(out)],
                         stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        bag = out / "bag"
        while time.monotonic() < deadline and not list(bag.glob("*.mcap")):
            time.sleep(0.5)
        time.sleep(10.0)  # let it record a few seconds of the gait
        os.killpg(p.pid, signal.SIGINT)  # Ctrl-C in a terminal goes to the whole group
        stdout, _ = p.communicate(timeout=90)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
    assert p.returncode == 130, stdout[-3000:]
    assert "interrupted" in stdout
    assert (out / "bag" / "metadata.yaml").exists(), stdout[-3000:]
    counts, _ = _read_with_rosbags(out / "bag")
    assert counts.get("/limb_curves", 0) > 100
    assert (out / "summary.json").exists()


@pytest.mark.parametrize("omega_d", ["0", "1.5708", "3.1416"])
def test_run_sh_crawl_advances(ros_domain, tmp_path, omega_d):
    """Sec. V-F's bounds omega_d = 0 (the pairs in phase), pi/2 and pi each walk forward in the whole graph."""
    out = tmp_path / "crawl"
    p = subprocess.run(["bash", str(RUN), "--profile", "crawl", "--omega-d", omega_d, "--duration-s", "6",
                        "--fast", "--no-video", "--out", str(out)],
                       capture_output=True, text=True, timeout=420, env=dict(os.environ))
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    h = json.loads((out / "summary.json").read_text())["headline"]
    assert h["net_speed_cm_s"] > 0.5, h
    assert "net speed, along the initial heading [cm/s]" in p.stdout
    assert "Table VI" not in p.stdout   # the paper's trot speeds are not put beside a crawl


def test_run_sh_rejects_bad_options(tmp_path):
    cases = [
        (["--duration-s", "nan"], "duration"), (["--duration-s", "-1"], "duration"),
        (["--profile", "gallop"], "invalid choice"),
        # the gait library's own checks and messages, before any node starts
        (["--frequency-hz", "100"], "--frequency-hz: frequency_hz = 100 is out of range [0.25, 1.25]"),
        (["--frequency-hz", "nan"], "frequency_hz must be finite"),
        (["--profile", "crawl", "--omega-d", "7"], "--omega-d: omega_d_rad = 7 is out of range [0, 3.14159]"),
        (["--profile", "turn-left", "--turn-radius-cm", "5"], "tighter than the inner heel distance"),
        # options the profile does not use are refused, not ignored
        (["--profile", "trot", "--turn-radius-cm", "30"], "--turn-radius-cm does not apply to --profile trot"),
        (["--omega-d", "1.0"], "--omega-d does not apply to --profile trot"),
        (["--profile", "crawl", "--turn-radius-cm", "30"], "does not apply to --profile crawl"),
        # the ground, checked before any node starts
        (["--terrain", "slope:1.2"], "--terrain: terrain spec 'slope:1.2': terrain slope_rad must be in"),
        (["--terrain", "rough:nan"], "amplitude_m = nan is not finite"),
        (["--terrain", "rough:-0.01"], "amplitude_m must be >= 0"),
        (["--terrain", "hill"], "kind must be one of"),
    ]
    for args, msg in cases:
        p = subprocess.run(["bash", str(RUN), *args, "--out", str(tmp_path / "x")],
                           capture_output=True, text=True, timeout=60)
        assert p.returncode == 2, (args, p.stdout, p.stderr)
        assert msg in p.stderr, (args, p.stderr)
        assert "[main_job] starting" not in p.stdout and not (tmp_path / "x").exists(), args


def test_readme_run_sh_examples_are_valid_options():
    """Every `scripts/run.sh ...` line of the README, as written, passes the option checks."""
    text = (REPO / "README.md").read_text()
    lines = [ln.split("#", 1)[0].strip() for block in re.findall(r"```bash\n(.*?)```", text, re.S)
             for ln in block.splitlines()]
    lines = [ln for ln in lines if ln.startswith("scripts/run.sh")]
    assert len(lines) >= 4 and "scripts/run.sh --profile crawl --omega-d 1.5708 --frequency-hz 0.75" in lines
    for ln in lines:
        p = subprocess.run(["bash", str(REPO / ln.split()[0]), *ln.split()[1:], "--dry-run"],
                           capture_output=True, text=True, timeout=60)
        assert p.returncode == 0 and "[main_job] dry run" in p.stdout, (ln, p.stdout, p.stderr)
        if "crawl" in ln:
            assert "Table IX (crawl, f = 0.75 Hz, omega_d = pi/2" in p.stdout, p.stdout


@pytest.mark.parametrize("argv, source, figures", [
    ([], "Table VI (peak speed), Table VIII Trotting_1", {"table_vi": True, "energy_per_m_j": 2140 / 3}),
    (["--frequency-hz", "0.9"], "no figures for this trot", {}),
    (["--profile", "turn-right", "--turn-radius-cm", "50"], "Table VII (right turn, lambda = 50 cm)",
     {"table_vii": (1.64, 1.40)}),
    (["--profile", "turn-left", "--turn-radius-cm", "45"], "no figures for a left turn of 45 cm", {}),
    (["--profile", "crawl"], "no figures for a crawl at f = 0.8 Hz", {}),
    (["--profile", "crawl", "--frequency-hz", "0.75", "--omega-d", "1.5708"],
     "Table IX (crawl, f = 0.75 Hz, omega_d = pi/2", {"energy_per_m_j": 3800 / 3}),
])
def test_each_profile_is_compared_with_its_own_paper_figures(argv, source, figures):
    from soft_quad_bringup import main_job as M

    args = M.parse_args([*argv, "--out", "/nonexistent"])
    paper, src = M.paper_figures(args, M.effective_gait(args))
    assert source in src
    assert paper.keys() == figures.keys()
    for k, v in figures.items():
        assert paper[k] == pytest.approx(v)
    h = {k: 1.0 for k in ("peak_speed_cm_s", "peak_speed_bl_s", "peak_speed_60hz_cm_s", "net_speed_cm_s",
                          "net_speed_bl_s", "path_length_speed_cm_s", "mean_yaw_rate_radps",
                          "turn_radius_achieved_m", "peak_angular_speed_per_turn_radius",
                          "mean_angular_speed_per_turn_radius", "energy_j", "energy_per_m_j", "mean_power_w",
                          "cost_of_transport")}
    h.update(peak_window_s=1 / 30, turn_radius_commanded_m=0.5)
    text = "\n".join(M.report_lines(h, args.profile, paper))
    # never the trot's Table VI speeds (or the prototype's CoT) beside another gait
    assert ("44.4" in text) == ("table_vi" in figures) and ("0.38" in text) == ("table_vi" in figures)
    assert bool(re.search(r"Table VII\b", text)) == ("table_vii" in figures)
    e_row = next(x for x in text.splitlines() if "energy per metre" in x)
    assert (f"{figures['energy_per_m_j']:.0f}" in e_row) if "energy_per_m_j" in figures else "Table" not in e_row
