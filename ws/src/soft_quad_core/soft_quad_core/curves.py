"""Curve parameters (theta_j, phi_j) of the five modules: the LimbCurves contract and blends.

:func:`validate_limb_curves` is the LimbCurves contract
(soft_quad_msgs/msg/LimbCurves.msg), checked in one place.

Every consumer of ``limb_curves`` (the sim, the pneumatics command path)
calls :func:`validate_limb_curves` (on serialised messages through
:func:`limb_curves_from_cdr`); the message file states the same contract.
A command is one (theta, phi) pair per module, order FR, FL, BL,
BR, B, in the constant-curvature parameters of eq. (1):

* **Shape.** Exactly 5 numeric values each; anything else is refused.
* **Finite.** NaN or an infinity anywhere refuses the whole command: there
  is no safe guess for one bad value, so the consumer keeps its safe state
  (the sim keeps the last valid command, the pneumatics node vents).
* **theta** is the orientation of the bending plane, an angle: every finite
  value is accepted and wrapped to [-pi, pi). theta and theta + 2 pi give
  the same module shape, so refusing one of them would be arbitrary.
* **phi** is the bending angle and is *not* periodic: it must lie in
  [0, pi] (Table II's bending range), with a tolerance of 1e-9 rad for
  rounding, and is then clipped into [0, pi]. phi < 0 or phi > pi is
  refused. A consumer whose modules bend less (``phi_max`` < pi, e.g. a
  stiffer simulated limb) saturates valid commands at ``phi_max``; it does
  not refuse them.
"""
from __future__ import annotations

import math

import numpy as np

from .cdr import read_stamped_f64
from .constants import NUM_MODULES, PHI_MAX_RAD

#: rounding tolerance on the phi range [rad]
PHI_TOLERANCE_RAD = 1e-9


def wrap_angle(a):
    """Angle(s) wrapped to [-pi, pi)."""
    return (np.asarray(a, dtype=float) + math.pi) % (2 * math.pi) - math.pi


def validate_limb_curves(theta, phi, phi_max: float = PHI_MAX_RAD) -> tuple[np.ndarray, np.ndarray]:
    """Check one LimbCurves command; return (theta (5,) wrapped, phi (5,) in [0, phi_max]).

    Raises ValueError with the reason when the command breaks the contract
    (module docstring). ``phi_max`` in (0, pi] is the consumer's own bending
    limit: valid phi above it are saturated, not refused.
    """
    if not 0.0 < phi_max <= PHI_MAX_RAD:
        raise ValueError(f"phi_max must be in (0, pi], got {phi_max!r}")
    try:
        th = np.asarray(theta, dtype=float)
        ph = np.asarray(phi, dtype=float)
    except (TypeError, ValueError) as e:
        raise ValueError(f"malformed curve parameters: {e}") from None
    if th.shape != (NUM_MODULES,) or ph.shape != (NUM_MODULES,):
        raise ValueError(f"need {NUM_MODULES} theta and {NUM_MODULES} phi values (FR, FL, BL, BR, B), "
                         f"got shapes {th.shape} and {ph.shape}")
    if not (np.all(np.isfinite(th)) and np.all(np.isfinite(ph))):
        raise ValueError(f"non-finite curve parameters: theta={th.tolist()} phi={ph.tolist()}")
    if np.any(ph < -PHI_TOLERANCE_RAD) or np.any(ph > PHI_MAX_RAD + PHI_TOLERANCE_RAD):
        raise ValueError(f"phi outside [0, pi]: {ph.tolist()}")
    return wrap_angle(th), np.clip(ph, 0.0, phi_max)


def limb_curves_from_cdr(raw: bytes, phi_max: float = PHI_MAX_RAD) -> tuple[int, np.ndarray, np.ndarray]:
    """(stamp [ns], theta, phi) of a serialised LimbCurves, validated by :func:`validate_limb_curves`.

    The message's bytes hold its header, then theta[5] and phi[5] (float64); a subscription with
    ``raw=True`` hands them over, and no message object is built. Raises ValueError for bytes too
    short to be a LimbCurves and for a command that breaks the contract.
    """
    stamp_ns, v = read_stamped_f64(raw, 2 * NUM_MODULES)
    th, ph = validate_limb_curves(v[:NUM_MODULES], v[NUM_MODULES:], phi_max)
    return stamp_ns, th, ph


# -- bending vectors and blends ------------------------------------------------------------

def bending_vectors(theta, phi):
    """kappa = phi (cos theta, sin theta), shape (..., 2): a module's bend as a plane vector.

    Mixing bending vectors (not theta and phi) blends two shapes without a
    jump when theta wraps or a module passes through straight.
    """
    theta = np.asarray(theta, dtype=float)
    phi = np.asarray(phi, dtype=float)
    return np.stack([phi * np.cos(theta), phi * np.sin(theta)], axis=-1)


def from_bending_vectors(k, theta_if_straight=0.0):
    """Inverse of :func:`bending_vectors`: (theta, phi).

    theta is undefined for a straight module; there it is ``theta_if_straight``
    (a scalar or an array broadcast against the result). phi <= 1e-12 counts
    as straight.
    """
    k = np.asarray(k, dtype=float)
    phi = np.hypot(k[..., 0], k[..., 1])
    theta = np.where(phi > 1e-12, np.arctan2(k[..., 1], k[..., 0]), theta_if_straight)
    return theta, phi


def smoothstep(u):
    """s(u) = 3 u^2 - 2 u^3 of u clipped to [0, 1]: 0 -> 1 with zero slope at both ends."""
    u = np.clip(np.asarray(u, dtype=float), 0.0, 1.0)
    s = u * u * (3.0 - 2.0 * u)
    return float(s) if s.ndim == 0 else s


def blend_from_pose(theta, phi, theta0, phi0, t, blend_s: float):
    """Cross-fade (N, 5) curves from a pose (theta0, phi0) (5,) into them over ``blend_s`` seconds.

    The bending vectors are mixed with the weight smoothstep(t / blend_s), as
    the gait generator does when it switches gaits (its ``blend_time_s``).
    ``t`` (N,) are the samples' times since the blend started. Returns new
    (theta, phi) arrays; theta of a straight module stays the input's.
    ``blend_s`` <= 0 returns the inputs.
    """
    if blend_s <= 0:
        return theta, phi
    s = np.asarray(smoothstep(np.asarray(t, dtype=float) / blend_s))[:, None, None]
    k = (1.0 - s) * bending_vectors(theta0, phi0) + s * bending_vectors(theta, phi)
    return from_bending_vectors(k, theta)
