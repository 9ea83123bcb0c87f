"""A second scripts/setup.sh run is quick and rebuilds nothing."""
import os
import subprocess
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def _run_setup():
    env = {k: v for k, v in os.environ.items() if not k.startswith(("AMENT_", "COLCON_"))}
    t0 = time.monotonic()
    out = subprocess.run(["bash", str(REPO / "scripts" / "setup.sh")], cwd=REPO, env=env,
                         capture_output=True, text=True, timeout=900)
    return out, time.monotonic() - t0


def _install_snapshot():
    inst = REPO / "ws" / "install"
    return {str(p): p.lstat().st_mtime_ns for p in inst.rglob("*")}


def test_second_setup_run_rebuilds_nothing():
    first, _ = _run_setup()  # brings the workspace up to date if ws/src changed
    assert first.returncode == 0, first.stdout + first.stderr
    before = _install_snapshot()
    build_log = REPO / "ws" / "log" / "latest_build"
    log_target = os.path.realpath(build_log) if build_log.exists() else None
    second, secs = _run_setup()
    assert second.returncode == 0, second.stdout + second.stderr
    assert "packages up to date" in second.stdout
    assert "nothing rebuilt" in second.stdout, second.stdout
    assert "colcon build" not in second.stdout
    assert _install_snapshot() == before, "ws/install changed on a no-op re-run"
    if log_target:
        assert os.path.realpath(build_log) == log_target, "a new colcon build ran"
    print(f"no-op setup re-run took {secs:.1f} s")
