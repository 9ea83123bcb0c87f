"""Simulated regulators, tubes, PMAs and the shared supply (for backend "sim").

Model (estimates from the field notes, not measurements):

* Each of the 15 regulator+tube+PMA channels follows its (dead-time delayed)
  target as a first-order lag, exhaust slower than fill:
      dp/dt = (p_target(t - T_d) - p) / tau,  tau = tau_fill if p_target > p else tau_exhaust
  discretised exactly for a step-constant target: p += (p_t - p)*(1 - exp(-dt/tau)).
* The target is capped at the supply pressure (a regulator cannot exceed its
  inlet) and floored at 0 gauge.
* Volume of PMA i: V_i = A_bore * length_i + V_tube, length_i from eq. (2)
  (L + l_ji) when the caller passes it, else the rest length L.
* Air drawn from the supply (isothermal at the ANR temperature 20 degC): the
  ANR volume that enters PMA i during a step is
      dV_anr = max(0, d[(p_i + p_atm) * V_i]) / p_ANR,
  summed over PMAs. Exhaust vents to atmosphere and draws nothing.
  supply_flow_m3s = sum(dV_anr) / dt  [m^3/s at ANR].
* Supply pressure: constant compressor pressure (800 kPa gauge, Sec. V-A),
  optionally with a linear droop with flow, p_s = p_s0 - droop * Q.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from soft_quad_core.constants import MODULE_LENGTH_M, P_ATM_PA

from .devices import P_ANR_PA
from .kinetostatics import GEOMETRIC_AREA_M2, NUM_PMAS


@dataclass
class SupplyConfig:
    tau_fill_s: float = 0.15
    tau_exhaust_s: float = 0.25
    dead_time_s: float = 0.02
    supply_pressure_pa: float = 800e3          # gauge, compressor (Sec. V-A)
    droop_pa_per_m3s: float = 0.0              # linear supply droop with flow
    pma_bore_area_m2: float = GEOMETRIC_AREA_M2
    pma_rest_length_m: float = MODULE_LENGTH_M
    tube_volume_m3: float = math.pi * 0.002 ** 2 * 1.5   # 4 mm ID, 1.5 m per PMA
    atmospheric_pressure_pa: float = P_ATM_PA

    def validate(self) -> None:
        for k, v in self.__dict__.items():
            if not (isinstance(v, (int, float)) and math.isfinite(v)):
                raise ValueError(f"SupplyConfig.{k} must be finite, got {v!r}")
        for k in ("tau_fill_s", "tau_exhaust_s", "supply_pressure_pa", "pma_bore_area_m2",
                  "pma_rest_length_m", "atmospheric_pressure_pa"):
            if getattr(self, k) <= 0:
                raise ValueError(f"SupplyConfig.{k} must be > 0")
        for k in ("dead_time_s", "droop_pa_per_m3s", "tube_volume_m3"):
            if getattr(self, k) < 0:
                raise ValueError(f"SupplyConfig.{k} must be >= 0")


@dataclass
class SupplyState:
    pma_pressure_pa: np.ndarray     # (15,) gauge
    supply_pressure_pa: float       # gauge, at the regulator inlet
    supply_flow_m3s: float          # ANR, drawn from the supply during the last step
    pma_volume_m3: np.ndarray       # (15,) incl. tube
    t_s: float                      # model time since reset


class SupplyModel:
    """Stateful model; call :meth:`step` with a constant-over-dt target."""

    def __init__(self, config: SupplyConfig | None = None):
        self.config = config or SupplyConfig()
        self.config.validate()
        self.reset()

    def reset(self) -> None:
        c = self.config
        self._t = 0.0
        self._p = np.zeros(NUM_PMAS)
        self._vol = np.full(NUM_PMAS, c.pma_bore_area_m2 * c.pma_rest_length_m + c.tube_volume_m3)
        self._delay: deque = deque()   # (time the target was given, target)
        self._delayed_target = np.zeros(NUM_PMAS)
        self._flow = 0.0
        self._ps = c.supply_pressure_pa

    @property
    def state(self) -> SupplyState:
        return SupplyState(self._p.copy(), float(self._ps), float(self._flow), self._vol.copy(), self._t)

    def settle(self, target_pa, pma_length_m=None) -> SupplyState:
        """Jump to the steady state of a held target (no air accounted): a pre-inflated start."""
        tgt = np.asarray(target_pa, dtype=float).reshape(NUM_PMAS)
        tgt = np.where(np.isfinite(tgt), tgt, 0.0)
        self._p = np.clip(tgt, 0.0, self._ps)
        self._delayed_target = self._p.copy()
        self._delay.clear()
        self._vol = self._volume(pma_length_m)
        self._flow = 0.0
        return self.state

    def _volume(self, lengths) -> np.ndarray:
        c = self.config
        if lengths is None:
            ln = np.full(NUM_PMAS, c.pma_rest_length_m)
        else:
            ln = np.asarray(lengths, dtype=float).reshape(NUM_PMAS)
            ln = np.where(np.isfinite(ln), np.maximum(ln, 0.0), c.pma_rest_length_m)
        return c.pma_bore_area_m2 * ln + c.tube_volume_m3

    def step_series(self, targets_pa, dt: float, pma_lengths_m=None) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`step` over a table: row k of ``targets_pa`` (n, 15) held over step k.

        The same model as n calls of :meth:`step` (the same state afterwards,
        to rounding of the exponential), without building n states: returns
        (supply pressure (n,) [Pa gauge], supply flow (n,) [m^3/s ANR]) after
        each step.
        """
        c = self.config
        dt = float(dt)
        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be finite and > 0, got {dt!r}")
        tgt = np.asarray(targets_pa, dtype=float).reshape(-1, NUM_PMAS)
        tgt = np.where(np.isfinite(tgt), tgt, 0.0)
        n = len(tgt)
        if pma_lengths_m is None:
            vols = np.repeat(self._volume(None)[None, :], n, axis=0)
        else:
            ln = np.asarray(pma_lengths_m, dtype=float).reshape(n, NUM_PMAS)
            ln = np.where(np.isfinite(ln), np.maximum(ln, 0.0), c.pma_rest_length_m)
            vols = c.pma_bore_area_m2 * ln + c.tube_volume_m3
        fill = 1.0 - np.exp(-dt / np.full(NUM_PMAS, c.tau_fill_s))
        exhaust = 1.0 - np.exp(-dt / np.full(NUM_PMAS, c.tau_exhaust_s))
        pa, ps0, droop, dead = c.atmospheric_pressure_pa, c.supply_pressure_pa, c.droop_pa_per_m3s, c.dead_time_s
        # targets still in the dead time from earlier calls come first, then this table's rows
        pending = list(self._delay)
        given = [t for t, _ in pending]
        rows = [r for _, r in pending]
        t = self._t
        for _ in range(n):
            given.append(t)
            t += dt
        self._delay.clear()
        # which target is in force at each step (the dead time): -1 = the one in force before the call,
        # j = entry j of pending + this table's rows
        src = np.empty(n, dtype=np.intp)
        t = self._t
        nxt = 0                               # next not-yet-effective entry of given / rows + tgt
        npend = len(pending)
        cur = -1
        times = []
        for k in range(n):
            t_new = t + dt
            while nxt <= npend + k and given[nxt] + dead <= t_new - 1e-12:
                cur = nxt
                nxt += 1
            src[k] = cur
            times.append(t_new)
            t = t_new
        table = np.concatenate([np.asarray(self._delayed_target, dtype=float).reshape(1, NUM_PMAS)]
                               + [np.asarray(r, dtype=float).reshape(1, NUM_PMAS) for r in rows] + [tgt])
        delayed = table[src + 1] if n else np.zeros((0, NUM_PMAS))
        out = self._series_no_droop(delayed, vols, fill, exhaust, pa, ps0, dt) if droop == 0.0 else None
        if out is None:
            out = self._series_loop(delayed, vols, fill, exhaust, pa, ps0, droop, dt)
        ps_out, flow_out, p, ps = out
        for j in range(nxt, npend + n):
            self._delay.append((given[j], (rows[j] if j < npend else tgt[j - npend]).copy()))
        self._p, self._ps = p, ps
        if n:
            self._vol, self._t = vols[-1].copy(), times[-1]
            self._delayed_target = np.array(delayed[-1], dtype=float)
            self._flow = float(flow_out[-1])
        return ps_out, flow_out

    def _series_loop(self, delayed, vols, fill, exhaust, pa, ps0, droop, dt):
        """The steps of :meth:`step_series` one by one: (supply pressures, flows, last p, last ps)."""
        n = len(delayed)
        ps_out, flow_out = np.empty(n), np.empty(n)
        p, vol, ps = self._p, self._vol, self._ps
        for k in range(n):
            eff = np.clip(delayed[k], 0.0, ps)
            p_new = p + (eff - p) * np.where(eff > p, fill, exhaust)
            v_new = vols[k]
            anr = np.maximum((p_new + pa) * v_new - (p + pa) * vol, 0.0).sum() / P_ANR_PA
            flow = float(anr / dt)
            ps = max(0.0, ps0 - droop * flow)
            ps_out[k], flow_out[k] = ps, flow
            p, vol = p_new, v_new
        return ps_out, flow_out, p, ps

    def _series_no_droop(self, delayed, vols, fill, exhaust, pa, ps0, dt):
        """:meth:`_series_loop` without supply droop, the same numbers computed faster: the supply
        pressure is then ps0 after every step, so the targets in force are clipped as one table, each
        PMA's pressure follows its own scalar recursion (Python floats: the same IEEE operations as
        the arrays'), and the flows come from the whole pressure table at once. None (use the loop)
        if a flow is not finite (the loop's supply pressure would then not be ps0)."""
        n = len(delayed)
        if n == 0:
            return np.empty(0), np.empty(0), self._p, self._ps
        eff = np.empty_like(delayed)
        eff[0] = np.clip(delayed[0], 0.0, self._ps)
        eff[1:] = np.clip(delayed[1:], 0.0, max(0.0, ps0 - 0.0))
        P = np.empty((n + 1, NUM_PMAS))
        P[0] = self._p
        cols = []
        for e_col, p, f, x in zip(eff.T.tolist(), self._p.tolist(), fill.tolist(), exhaust.tolist()):
            col = []
            for e in e_col:
                p = p + (e - p) * (f if e > p else x)
                col.append(p)
            cols.append(col)
        P[1:] = np.array(cols).T
        V = np.empty((n + 1, NUM_PMAS))
        V[0] = self._vol
        V[1:] = vols
        anr = np.maximum((P[1:] + pa) * V[1:] - (P[:-1] + pa) * V[:-1], 0.0).sum(axis=1) / P_ANR_PA
        flow = anr / dt
        if not np.isfinite(flow).all():
            return None
        ps = max(0.0, ps0 - 0.0 * float(flow[-1]))
        return np.full(n, ps), flow, P[n].copy(), ps

    def step(self, target_pa, dt: float, pma_length_m=None) -> SupplyState:
        """Advance by ``dt`` [s] with gauge targets (15,); returns the new state.

        Non-finite targets are treated as 0 (vent): the model never invents pressure.
        """
        c = self.config
        dt = float(dt)
        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be finite and > 0, got {dt!r}")
        tgt = np.asarray(target_pa, dtype=float).reshape(NUM_PMAS)
        tgt = np.where(np.isfinite(tgt), tgt, 0.0)
        # dead time: a target takes effect dead_time_s after it was given
        self._delay.append((self._t, tgt.copy()))
        t_new = self._t + dt
        while self._delay and self._delay[0][0] + c.dead_time_s <= t_new - 1e-12:
            self._delayed_target = self._delay.popleft()[1]
        eff = np.clip(self._delayed_target, 0.0, self._ps)
        tau = np.where(eff > self._p, c.tau_fill_s, c.tau_exhaust_s)
        p_new = self._p + (eff - self._p) * (1.0 - np.exp(-dt / tau))
        vol_new = self._volume(pma_length_m)
        pa = c.atmospheric_pressure_pa
        d_pv = (p_new + pa) * vol_new - (self._p + pa) * self._vol
        anr = np.maximum(d_pv, 0.0).sum() / P_ANR_PA
        self._flow = float(anr / dt)
        self._ps = max(0.0, c.supply_pressure_pa - c.droop_pa_per_m3s * self._flow)
        self._p, self._vol, self._t = p_new, vol_new, t_new
        return self.state
