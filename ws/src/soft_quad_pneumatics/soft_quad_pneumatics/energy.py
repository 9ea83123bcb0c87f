"""Pneumatic energy, eq. (26), energy saving, eq. (27), and cost of transport.

E = integral of P_in * Vdot dt   (26)

Conventions (say which one a number uses; they differ by 2x or more):

* ``gauge`` (the paper's, default): P_in is the gauge supply pressure (what
  the PSE530 reads) and Vdot the flow at ANR (what the PFM711 reads).
* ``absolute``: (P_gauge + p_atm) * Vdot_ANR.
* ``exergy``: isothermal exergy of the compressed air drawn,
  p_a * Vdot_ANR * ln(P_abs / p_a), with p_a = 101.3 kPa (the ANR reference,
  taken as ambient).

Integration: trapezoid over the sample stamps. A sample older than the last
accepted one is dropped and counted in ``out_of_order``; a sample with the
same stamp replaces the last value (zero-width interval). An interval longer
than ``gap_threshold_s`` is counted in ``gaps`` and NOT integrated (no data,
no invented energy); its length is summed in ``gap_time_s`` and left out of
``elapsed_s``. Non-finite or negative pressure/flow samples are rejected and
counted in ``invalid``.
"""
from __future__ import annotations

import bisect
import math

import numpy as np

from soft_quad_core.constants import P_ATM_PA, STANDARD_GRAVITY_MPS2

from .devices import P_ANR_PA

CONVENTIONS = ("gauge", "absolute", "exergy")


def pneumatic_power_w(p_gauge_pa, q_m3s, convention: str = "gauge"):
    """Instantaneous power [W] of gauge pressure [Pa] and ANR flow [m^3/s] (integrand of eq. 26)."""
    p = np.asarray(p_gauge_pa, dtype=float)
    q = np.asarray(q_m3s, dtype=float)
    if convention == "gauge":
        return p * q
    if convention == "absolute":
        return (p + P_ATM_PA) * q
    if convention == "exergy":
        p_abs = np.maximum(p + P_ATM_PA, P_ANR_PA)
        return P_ANR_PA * q * np.log(p_abs / P_ANR_PA)
    raise ValueError(f"unknown convention {convention!r}; use one of {CONVENTIONS}")


class EnergyIntegrator:
    """Streaming trapezoidal integral of eq. (26); see the module doc for the rules."""

    def __init__(self, convention: str = "gauge", gap_threshold_s: float = 0.5):
        if convention not in CONVENTIONS:
            raise ValueError(f"unknown convention {convention!r}; use one of {CONVENTIONS}")
        g = float(gap_threshold_s)
        if not (math.isfinite(g) and g > 0):
            raise ValueError(f"gap_threshold_s must be finite and > 0, got {gap_threshold_s!r}")
        self.convention = convention
        self.gap_threshold_s = g
        self.reset()

    def reset(self) -> None:
        self.energy_j = 0.0
        self.power_w = 0.0
        self.elapsed_s = 0.0
        self.gaps = 0
        self.gap_time_s = 0.0
        self.out_of_order = 0
        self.invalid = 0
        self.samples = 0
        self._last_t: float | None = None
        self._last_w = 0.0

    def add(self, t_s: float, p_pa: float, q_m3s: float) -> bool:
        """Add one sample (stamp [s], gauge pressure [Pa], ANR flow [m^3/s]); True if accepted."""
        try:
            t, p, q = float(t_s), float(p_pa), float(q_m3s)
        except (TypeError, ValueError):
            self.invalid += 1
            return False
        if not (math.isfinite(t) and math.isfinite(p) and math.isfinite(q)) or q < 0 or p < -P_ATM_PA:
            self.invalid += 1
            return False
        w = float(pneumatic_power_w(p, q, self.convention))
        if self._last_t is None:
            self._last_t, self._last_w, self.power_w = t, w, w
            self.samples += 1
            return True
        dt = t - self._last_t
        if dt < 0:
            self.out_of_order += 1
            return False
        if dt > self.gap_threshold_s:
            self.gaps += 1
            self.gap_time_s += dt
        else:
            self.energy_j += 0.5 * (self._last_w + w) * dt
            self.elapsed_s += dt
        self._last_t, self._last_w, self.power_w = t, w, w
        self.samples += 1
        return True

    def add_series(self, t_s, p_pa, q_m3s) -> int:
        """:meth:`add` of every sample of the sequences in turn, the same state afterwards (a tighter
        loop for the gauge convention); returns the number of samples accepted."""
        if self.convention != "gauge":
            return sum(self.add(t, p, q) for t, p, q in zip(t_s, p_pa, q_m3s))
        tl = np.asarray(t_s, dtype=float).tolist()
        pl = np.asarray(p_pa, dtype=float).tolist()
        ql = np.asarray(q_m3s, dtype=float).tolist()
        isfinite, gap = math.isfinite, self.gap_threshold_s
        energy, elapsed, last_t, last_w = self.energy_j, self.elapsed_s, self._last_t, self._last_w
        accepted = 0
        for t, p, q in zip(tl, pl, ql):
            if not (isfinite(t) and isfinite(p) and isfinite(q)) or q < 0 or p < -P_ATM_PA:
                self.invalid += 1
                continue
            w = p * q      # pneumatic_power_w, gauge
            if last_t is not None:
                dt = t - last_t
                if dt < 0:
                    self.out_of_order += 1
                    continue
                if dt > gap:
                    self.gaps += 1
                    self.gap_time_s += dt
                else:
                    energy += 0.5 * (last_w + w) * dt
                    elapsed += dt
            last_t, last_w = t, w
            accepted += 1
        self.energy_j, self.elapsed_s, self._last_t, self._last_w = energy, elapsed, last_t, last_w
        if accepted:
            self.power_w = last_w
        self.samples += accepted
        return accepted

    @property
    def mean_power_w(self) -> float:
        return self.energy_j / self.elapsed_s if self.elapsed_s > 0 else 0.0


class SupplyPairer:
    """Pairs the supply pressure and flow streams sample by sample for eq. (26).

    The two sensors are sampled together and published with the same stamp
    on two topics, whose messages may arrive in any order relative to each
    other (a burst of ten pressures, then ten flows). A flow sample is paired
    with the pressure of the same stamp; failing that, once no pressure of
    that stamp can come any more (a newer pressure has arrived, or
    ``max_pending`` flows are waiting), with the latest pressure before it
    (zero-order hold) if that is at most ``max_age_s`` older, else it is
    counted in ``stale``. Pairs come out in the order the flows arrived, so
    the energy does not depend on how the two streams interleave.
    """

    def __init__(self, max_age_s: float, max_pending: int = 100):
        self.max_age_s = float(max_age_s)
        self.max_pending = int(max_pending)
        self._pt: list[float] = []      # pressure stamps, ascending
        self._pv: list[float] = []
        self._flows: list[tuple[float, float]] = []
        self._last_flow: float | None = None
        self.stale = 0

    def pressure(self, t: float, p: float) -> list[tuple[float, float, float]]:
        """Add a pressure sample; returns the (t, p, q) pairs now complete."""
        i = bisect.bisect_left(self._pt, t)
        if i < len(self._pt) and self._pt[i] == t:
            self._pv[i] = p
        else:
            self._pt.insert(i, t)
            self._pv.insert(i, p)
        return self._drain()

    def flow(self, t: float, q: float) -> list[tuple[float, float, float]]:
        """Add a flow sample; returns the (t, p, q) pairs now complete.

        A flow older than one already paired goes straight out (with the
        pressure nearest to it), for the integrator to count as out of order.
        """
        if self._last_flow is not None and t < self._last_flow and self._pt:
            i = min(bisect.bisect_left(self._pt, t), len(self._pt) - 1)
            return [(t, self._pv[i], q)]
        self._flows.append((t, q))
        return self._drain()

    def _drain(self) -> list[tuple[float, float, float]]:
        out = []
        while self._flows:
            t, q = self._flows[0]
            i = bisect.bisect_left(self._pt, t)
            if i < len(self._pt) and self._pt[i] == t:
                out.append((t, self._pv[i], q))
            elif (self._pt and self._pt[-1] > t) or len(self._flows) > self.max_pending:
                if i > 0 and t - self._pt[i - 1] <= self.max_age_s:
                    out.append((t, self._pv[i - 1], q))
                else:
                    self.stale += 1
            else:
                break                   # its pressure may still come
            self._flows.pop(0)
            self._last_flow = t
        # pressures older than anything still needed
        keep_from = (self._flows[0][0] if self._flows else (self._pt[-1] if self._pt else 0.0)) - self.max_age_s
        k = bisect.bisect_left(self._pt, keep_from)
        if k > 1:
            del self._pt[:k - 1], self._pv[:k - 1]
        return out

    def reset(self) -> None:
        self._pt.clear()
        self._pv.clear()
        self._flows.clear()
        self._last_flow = None
        self.stale = 0


def integrate_series(t_s, p_pa, q_m3s, convention="gauge", gap_threshold_s=0.5) -> EnergyIntegrator:
    """Convenience: feed whole arrays through an EnergyIntegrator."""
    e = EnergyIntegrator(convention, gap_threshold_s)
    for t, p, q in zip(np.asarray(t_s, float), np.asarray(p_pa, float), np.asarray(q_m3s, float)):
        e.add(t, p, q)
    return e


def cost_of_transport(energy_j: float, mass_kg: float, distance_m: float) -> float:
    """CoT = E / (m g d) (Sec. V-G). d == 0 gives inf (0 if E == 0 too)."""
    e, m, d = float(energy_j), float(mass_kg), float(distance_m)
    if not (math.isfinite(e) and math.isfinite(m) and math.isfinite(d)):
        raise ValueError("energy, mass and distance must be finite")
    if e < 0 or m <= 0 or d < 0:
        raise ValueError(f"need energy >= 0, mass > 0, distance >= 0 (got {e}, {m}, {d})")
    if d == 0:
        return 0.0 if e == 0 else math.inf
    return e / (m * STANDARD_GRAVITY_MPS2 * d)


def energy_saving_percent(e_baseline_j: float, e_j: float) -> float:
    """Eq. (27): (E_baseline - E) / E_baseline * 100 (baseline = crawling in the paper)."""
    b, e = float(e_baseline_j), float(e_j)
    if not (math.isfinite(b) and math.isfinite(e)) or b <= 0:
        raise ValueError(f"baseline energy must be finite and > 0, got {e_baseline_j!r}")
    return (b - e) / b * 100.0


def gait_energy(gait, duration_s: float, dt: float = 0.01, supply=None, calibration=None,
                convention: str = "gauge", include_fill: bool = True) -> dict:
    """Open-loop energy of a gait: commanded curves -> pressures -> supply model -> eq. (26).

    ``gait`` is a soft_quad_gait Gait (uses ``sample_array``); ``supply`` a
    SupplyModel (reset here) or SupplyConfig or None; ``calibration`` a
    PneumaticCalibration or None. The pressures pass through the same safety
    clamp as the node. PMA volumes follow the commanded lengths (eq. 2).
    ``include_fill``: start from vented PMAs (True, default: the energy
    includes inflating the robot from 0 to its first pose, as on the real
    robot) or from the steady state of the first command (False: the
    periodic cost of the gait alone).
    Returns energy_j, mean_power_w, duration_s, air_anr_m3, peak_flow_m3s.
    """
    from .kinetostatics import DEFAULT_CALIBRATION, curves_to_pressures, pma_lengths_from_curves
    from .safety import check_pressures, clamp_pressure_table
    from .supply import SupplyConfig, SupplyModel

    duration_s, dt = float(duration_s), float(dt)
    if not (math.isfinite(duration_s) and duration_s > 0 and math.isfinite(dt) and 0 < dt <= duration_s):
        raise ValueError(f"need 0 < dt <= duration_s, finite (got dt={dt}, duration_s={duration_s})")
    cal = calibration or DEFAULT_CALIBRATION
    if supply is None or isinstance(supply, SupplyConfig):
        supply = SupplyModel(supply)
    supply.reset()
    n = int(round(duration_s / dt))
    t = np.arange(n) * dt
    theta, phi, _stance, _phase = gait.sample_array(t)
    p = curves_to_pressures(theta, phi, cal)
    lengths = pma_lengths_from_curves(theta, phi, cal)
    integ = EnergyIntegrator(convention, gap_threshold_s=max(10 * dt, 0.5))
    if not include_fill:
        supply.settle(check_pressures(p[0], cal.ceiling_pa, cal.hard_max_pa).pressures_pa, lengths[0])
    s = supply.state
    integ.add(0.0, s.supply_pressure_pa, 0.0)
    cmd = clamp_pressure_table(p, cal.ceiling_pa, cal.hard_max_pa)
    ps, flow = supply.step_series(cmd, dt, lengths)
    integ.add_series([(k + 1) * dt for k in range(n)], ps, flow)
    air = 0.0
    peak = 0.0
    for qk in flow.tolist():
        air += qk * dt
        peak = max(peak, qk)
    return {"energy_j": integ.energy_j, "mean_power_w": integ.mean_power_w,
            "duration_s": n * dt, "air_anr_m3": air, "peak_flow_m3s": peak,
            "convention": convention}
