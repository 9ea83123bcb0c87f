"""The whole command path of the pneumatics node, ROS-free: LimbCurves fields -> voltages.

validate (finite, phi in [0, pi], theta wrapped) -> law (*) of kinetostatics
(eqs. 2, 9) -> safety.check_pressures -> voltages in [0, V(ceiling)].
The node calls exactly this; the property-based tests fuzz exactly this.
"""
from __future__ import annotations

import math

import numpy as np

from .kinetostatics import NUM_MODULES, PneumaticCalibration, curves_to_pressures, pma_lengths_from_curves
from .safety import SafetyResult, check_pressures

PHI_TOLERANCE_RAD = 1e-9


def validate_curves(theta, phi):
    """Return (theta wrapped to [-pi, pi) (5,), phi (5,)) or raise ValueError with the reason.

    theta is an angle, so any finite value is accepted and wrapped; phi must be
    finite and within [0, pi] (LimbCurves.msg, Table II), anything else is an
    invalid command.
    """
    try:
        th = np.asarray(theta, dtype=float)
        ph = np.asarray(phi, dtype=float)
    except (TypeError, ValueError) as e:
        raise ValueError(f"malformed curve parameters: {e}") from None
    if th.shape != (NUM_MODULES,) or ph.shape != (NUM_MODULES,):
        raise ValueError(f"need {NUM_MODULES} theta and {NUM_MODULES} phi values, "
                         f"got shapes {th.shape} and {ph.shape}")
    if not (np.all(np.isfinite(th)) and np.all(np.isfinite(ph))):
        raise ValueError(f"non-finite curve parameters: theta={th.tolist()} phi={ph.tolist()}")
    if np.any(ph < -PHI_TOLERANCE_RAD) or np.any(ph > math.pi + PHI_TOLERANCE_RAD):
        raise ValueError(f"phi outside [0, pi]: {ph.tolist()}")
    th = (th + math.pi) % (2 * math.pi) - math.pi
    return th, np.clip(ph, 0.0, math.pi)


def command_from_curves(theta, phi, cal: PneumaticCalibration, hard_max_pa: float):
    """-> (SafetyResult, PMA lengths (15,) or None). Never raises; invalid input -> vented result."""
    try:
        th, ph = validate_curves(theta, phi)
    except ValueError as e:
        z = np.zeros(3 * NUM_MODULES)
        return SafetyResult(z, z.copy(), True, f"rejected limb_curves: {e}"), None
    res = check_pressures(curves_to_pressures(th, ph, cal), cal.ceiling_pa, hard_max_pa)
    if res.vented:
        return res, None
    return res, pma_lengths_from_curves(th, ph, cal)
