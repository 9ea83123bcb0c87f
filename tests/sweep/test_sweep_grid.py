"""Grid definition: Table IV default, YAML and flags, eq. (20) delta_t, bad input."""
import math
from pathlib import Path

import pytest
import yaml

from soft_quad_sweep import paper
from soft_quad_sweep.grid import GridError, GridSpec, apply_cli_overrides, eq20_delta_t, parse_values

PKG = Path(__file__).resolve().parents[2] / "ws" / "src" / "soft_quad_sweep"


def test_table_iv_default_is_6125_points():
    g = GridSpec.table_iv()
    assert len(g) == 7 * 5 * 5 * 7 * 5 == 6125
    pts = list(g.points())
    assert len(pts) == 6125
    assert len({tuple(sorted(p.items())) for p in pts}) == 6125
    assert sorted({p["stride_radius_m"] for p in pts}) == [0.04, 0.05, 0.06, 0.07, 0.08, 0.09, 0.10]
    assert sorted({p["frequency_hz"] for p in pts}) == [0.25, 0.35, 0.5, 0.65, 0.8, 0.95, 1.25]
    assert sorted({p["delta_t_s"] for p in pts}) == [0.42, 0.51, 0.67, 0.95, 1.67]
    assert all(p["gait"] == "trot" and p["turn_radius_m"] == 0.0 for p in pts)


def test_config_yaml_is_table_iv():
    g = GridSpec.from_yaml(PKG / "config" / "table_iv.yaml")
    assert list(g.points()) == list(GridSpec.table_iv().points())


def test_yaml_round_trip(tmp_path):
    g = GridSpec.table_iv()
    g.set_axis("rho", [0.05, 0.06])
    g.set_fixed("D", 0.2)
    f = tmp_path / "g.yaml"
    f.write_text(yaml.safe_dump(g.to_dict(), sort_keys=False))
    g2 = GridSpec.from_yaml(f)
    assert list(g2.points()) == list(g.points())
    f.write_text(yaml.safe_dump(g.to_dict()))  # sorted keys: other order, same points
    key = lambda p: tuple(sorted(p.items()))  # noqa: E731
    assert sorted(map(key, GridSpec.from_yaml(f).points())) == sorted(map(key, g.points()))
    assert len(g2) == 2 * 5 * 7 * 5


def test_flags_override_axes_and_fixed():
    g = apply_cli_overrides(GridSpec.table_iv(), axes=["rho=0.04:0.10:4", "f=0.8"],
                            fixed=["D=0.2", "x_d=0.1", "delta_t=0.42"])
    assert g.axes["stride_radius_m"] == [0.04, 0.06, 0.08, 0.1]
    assert len(g) == 4
    assert all(p["duty_cycle"] == 0.2 and p["delta_t_s"] == 0.42 for p in g.points())


def test_eq20_k_minus_d_default_reproduces_table_iv_delta_t():
    """delta_t = tau (k - D) with k - D = 1/3 gives Table IV's 0.95, 0.67, 0.51, 0.42 s."""
    for f, dt in zip([0.35, 0.50, 0.65, 0.80], [0.95, 0.67, 0.51, 0.42]):
        assert eq20_delta_t(f, 0.2, k_minus_d=paper.DEFAULT_K_MINUS_D)["delta_t_s"] == pytest.approx(dt, abs=0.006)
    # Fig. 5: tau = 4 s, delta_t = 1.34 s
    assert eq20_delta_t(0.25, 0.2, k_minus_d=1 / 3)["delta_t_s"] == pytest.approx(1.34, abs=0.01)
    g = GridSpec.table_iv()
    g.set_delta_t("eq20")
    assert "delta_t_s" not in g.axes and len(g) == 1225
    for p in g.points():
        assert p["delta_t_s"] == pytest.approx(1 / (3 * p["frequency_hz"]))
        assert p["k"] == pytest.approx(p["duty_cycle"] + 1 / 3)


def test_eq20_constant_k_and_k_not_above_d():
    r = eq20_delta_t(0.8, 0.2, k=0.5333)
    assert r["delta_t_s"] == pytest.approx(1.25 * 0.3333)
    assert math.isnan(eq20_delta_t(0.8, 0.5, k=0.4)["delta_t_s"])  # k <= D: no delta_t
    g = GridSpec.from_dict({"axes": {"duty_cycle": [0.1, 0.5], "frequency_hz": [0.8]},
                            "delta_t": {"mode": "eq20", "k": [0.3, 0.6]}})
    pts = list(g.points())
    assert len(pts) == 4 and g.axis_names() == ["duty_cycle", "frequency_hz", "k"]
    assert sum(math.isnan(p["delta_t_s"]) for p in pts) == 1  # D=0.5, k=0.3


@pytest.mark.parametrize("bad", [
    {"axes": {"frequency_hz": [float("nan")]}},
    {"axes": {"frequency_hz": [float("inf")]}},
    {"axes": {"frequency_hz": [0.0]}},
    {"axes": {"nonsense": [1]}},
    {"axes": {"duty_cycle": []}},
    {"axes": {"duty_cycle": "abc"}},
    {"axes": {"duty_cycle": [0.1, 0.1]}},
    {"axes": {"duty_cycle": [True]}},
    {"axes": {"duty_cycle": [0.1]}, "delta_t": {"mode": "magic"}},
    {"axes": {"delta_t_s": [0.4]}, "delta_t": {"mode": "eq20", "k": 0.5}},
    {"delta_t": {"mode": "eq20", "k": 0.5, "k_minus_d": 0.3}},
    {"delta_t": {"mode": "eq20", "k_minus_d": -0.1}},
    {"axes": {"x_d_m": [0.1]}, "surprise": 1},
    ["not", "a", "mapping"],
])
def test_bad_grids_raise_clear_errors(bad):
    with pytest.raises(GridError):
        GridSpec.from_dict(bad)


def test_bad_yaml_file(tmp_path):
    f = tmp_path / "bad.yaml"
    f.write_text("axes: [unclosed")
    with pytest.raises(GridError, match="not valid YAML"):
        GridSpec.from_yaml(f)
    with pytest.raises(GridError, match="cannot read"):
        GridSpec.from_yaml(tmp_path / "missing.yaml")


@pytest.mark.parametrize("spec", ["", "1:2", "1:2:x", "1:2:0", "a,b", "nan", "1:inf:3"])
def test_bad_value_specs(spec):
    with pytest.raises(GridError):
        g = GridSpec()
        g.set_axis("f", parse_values(spec, "f"))
