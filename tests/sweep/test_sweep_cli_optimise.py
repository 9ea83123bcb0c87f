"""CLI bad input -> exit 2 with a clear message; the optimiser (real trials)
is reproducible with a seed and writes a gait_generator parameter YAML."""
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

sys.path.insert(0, str(Path(__file__).parent))
from sweep_helpers import env, sweep_cmd  # noqa: E402


@pytest.mark.parametrize("args, msg", [
    (["run", "-o", "x.csv", "--axis", "f=nan"], "not finite"),
    (["run", "-o", "x.csv", "--axis", "f=inf"], "not finite"),
    (["run", "-o", "x.csv", "--axis", "warp=1"], "unknown gait parameter"),
    (["run", "-o", "x.csv", "--axis", "rho"], "NAME=VALUES"),
    (["run", "-o", "x.csv", "--axis", "rho=1:2"], "start:stop:count"),
    (["run", "-o", "x.txt"], "unknown result format"),
    (["run", "-o", "x.csv", "--duration", "-1"], "must be a finite number > 0"),
    (["run", "-o", "x.csv", "--duration", "nan"], "must be a finite number > 0"),
    (["run", "-o", "x.csv", "-j", "0"], "must be >= 1"),
    (["run", "-o", "x.csv", "--grid", "missing.yaml"], "cannot read grid file"),
    (["run", "-o", "x.csv", "--k", "0.5", "--k-minus-d", "0.3"], "either k or k_minus_d"),
    (["run", "-o", "x.csv", "--terrain", "slope:1.2"], "0-60 deg"),
    (["run", "-o", "x.csv", "--terrain", "rough:-0.01"], "amplitude_m must be >= 0"),
    (["report", "missing.csv"], "no result rows"),
    (["optimise", "--bound", "rho=0.1:0.05"], "must be below"),
    (["optimise", "--bound", "rho=a:b"], "not a number"),
])
def test_bad_input_exits_2_with_message(tmp_path, args, msg):
    p = subprocess.run(sweep_cmd(*args), capture_output=True, text=True, env=env(), cwd=tmp_path,
                       timeout=60)
    assert p.returncode == 2, p.stdout + p.stderr
    assert msg in p.stderr, p.stderr
    assert "Traceback" not in p.stderr


def test_python_dash_m_and_grid_listing(tmp_path):
    p = subprocess.run([sys.executable, "-m", "soft_quad_sweep", "grid"], capture_output=True,
                       text=True, env=env(), timeout=60)
    assert p.returncode == 0 and p.stdout.startswith("6125 points"), p.stdout + p.stderr
    p = subprocess.run(sweep_cmd("grid", "--delta-t-mode", "eq20", "--axis", "rho=0.06",
                                 "--axis", "D=0.2", "--axis", "x_d=0.1", "--list",
                                 "--write", tmp_path / "g.yaml"),
                       capture_output=True, text=True, env=env(), timeout=60)
    assert p.returncode == 0, p.stderr
    assert p.stdout.startswith("7 points") and '"k": 0.533333333333' in p.stdout
    assert yaml.safe_load((tmp_path / "g.yaml").read_text())["delta_t"]["mode"] == "eq20"


def test_corrupt_results_report(tmp_path):
    f = tmp_path / "r.csv"
    f.write_text("not,a,result\n1,2,3\n")
    p = subprocess.run(sweep_cmd("report", f), capture_output=True, text=True, env=env(), timeout=60)
    assert p.returncode == 2 and "no result rows" in p.stderr


def test_optimise_speed_reproducible_and_yaml(tmp_path):
    pytest.importorskip("soft_quad_sim.trial", reason="simulator trial API not available")
    from soft_quad_sweep.optimise import optimise

    kw = dict(objective="speed", n_trials=6, seed=3, settings={"duration_s": 1.0},
              workers=2, progress=False,
              bounds={"stride_radius_m": (0.05, 0.07), "frequency_hz": (0.7, 0.95)},
              fixed={"duty_cycle": 0.2, "x_d_m": 0.1, "delta_t_s": 0.42})
    a = optimise(output_yaml=tmp_path / "a.yaml", **kw)
    b = optimise(output_yaml=tmp_path / "b.yaml", workdir=tmp_path / "wd", **kw)
    pa = [t.params for t in a["study"].trials]
    pb = [t.params for t in b["study"].trials]
    assert pa == pb                                          # same seed -> same trials
    assert [t.value for t in a["study"].trials] == [t.value for t in b["study"].trials]
    assert (tmp_path / "wd" / "trials.csv").exists()
    # the trials are deterministic (same seed, same metrics), so a missing best trot is a regression
    assert a["best"] is not None, [t.value for t in a["study"].trials]
    ya = yaml.safe_load((tmp_path / "a.yaml").read_text())
    assert ya == yaml.safe_load((tmp_path / "b.yaml").read_text())
    rp = ya["gait_generator"]["ros__parameters"]
    assert rp["gait"] == "trot" and 0.05 <= rp["stride_radius_m"] <= 0.07
    assert 0.7 <= rp["frequency_hz"] <= 0.95 and rp["duty_cycle"] == 0.2
    from soft_quad_gait.gaits import Gait, GaitParams
    Gait(GaitParams(**rp))  # the written gait is a valid gait


def test_optimise_cot_runs(tmp_path):
    pytest.importorskip("soft_quad_sim.trial", reason="simulator trial API not available")
    pytest.importorskip("soft_quad_pneumatics.energy")
    from soft_quad_sweep.optimise import optimise

    r = optimise(objective="cot", n_trials=3, seed=1, settings={"duration_s": 1.0}, workers=1,
                 progress=False, fixed={"duty_cycle": 0.2, "x_d_m": 0.1, "delta_t_s": 0.42},
                 bounds={"stride_radius_m": (0.05, 0.07), "frequency_hz": (0.7, 0.95)},
                 output_yaml=tmp_path / "cot.yaml")
    vals = [t.value for t in r["study"].trials]
    assert len(vals) == 3 and all(v > 0 for v in vals)
    for row in r["rows"]:
        if row["outcome"] == "ok":
            assert row["energy_j"] > 0  # the supply model was driven


class _Tty:
    """stdin/stderr of a terminal: answers ``answer`` and records the prompt."""

    def __init__(self, answer=""):
        self.answer, self.text = answer, ""

    def isatty(self):
        return True

    def readline(self):
        return self.answer

    def write(self, s):
        self.text += s

    def flush(self):
        pass


def _run_args(*extra):
    from soft_quad_sweep.cli import make_parser
    return make_parser().parse_args(["run", "-o", "x.csv", *extra])


@pytest.mark.parametrize("answer, extra, expect", [
    ("n\n", [], False), ("y\n", [], True), ("", [], False),
    ("", ["--yes"], True), ("", ["--limit", "5"], True)])
def test_run_asks_before_a_large_grid_on_a_terminal(monkeypatch, answer, extra, expect):
    from soft_quad_sweep import cli
    tty = _Tty(answer)
    monkeypatch.setattr(sys, "stdin", tty)
    monkeypatch.setattr(sys, "stderr", tty)
    assert cli.confirm(250, _run_args(*extra)) is expect
    assert ("250 trials" in tty.text) == (not extra)
    assert cli.confirm(cli.CONFIRM_ABOVE_POINTS, _run_args()) is True  # small: never asks


def test_run_does_not_ask_without_a_terminal_and_names_the_grid(tmp_path):
    # the help's small example, as written: 2 points, and the size is printed before anything runs
    from soft_quad_sweep import cli
    ex = next(line for line in cli.__doc__.splitlines() if "small.csv" in line)
    assert len(cli.build_grid(cli.make_parser().parse_args(ex.split()[1:]))) == 2, ex
    g = cli.build_grid(_run_args("--axis", "rho=0.05,0.06", "--axis", "f=0.8"))
    assert cli.describe_grid(g).startswith("250 points = rho[2] x D[5] x x_d[5] x f[1] x delta_t[5]")
    g = cli.build_grid(_run_args("--axis", "rho=0.05,0.06", "--axis", "f=0.8", "--fixed", "D=0.2",
                                 "--fixed", "x_d=0.1", "--fixed", "delta_t=0.42"))
    assert len(g) == 2
    # piped (no terminal): runs without asking; --limit 0 trials is refused, so use a bad trial fn
    p = subprocess.run(sweep_cmd("run", "-o", tmp_path / "x.csv", "--axis", "rho=0.05,0.06",
                                 "--axis", "f=0.8", "--limit", "1", "--no-progress",
                                 "--trial-fn", "soft_quad_sweep.no_such_module:f"),
                       capture_output=True, text=True, env=env(), timeout=120, stdin=subprocess.DEVNULL)
    assert "sweep: 250 points = rho[2]" in p.stderr and "[y/N]" not in p.stderr, p.stderr
    assert "most common reasons trials were not ok:" in p.stdout, p.stdout
    assert "1 x error: ModuleNotFoundError" in p.stdout, p.stdout


def test_sweep_summary_lists_the_most_common_reasons():
    from soft_quad_sweep.executor import SweepSummary, reason_of
    rows = ([{"outcome": "fell", "message": f"fell at t = {t:.2f} s: roll 1.{t:.0f} rad"} for t in (1, 2, 3)]
            + [{"outcome": "ik_failed", "message": "stride radius 0.1 m unreachable"}])
    from collections import Counter
    reasons = Counter((r["outcome"], reason_of(r)) for r in rows).most_common()
    text = SweepSummary(total=4, ran=4, outcomes={"fell": 3, "ik_failed": 1}, reasons=reasons).text()
    assert "outcomes: fell=3, ik_failed=1" in text
    assert "\n  3 x fell: fell at t = # s: roll # rad\n  1 x ik_failed: stride radius # m unreachable" in text


def test_optimise_help_describes_every_option_with_default_and_unit():
    p = subprocess.run(sweep_cmd("optimise", "--help"), capture_output=True, text=True, env=env(),
                       timeout=60)
    h = " ".join(p.stdout.split())
    assert "--trials TRIALS gaits evaluated, each one simulated trial (default 50)" in h
    assert "(default 0)" in h.split("--seed SEED ")[-1].split("-j WORKERS")[0]
    assert "default speed" in h.split("--objective {speed,cot} ")[-1] and "[m/s]" in h
    from soft_quad_sweep.optimise import format_objective
    assert format_objective("speed", 0.04697) == "4.70 cm/s"
    assert format_objective("speed", -1.0) == "no stable gait yet"
    assert format_objective("cot", 12.345) == "CoT 12.35"
