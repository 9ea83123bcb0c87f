"""gait_energy's table path (clamp_pressure_table + SupplyModel.step_series) equals the step-by-step model."""
import math

import numpy as np
import pytest

from soft_quad_gait.gaits import PAPER_BEST_TROT, Gait, GaitParams
from soft_quad_pneumatics.energy import EnergyIntegrator, gait_energy
from soft_quad_pneumatics.kinetostatics import DEFAULT_CALIBRATION, curves_to_pressures, pma_lengths_from_curves
from soft_quad_pneumatics.safety import check_pressures, clamp_pressure_table
from soft_quad_pneumatics.supply import SupplyConfig, SupplyModel


def _energy_step_by_step(gait, duration_s, dt=0.01, cfg=None):
    cal = DEFAULT_CALIBRATION
    supply = SupplyModel(cfg)
    n = int(round(duration_s / dt))
    t = np.arange(n) * dt
    theta, phi, _, _ = gait.sample_array(t)
    p = curves_to_pressures(theta, phi, cal)
    lengths = pma_lengths_from_curves(theta, phi, cal)
    integ = EnergyIntegrator("gauge", gap_threshold_s=max(10 * dt, 0.5))
    integ.add(0.0, supply.state.supply_pressure_pa, 0.0)
    peak = air = 0.0
    for k in range(n):
        s = supply.step(check_pressures(p[k], cal.ceiling_pa, cal.hard_max_pa).pressures_pa, dt, lengths[k])
        integ.add((k + 1) * dt, s.supply_pressure_pa, s.supply_flow_m3s)
        air += s.supply_flow_m3s * dt
        peak = max(peak, s.supply_flow_m3s)
    return {"energy_j": integ.energy_j, "air_anr_m3": air, "peak_flow_m3s": peak}, supply


@pytest.mark.parametrize("params", [PAPER_BEST_TROT, GaitParams(frequency_hz=1.25, duty_cycle=0.2)])
def test_gait_energy_matches_step_by_step(params):
    ref, _ = _energy_step_by_step(Gait(params), 4.0)
    got = gait_energy(Gait(params), 4.0)
    for k, v in ref.items():
        assert got[k] == pytest.approx(v, rel=1e-12, abs=1e-15), k


def test_step_series_matches_steps_with_droop_and_dead_time():
    cfg = SupplyConfig(droop_pa_per_m3s=2e7, dead_time_s=0.035)
    rng = np.random.default_rng(3)
    tg = rng.uniform(-50e3, 400e3, size=(300, 15))
    tg[17, 4] = math.nan
    ln = rng.uniform(0.08, 0.12, size=(300, 15))
    a, b = SupplyModel(cfg), SupplyModel(cfg)
    ps, q = [], []
    for k in range(300):
        s = a.step(tg[k], 0.01, ln[k])
        ps.append(s.supply_pressure_pa)
        q.append(s.supply_flow_m3s)
    # in two parts: targets still in the dead time carry over from one call to the next
    ps1, q1 = b.step_series(tg[:101], 0.01, ln[:101])
    ps2, q2 = b.step_series(tg[101:], 0.01, ln[101:])
    np.testing.assert_allclose(np.concatenate([ps1, ps2]), ps, rtol=1e-12)
    np.testing.assert_allclose(np.concatenate([q1, q2]), q, rtol=1e-12, atol=1e-18)
    sa, sb = a.state, b.state
    np.testing.assert_allclose(sb.pma_pressure_pa, sa.pma_pressure_pa, rtol=1e-12)
    np.testing.assert_allclose(sb.pma_volume_m3, sa.pma_volume_m3, rtol=1e-15)
    assert sb.t_s == sa.t_s
    # and stepping on after a table gives the same as stepping on after steps
    np.testing.assert_allclose(b.step(tg[0], 0.01).pma_pressure_pa, a.step(tg[0], 0.01).pma_pressure_pa, rtol=1e-12)


def test_clamp_pressure_table_is_check_pressures_per_row():
    rng = np.random.default_rng(4)
    tab = rng.uniform(-1e5, 9e5, size=(50, 15))
    tab[3, 2] = math.inf
    tab[7, 0] = math.nan
    got = clamp_pressure_table(tab, 600e3, 700e3)
    for k in range(50):
        np.testing.assert_array_equal(got[k], check_pressures(tab[k], 600e3, 700e3).pressures_pa)
    assert not clamp_pressure_table(tab, math.nan, 700e3).any()
    with pytest.raises(ValueError):
        clamp_pressure_table(tab[0], 600e3, 700e3)


@pytest.mark.parametrize("dead", [0.0, 0.02, 0.035])
def test_step_series_without_droop_is_the_step_loop_bit_for_bit(dead, monkeypatch):
    """Without supply droop step_series takes a shortcut (the targets clipped as one table, one scalar
    recursion per PMA, the flows from the whole pressure table): the same numbers as its per-step loop."""
    cfg = SupplyConfig(dead_time_s=dead)
    rng = np.random.default_rng(7)
    tg = rng.uniform(-50e3, 900e3, size=(250, 15))
    tg[9, 3] = math.nan
    ln = rng.uniform(0.08, 0.12, size=(250, 15))

    def run():
        m = SupplyModel(cfg)
        out = [m.step_series(tg[:90], 0.01, ln[:90]), m.step_series(tg[90:], 0.01, ln[90:]),
               m.step_series(tg[:5], 0.01)]
        s = m.state
        return [a.tolist() for pair in out for a in pair], (s.pma_pressure_pa.tolist(), s.supply_pressure_pa,
                                                             s.supply_flow_m3s, s.pma_volume_m3.tolist(), s.t_s)

    fast = run()
    monkeypatch.setattr(SupplyModel, "_series_no_droop", lambda self, *a: None)
    assert run() == fast


@pytest.mark.parametrize("convention", ["gauge", "absolute", "exergy"])
def test_energy_integrator_add_series_is_add_in_turn(convention):
    rng = np.random.default_rng(5)
    t = np.cumsum(rng.uniform(-0.01, 0.04, 400))
    p = rng.uniform(-2e5, 8e5, 400)
    q = rng.uniform(-1e-4, 1e-3, 400)
    p[3] = math.nan
    a, b = EnergyIntegrator(convention, 0.05), EnergyIntegrator(convention, 0.05)
    n = sum(a.add(*x) for x in zip(t.tolist(), p.tolist(), q.tolist()))
    assert b.add_series(t, p, q) == n
    assert a.__dict__ == b.__dict__
    assert a.gaps and a.out_of_order and a.invalid       # every branch taken
