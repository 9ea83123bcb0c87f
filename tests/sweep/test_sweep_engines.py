"""The sweep's engine selection (--engine) and the two-stage sweep (--confirm), with the real
trial API in both engines on the small grid: the MuJoCo screen, the PyBullet confirmation of
its stable gaits (or the fastest N), resume of both stages, and the report's marks."""
import json
import subprocess
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))
from sweep_helpers import DURATION, env, grid_args, sweep_cmd  # noqa: E402

pytest.importorskip("soft_quad_sim.trial", reason="simulator trial API not available")

from soft_quad_sweep.report import engines_of  # noqa: E402
from soft_quad_sweep.storage import read_results  # noqa: E402
from soft_quad_sweep.two_stage import confirmation_table, select_for_confirmation  # noqa: E402

#: two reachable gaits around the best trot and one unreachable (IK failure)
AXES = ["rho=0.05,0.06,0.10"]
FIXED = ["D=0.2", "f=0.8", "delta_t=0.42", "x_d=0.11"]


def _run(*args, timeout=300):
    p = subprocess.run(sweep_cmd("run", *args), capture_output=True, text=True, env=env(), timeout=timeout)
    assert p.returncode == 0, p.stdout + p.stderr
    return p


def test_screen_in_mujoco_confirm_in_pybullet_resume_and_report(tmp_path):
    out = tmp_path / "screen.csv"
    common = ["-o", out, "--engine", "mujoco", "--confirm", "pybullet", "--duration", DURATION,
              "-j", "2", "--no-progress", *grid_args(AXES, FIXED)]
    p = _run(*common, "--report", tmp_path / "rep")
    screen = read_results(out)
    assert len(screen) == 3 and engines_of(screen) == ["mujoco"]
    assert set(screen[screen["stride_radius_m"] > 0.08]["outcome"]) == {"ik_failed"}
    conf_path = tmp_path / "screen.confirm-pybullet.csv"
    conf = read_results(conf_path)
    chosen = select_for_confirmation(out)
    assert len(conf) == len(chosen) >= 1 and engines_of(conf) == ["pybullet"]
    assert sorted(conf["stride_radius_m"]) == sorted(p["stride_radius_m"] for p in chosen)
    # the same gaits, other engine: other keys (the engine is part of the settings)
    assert not set(conf["key"]) & set(screen["key"])
    table = confirmation_table(out, conf_path)
    assert table["confirmed"].all() and len(table) == len(chosen)
    rep = json.loads((tmp_path / "rep" / "report.json").read_text())
    assert rep["engines"] == ["mujoco"] and rep["confirmation"]["engines"] == ["pybullet"]
    assert rep["confirmation"]["stable_in_both"] == int(table["stable_in_both"].sum())
    md = (tmp_path / "rep" / "report.md").read_text()
    assert "## Confirmed in pybullet" in md and "stable in both" in md
    assert (tmp_path / "rep" / "confirmation.csv").exists()
    # rerun: both stages resume (nothing to do); --confirm-top 1 is a subset of what is done
    p = _run(*common, "--confirm-top", "1")
    assert "0 trials run" in p.stdout and "confirm: 0 trials run" in p.stdout, p.stdout
    assert len(read_results(conf_path)) == len(conf)


def test_engine_and_confirm_arguments_checked(tmp_path):
    for bad in (["--engine", "ode"], ["--confirm", "ode"], ["--confirm-top", "2"], ["--confirm-top", "0"]):
        p = subprocess.run(sweep_cmd("run", "-o", tmp_path / "x.csv", *bad, *grid_args(AXES, FIXED)),
                           capture_output=True, text=True, env=env(), timeout=60)
        assert p.returncode == 2, (bad, p.stdout, p.stderr)
        assert not (tmp_path / "x.csv").exists()


def test_sweep_settings_with_terrain_keep_flat_hashes():
    """--terrain puts the ground into the settings (and so into every key); flat ground keeps the hashes
    of settings without terrain."""
    from soft_quad_sim.config import SimConfig
    from soft_quad_sweep.cli import settings_with_terrain
    from soft_quad_sweep.evaluate import settings_for_key
    from soft_quad_sweep.storage import settings_hash

    base = {"duration_s": 3.0, "stop_on_fall": True, "settle_s": None, "sim_config": None}
    rough = settings_with_terrain(base, "rough:0.01,seed=3")
    assert SimConfig.from_dict(rough["sim_config"]).terrain.seed == 3
    flat = settings_with_terrain(base, "flat")
    assert settings_hash(settings_for_key(flat)) == settings_hash(settings_for_key(base))
    assert settings_hash(settings_for_key(rough)) != settings_hash(settings_for_key(base))
