"""The last line between a pressure command and the regulators.

Policy (documented, tested by property-based fuzzing in tests/pneumatics):

* The effective ceiling is min(ceiling_pa, hard_max_pa, ITV3050 full scale).
  If ceiling_pa or hard_max_pa is not a finite positive number the whole
  command is vented (all 0 V).
* The command must be exactly 15 numbers (a flat sequence or array of size
  15). Anything else (wrong length, nested/ragged, strings, None) -> vent
  all 15 channels: a malformed command says nothing trustworthy about any
  channel.
* Any NaN or +-inf anywhere -> vent all (same reasoning: the command is
  corrupt, and one PMA left pressurised while its neighbours vent can bend
  a limb violently).
* Finite values are clamped per channel to [0, ceiling]: negatives vent that
  PMA (0 V; the ITV3050's 5 kPa floor is "exhaust"), values above the
  ceiling saturate at the ceiling.
* Finally the voltages are clipped to [0, V(ceiling)] and anything that is not
  finite becomes 0 V (belt and braces; this can never raise).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .devices import ITV3050_P_MAX_PA, itv3050_voltage_for_pressure

NUM_CHANNELS = 15


@dataclass
class SafetyResult:
    voltages: np.ndarray                   # (15,) [V], always in [0, V(ceiling)]
    pressures_pa: np.ndarray               # (15,) the pressures actually commanded
    vented: bool = False                   # True if the whole command was rejected
    reason: str = ""                       # why it was vented / clamped ("" if clean)
    clamped: list = field(default_factory=list)   # channel indices that were clamped


def effective_ceiling_pa(ceiling_pa, hard_max_pa) -> float:
    """min(ceiling, hard max, ITV full scale); NaN if either input is unusable."""
    try:
        c = float(ceiling_pa)
        h = float(hard_max_pa)
    except (TypeError, ValueError):
        return math.nan
    if not (math.isfinite(c) and math.isfinite(h)) or c <= 0 or h <= 0:
        return math.nan
    return min(c, h, ITV3050_P_MAX_PA)


def voltage_ceiling(ceiling_pa, hard_max_pa) -> float:
    """V(ceiling): the highest voltage safe_voltages can ever return (0 if unusable)."""
    c = effective_ceiling_pa(ceiling_pa, hard_max_pa)
    if not math.isfinite(c):
        return 0.0
    return float(max(0.0, itv3050_voltage_for_pressure(c)))


def _zeros(reason: str) -> SafetyResult:
    return SafetyResult(np.zeros(NUM_CHANNELS), np.zeros(NUM_CHANNELS), True, reason)


def check_pressures(pressures_pa, ceiling_pa, hard_max_pa) -> SafetyResult:
    """Apply the policy above; never raises. See :func:`safe_voltages`."""
    ceil = effective_ceiling_pa(ceiling_pa, hard_max_pa)
    if not math.isfinite(ceil):
        return _zeros(f"unusable ceiling/hard max ({ceiling_pa!r}, {hard_max_pa!r})")
    try:
        p = np.asarray(pressures_pa, dtype=float)
    except (TypeError, ValueError, OverflowError) as e:
        return _zeros(f"malformed command: {e}")
    if p.ndim != 1 or p.size != NUM_CHANNELS:
        return _zeros(f"malformed command: expected {NUM_CHANNELS} values, got shape {p.shape}")
    if not np.all(np.isfinite(p)):
        bad = [int(i) for i in np.flatnonzero(~np.isfinite(p))]
        return _zeros(f"non-finite pressure on channel(s) {bad}")
    clamped = [int(i) for i in np.flatnonzero((p < 0.0) | (p > ceil))]
    p = np.clip(p, 0.0, ceil)
    v = itv3050_voltage_for_pressure(p)
    vmax = voltage_ceiling(ceil, ceil)
    v = np.where(np.isfinite(v), v, 0.0)
    v = np.clip(v, 0.0, vmax)
    reason = f"clamped channel(s) {clamped} to [0, {ceil:.0f} Pa]" if clamped else ""
    return SafetyResult(v, p, False, reason, clamped)


def clamp_pressure_table(pressures_pa, ceiling_pa, hard_max_pa) -> np.ndarray:
    """``check_pressures(row).pressures_pa`` of every row of an (n, 15) table, at once.

    A row with a non-finite value vents (zeros), like a single command;
    an unusable ceiling vents every row. The table must be (n, 15).
    """
    p = np.asarray(pressures_pa, dtype=float)
    if p.ndim != 2 or p.shape[1] != NUM_CHANNELS:
        raise ValueError(f"expected an (n, {NUM_CHANNELS}) pressure table, got shape {p.shape}")
    ceil = effective_ceiling_pa(ceiling_pa, hard_max_pa)
    if not math.isfinite(ceil):
        return np.zeros_like(p)
    ok = np.all(np.isfinite(p), axis=1)
    out = np.clip(np.where(ok[:, None], p, 0.0), 0.0, ceil)
    return out


def safe_voltages(pressures_pa, ceiling_pa, hard_max_pa) -> np.ndarray:
    """Pressure command (15,) [Pa gauge] -> regulator voltages (15,) in [0, V(ceiling)].

    NaN/inf anywhere, wrong length or malformed -> all 0 V (vent); negative ->
    0 V for that channel; above the ceiling -> V(ceiling). See module doc.
    """
    return check_pressures(pressures_pa, ceiling_pa, hard_max_pa).voltages
