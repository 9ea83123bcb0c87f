"""Stable trial keys and resumable CSV / Parquet result files."""
import subprocess
import sys

import pytest

from soft_quad_sweep import storage
from soft_quad_sweep.storage import ResultFileError, read_results, read_rows, trial_key

P = {"gait": "trot", "stride_radius_m": 0.06, "duty_cycle": 0.2, "x_d_m": 0.1,
     "frequency_hz": 0.8, "delta_t_s": 0.42}
S = {"duration_s": 2.0, "stop_on_fall": True}


def test_key_is_stable_and_sensitive():
    k = trial_key(P, S)
    assert k == trial_key(dict(reversed(list(P.items()))), dict(S))  # order-free
    assert k == trial_key(dict(P, stride_radius_m=0.06 + 1e-16), S)  # float noise
    assert k == trial_key(dict(P, stride_radius_m=0.1 - 0.04), S)    # 0.06000000000000001
    assert k != trial_key(dict(P, stride_radius_m=0.07), S)
    assert k != trial_key(P, dict(S, duration_s=3.0))                # settings are part of it
    # the same in another interpreter (no randomised hash())
    code = ("from soft_quad_sweep.storage import trial_key;"
            f"print(trial_key({P!r}, {S!r}))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == k


def _row(i, **kw):
    r = dict(P, key=f"k{i}", index=i, outcome="ok", mean_speed_mps=0.1 * i, fell=False, message="")
    r.update(kw)
    return r


@pytest.mark.parametrize("name", ["r.csv", "r.parquet"])
def test_write_read_round_trip(tmp_path, name):
    out = tmp_path / name
    storage.write_rows(out, [_row(i) for i in range(5)] + [_row(9, something_new=3.5)])
    df = read_results(out)
    assert list(df["key"]) == ["k0", "k1", "k2", "k3", "k4", "k9"]
    assert df["mean_speed_mps"].iloc[3] == pytest.approx(0.3)
    assert '"something_new": 3.5' in df["extra_json"].iloc[5]
    # appending (resume) keeps the old rows
    storage.write_rows(out, [_row(5)])
    assert storage.done_keys(out) == {"k0", "k1", "k2", "k3", "k4", "k5", "k9"}


def test_csv_partial_last_line_is_dropped_and_repaired(tmp_path):
    out = tmp_path / "r.csv"
    storage.write_rows(out, [_row(i) for i in range(3)])
    with open(out, "a") as fh:
        fh.write("k3,3,,trot,0.06,0.2")  # a kill mid-row
    assert storage.done_keys(out) == {"k0", "k1", "k2"}
    storage.write_rows(out, [_row(4)])  # the writer cuts the partial line first
    rows = read_rows(out)
    assert [r["key"] for r in rows] == ["k0", "k1", "k2", "k4"]


def test_parquet_tmp_parts_ignored(tmp_path):
    out = tmp_path / "r.parquet"
    storage.write_rows(out, [_row(0)])
    (out / "part-x-00009.parquet.tmp").write_bytes(b"half a file")
    assert storage.done_keys(out) == {"k0"}


def test_foreign_csv_refused(tmp_path):
    out = tmp_path / "r.csv"
    out.write_text("a,b\n1,2\n")
    with pytest.raises(ResultFileError, match="columns differ"):
        storage.open_writer(out)
    with pytest.raises(ResultFileError):
        storage.open_writer(tmp_path / "r.txt")


def test_duplicate_keys_last_wins(tmp_path):
    out = tmp_path / "r.csv"
    storage.write_rows(out, [_row(1, mean_speed_mps=1.0), _row(1, mean_speed_mps=2.0)])
    df = read_results(out)
    assert len(df) == 1 and df["mean_speed_mps"].iloc[0] == 2.0
