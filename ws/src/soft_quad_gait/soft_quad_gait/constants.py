"""Geometry and physical constants of the soft quadruped (Table II of the paper).

Single source of truth for the robot's geometry: every package of the stack
imports these instead of repeating numbers. SI units throughout.

Module order (every per-module array of the stack): FR, FL, BL, BR, B, i.e.
the paper's limbs 1, 2, 3, 4 and the body module 5.
"""
import math

MODULE_NAMES = ("FR", "FL", "BL", "BR", "B")
FR, FL, BL, BR, B = range(5)
LIMBS = (FR, FL, BL, BR)
LEFT_LIMBS = (FL, BL)
RIGHT_LIMBS = (FR, BR)

# Table II, soft limb (Fig. 2C); the body module is an identical module.
MODULE_LENGTH_M = 0.24          # L, unactuated PMA / module length
MODULE_RADIUS_M = 0.02          # r, PMA offset from the module's centreline
MODULE_MASS_KG = 0.15           # m, per module
BENDING_STIFFNESS_NM_PER_RAD = 1.18   # K_b at 325 kPa, eq. (9)
# Table II calls this "damping coefficient K_e = 730 N m^-1"; the unit printed
# in the paper is N/m although the name says damping. Kept under the name the
# project's contract uses; consumers must decide what it multiplies.
DAMPING_N_PER_M = 730.0

# Table II, quadruped (Fig. 1A)
BODY_LENGTH_M = 0.32            # L_M
BODY_WIDTH_M = 0.54             # W_M
BODY_HEIGHT_M = 0.04            # h
ROBOT_MASS_KG = 0.85            # M, without the supply tubes

# Bending ceiling phi_j in [0, 180 deg] (Table II).
PHI_MAX_RAD = math.pi

# Number of PMAs per module, eq. (1): i = 1..3 at angles 2*pi*(i-1)/3 from +X_j.
PMAS_PER_MODULE = 3
NUM_MODULES = 5
NUM_LIMBS = 4
