"""Report logic on hand-made result rows (the sweep itself is tested with the
real trial API in test_sweep_end_to_end.py): Table V comparison, stability
criterion, fastest gaits, heatmaps."""
import json

import pytest

from soft_quad_sweep import paper, storage
from soft_quad_sweep.grid import GridSpec
from soft_quad_sweep.report import compare_table_v, make_report, stable_mask


def _rows(stable_fn):
    rows = []
    for i, p in enumerate(GridSpec.table_iv().points()):
        ok = stable_fn(p)
        rows.append(dict(p, key=f"k{i}", index=i, outcome="ok" if ok else "fell",
                         mean_speed_mps=(0.1 + p["frequency_hz"] * p["stride_radius_m"]) if ok else 0.01,
                         fell=not ok))
    return rows


def _inside_table_v(p):
    return all(lo - 1e-9 <= p[k] <= hi + 1e-9 for k, (lo, hi) in paper.TABLE_V.items())


def test_region_equal_to_table_v_lists_only_the_off_grid_bound(tmp_path):
    out = tmp_path / "r.csv"
    storage.write_rows(out, _rows(_inside_table_v))
    rep = make_report(out, tmp_path / "rep", heatmaps=False)
    reg = rep["stable_region"]
    assert (reg["stride_radius_m"]["low"], reg["stride_radius_m"]["high"]) == (0.04, 0.08)
    assert (reg["frequency_hz"]["low"], reg["frequency_hz"]["high"]) == (0.65, 0.95)
    diffs = rep["differences"]
    # Table V's f upper bound 1.0 Hz is not a Table IV value: the closest we can get is 0.95
    assert [(d["param"], d["what"]) for d in diffs] == [("frequency_hz", "high")]
    assert diffs[0]["paper_value_in_grid"] is False
    md = (tmp_path / "rep" / "report.md").read_text()
    assert "f: high bound 0.95 vs paper 1 (paper's bound is not a grid value)" in md


def test_differences_are_listed_not_hidden(tmp_path):
    out = tmp_path / "r.parquet"
    storage.write_rows(out, _rows(lambda p: (_inside_table_v(p) and p["stride_radius_m"] != 0.06)
                                  or (p["duty_cycle"] == 0.5 and p["frequency_hz"] == 0.8
                                      and p["stride_radius_m"] == 0.05)))
    rep = make_report(out, tmp_path / "rep", heatmaps=True, top=3)
    texts = [d["text"] for d in rep["differences"]]
    assert any(t.startswith("D: high bound 0.5 vs paper 0.3") for t in texts)
    assert "rho: no stable gait at 0.06 inside our region" in texts
    assert len(rep["fastest"]) == 3
    speeds = [r["mean_speed_mps"] for r in rep["fastest"]]
    assert speeds == sorted(speeds, reverse=True)
    assert len(rep["heatmaps"]) == 10  # every pair of the 5 swept parameters
    for h in rep["heatmaps"]:
        assert (tmp_path / "rep" / h).read_bytes()[:4] == b"\x89PNG"
    json.loads((tmp_path / "rep" / "report.json").read_text())


def test_stability_needs_ok_and_headway():
    import pandas as pd
    df = pd.DataFrame({"outcome": ["ok", "ok", "fell", "ik_failed", "ok"],
                       "mean_speed_mps": [0.3, 0.01, 0.5, None, float("nan")]})
    assert list(stable_mask(df, 0.02)) == [True, False, False, False, False]
    assert list(stable_mask(df, 0.0)) == [True, True, False, False, False]


def test_no_stable_gait_at_all():
    region = {p: {"low": None, "high": None, "values": [1.0], "stable_values": []}
              for p in paper.TABLE_V}
    d = compare_table_v(region)
    assert len(d) == 5 and all(x["what"] == "no stable gait" for x in d)


def test_empty_results_refused(tmp_path):
    with pytest.raises(ValueError, match="no result rows"):
        make_report(tmp_path / "none.csv", tmp_path / "rep")


def test_bounds_beyond_a_small_grid_are_not_tested_not_different(tmp_path):
    # a 2 x 2 grid, all stable: rho 5-6 cm cannot tell where Table V's 4-8 cm region ends
    rows = [dict(stride_radius_m=r, duty_cycle=d, x_d_m=0.1, frequency_hz=0.8, delta_t_s=0.42,
                 key=f"k{i}{j}", index=2 * i + j, outcome="ok", mean_speed_mps=0.05, fell=False)
            for i, r in enumerate((0.05, 0.06)) for j, d in enumerate((0.2, 0.4))]
    out = tmp_path / "r.csv"
    storage.write_rows(out, rows)
    rep = make_report(out, tmp_path / "rep", heatmaps=True)
    texts = [d["text"] for d in rep["differences"]]
    assert "rho: high bound not tested (stable up to the grid's highest value 0.06; paper 0.08)" in texts
    assert "rho: low bound not tested (stable up to the grid's lowest value 0.05; paper 0.04)" in texts
    # D 0.2-0.4 tested: stable at 0.4 is a real difference; 0.1 below the grid is not tested
    assert any(t.startswith("D: high bound 0.4 vs paper 0.3") for t in texts), texts
    assert "D: low bound not tested (stable up to the grid's lowest value 0.2; paper 0.1)" in texts
    assert not any("vs paper 0.08" in t for t in texts)
    assert rep["heatmaps"] == ["heatmap_stride_radius_m__duty_cycle.png"]


def test_heatmap_speaks_cm_s_with_readable_labels_and_labelled_colour_bars(tmp_path, monkeypatch):
    """The heatmaps as a reader sees them: speeds in cm/s with one decimal, lengths in cm, tick and
    axis labels at a readable size, each colour bar labelled with its quantity and unit."""
    import matplotlib.figure

    figs = []
    save = matplotlib.figure.Figure.savefig
    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", lambda self, *a, **k: (figs.append(self),
                                                                                      save(self, *a, **k)))
    rows = [dict(stride_radius_m=r, duty_cycle=d, x_d_m=0.1, frequency_hz=0.8, delta_t_s=0.42,
                 key=f"k{i}{j}", index=2 * i + j, outcome="ok", mean_speed_mps=0.0456 + 0.01 * i, fell=False)
            for i, r in enumerate((0.05, 0.06)) for j, d in enumerate((0.2, 0.4))]
    out = tmp_path / "r.csv"
    storage.write_rows(out, rows)
    make_report(out, tmp_path / "rep", heatmaps=True)
    assert len(figs) == 1
    fig = figs[0]
    main_axes = [a for a in fig.axes if a.get_title()]
    bars = [a for a in fig.axes if not a.get_title()]
    assert len(main_axes) == 2 and len(bars) == 2
    assert {b.get_ylabel() for b in bars} == {"fraction stable [-]", "best stable speed [cm/s]"}
    assert all(b.yaxis.label.get_fontsize() >= 10 for b in bars)
    speed_ax = next(a for a in main_axes if a.get_title() == "best stable speed")
    cells = sorted(t.get_text() for t in speed_ax.texts)
    assert cells == ["4.6", "4.6", "5.6", "5.6"], cells          # cm/s, not 0.05 m/s
    for ax in main_axes:
        assert ax.get_xlabel().endswith("[cm]") or ax.get_ylabel().endswith("[cm]"), (ax.get_xlabel(),
                                                                                       ax.get_ylabel())
        assert ax.xaxis.label.get_fontsize() >= 10 and ax.yaxis.label.get_fontsize() >= 10
        ticks = [t for t in ax.get_xticklabels() + ax.get_yticklabels() if t.get_text()]
        assert ticks and all(t.get_fontsize() >= 10 for t in ticks)
    rho_ticks = [t.get_text() for t in speed_ax.get_xticklabels() + speed_ax.get_yticklabels()]
    assert "5" in rho_ticks and "6" in rho_ticks                  # rho in cm
