"""The main job's eq. (26) energy is as reproducible as its motion.

Every time base of the graph is the node clock (sim time), the supply model
advances on the commands' stamps, the energy monitor pairs and publishes by
stamp, every held start waits for its subscribers, and the sim holds at the
run's end, so neither the machine's load nor ``--fast`` changes the energy:
three runs at real time and three under ``--fast`` agree within 1 %.
"""
import json
import os
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
RUN = REPO / "scripts" / "run.sh"
DURATION_S = 10.0


def _energy(out: Path, fast: bool) -> float:
    args = ["bash", str(RUN), "--duration-s", f"{DURATION_S:g}", "--no-video", "--out", str(out)]
    p = subprocess.run(args + (["--fast"] if fast else []), capture_output=True, text=True,
                       timeout=300, env=dict(os.environ))
    log = (out / "graph.log").read_text() if (out / "graph.log").exists() else ""
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:] + log[-2000:]
    s = json.loads((out / "summary.json").read_text())
    e = s["headline"]["energy_j"]
    assert e > 0, s["energy"]
    # the monitor's live figure and eq. (26) over the bag's samples are the same integral
    assert s["energy"]["energy_eq26_same_window_j"] == pytest.approx(e, rel=1e-6), s["energy"]
    return e


@pytest.mark.slow
@pytest.mark.ros
def test_main_job_energy_reproducible_at_real_time_and_fast(ros_domain, tmp_path):
    runs = {f"{mode}{i}": _energy(tmp_path / f"{mode}{i}", mode == "fast")
            for mode in ("realtime", "fast") for i in range(3)}
    lo, hi = min(runs.values()), max(runs.values())
    print(f"eq. (26) energy over {DURATION_S:g} s of sim time [J]: "
          + ", ".join(f"{k} {v:.3f}" for k, v in runs.items()) + f"; spread {100 * (hi - lo) / lo:.4f} %")
    assert (hi - lo) / lo < 0.01, runs
