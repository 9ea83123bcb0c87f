"""The whole command path of the pneumatics node, ROS-free: LimbCurves fields -> voltages.

validate (the LimbCurves contract of soft_quad_core.curves: finite, phi in
[0, pi], theta wrapped) -> law (*) of kinetostatics (eqs. 2, 9) ->
safety.check_pressures -> voltages in [0, V(ceiling)].
The node calls exactly this; the property-based tests fuzz exactly this.
"""
from __future__ import annotations

import numpy as np

from soft_quad_core.curves import validate_limb_curves as validate_curves

from .kinetostatics import NUM_MODULES, PneumaticCalibration, curves_to_pressures, pma_lengths_from_curves
from .safety import SafetyResult, check_pressures


def command_from_curves(theta, phi, cal: PneumaticCalibration, hard_max_pa: float, validated: bool = False):
    """-> (SafetyResult, PMA lengths (15,) or None). Never raises; invalid input -> vented result.

    ``validated``: theta and phi are already what :func:`validate_curves` returned (the node
    validates each message once, on arrival), so the check is not repeated.
    """
    if validated:
        th, ph = theta, phi
    else:
        try:
            th, ph = validate_curves(theta, phi)
        except ValueError as e:
            z = np.zeros(3 * NUM_MODULES)
            return SafetyResult(z, z.copy(), True, f"rejected limb_curves: {e}"), None
    res = check_pressures(curves_to_pressures(th, ph, cal), cal.ceiling_pa, hard_max_pa)
    if res.vented:
        return res, None
    return res, pma_lengths_from_curves(th, ph, cal)
