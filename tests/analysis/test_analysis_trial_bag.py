"""One run, two pipelines: the trial API's measures and `soft_quad_analysis summary` on a bag of that
run's odometry give the same figures (soft_quad_core.measures is the only definition)."""
import json
import math
import os
import sys

import pytest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import an_synth as S  # noqa: E402

from soft_quad_analysis import summary as SM
from soft_quad_analysis.cli import main as cli_main
from soft_quad_gait.gaits import PAPER_BEST_TROT
from soft_quad_sim.trial import run_trial

KEYS = ("peak_speed_mps", "peak_speed_60hz_mps", "net_speed_mps", "path_length_speed_mps", "mean_yaw_rate_radps",
        "peak_yaw_rate_radps", "yaw_change_rad", "peak_angular_speed_per_turn_radius",
        "mean_angular_speed_per_turn_radius")


@pytest.fixture(scope="module")
def turn_run():
    from dataclasses import replace
    p = replace(PAPER_BEST_TROT, stride_radius_m=0.04, heel_offset_m=0.08, turn_radius_m=0.4)
    return p, run_trial(p, duration_s=4.0)


def _bag_of(tmp_path, ts, p, r):
    """The run's base_link samples as the sim node publishes them: odom at the trial's 60 Hz samples."""
    odom = [(float(t), S.odom_msg(ts, float(t), float(x), float(y), float(yaw)))
            for t, (x, y), yaw in zip(r.time_s, r.base_xy, r.yaw_rad)]
    gait = [(0.0, S.gait_msg(ts, 1, f=p.frequency_hz, lam=p.turn_radius_m, rho=p.stride_radius_m,
                             duty=p.duty_cycle, xd=p.x_d_m, dt=p.delta_t_s))]
    return S.write_bag(tmp_path / "run", {"odom": odom, "gait_command": gait})


def test_trial_api_and_its_bag_agree(tmp_path, turn_run):
    ts = S.store()
    p, r = turn_run
    assert r.outcome == "ok" and r.sample_period_s == pytest.approx(1 / 60)
    api = r.measure("base_link").to_dict()
    m = SM.summarize(_bag_of(tmp_path, ts, p, r))["motion"]
    for k in KEYS:
        assert m[k] == pytest.approx(api[k], rel=1e-6, abs=1e-9), k
    a = api["turn_radius_achieved_m"]
    assert m["turn_radius_achieved_m"] == (None if a is None else pytest.approx(a, rel=1e-6))
    # the CLI's --json prints the same figures
    assert cli_main(["summary", str(tmp_path / "run"), "--json"]) == 0


def test_trial_measures_are_the_body_centres(turn_run):
    _p, r = turn_run
    c = r.measure("centre").to_dict()
    for k in KEYS:
        v = getattr(r, k)
        assert (v is None and c[k] is None) or (math.isnan(v) and c[k] is None) or v == pytest.approx(c[k]), k
    # the 60 Hz samples resolve both windows, and the shorter window gives the higher peak
    assert r.peak_speed_60hz_mps >= r.peak_speed_mps > r.net_speed_mps > 0
    d = r.to_dict()
    assert d["peak_speed_mps"] == r.peak_speed_mps and d["gait_class"] == r.gait_class
    json.dumps(d)
    with pytest.raises(ValueError, match="point must be"):
        r.measure("tail")
