"""Every node of the graph stops promptly on SIGINT and SIGTERM while it runs
on sim time with /clock stopped (the state a graph is in once the sim has been
stopped first): nothing may hang waiting for a timer that never fires."""
import signal
import time

import pytest

from sqtest import Procs, ws_exe

NODES = [
    ("soft_quad_gait", "gait_generator"),
    ("soft_quad_pneumatics", "pneumatics"),
    ("soft_quad_pneumatics", "energy_monitor"),
    ("soft_quad_analysis", "recorder"),
]


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_nodes_stop_on_signal_without_clock(ros_domain, procs, tmp_path, sig):
    started = []
    for pkg, exe in NODES:
        extra = ["-p", f"output:={tmp_path / f'bag-{sig}'}"] if exe == "recorder" else []
        started.append((exe, procs.spawn([ws_exe(pkg, exe), "--ros-args", "-p", "use_sim_time:=true", *extra],
                                         name=exe)))
    time.sleep(4.0)
    for exe, p in started:
        assert p.poll() is None, f"{exe} died early:\n{Procs.output(p)}"
    t0 = time.monotonic()
    for _exe, p in started:
        p.send_signal(sig)
    for exe, p in started:
        try:
            rc = p.wait(timeout=max(0.5, 8.0 - (time.monotonic() - t0)))
        except Exception:
            pytest.fail(f"{exe} did not stop within 8 s of {sig.name} under use_sim_time without /clock:\n"
                        + Procs.output(p)[-2000:])
        assert rc == 0, f"{exe} exited {rc}:\n{Procs.output(p)[-2000:]}"
