"""The paper's numbers the sweep tool reproduces or compares against (SI units).

Table IV: the gait parameter grid of the PyBullet study (Sec. IV-C).
Table V: the stable ("optimised") region found there.
Sec. V-C: the best trot on the prototype.
"""
from __future__ import annotations

#: Table IV, converted to SI (rho and x_d were given in cm).
TABLE_IV = {
    "stride_radius_m": [0.04, 0.05, 0.06, 0.07, 0.08, 0.09, 0.10],
    "duty_cycle": [0.1, 0.2, 0.3, 0.4, 0.5],
    "x_d_m": [0.07, 0.08, 0.09, 0.10, 0.11],
    "frequency_hz": [0.25, 0.35, 0.50, 0.65, 0.80, 0.95, 1.25],
    "delta_t_s": [1.67, 0.95, 0.67, 0.51, 0.42],
}

#: Table V: stable region per parameter, (low, high), SI.
TABLE_V = {
    "stride_radius_m": (0.04, 0.08),
    "duty_cycle": (0.1, 0.3),
    "x_d_m": (0.08, 0.10),
    "frequency_hz": (0.65, 1.0),
    "delta_t_s": (0.42, 0.67),
}

#: Sec. IV-C ranges the grid discretises (used as the optimiser's default box).
PAPER_RANGES = {
    "stride_radius_m": (0.04, 0.10),
    "duty_cycle": (0.1, 0.5),
    "x_d_m": (0.07, 0.11),
    "frequency_hz": (0.25, 1.25),
    "delta_t_s": (0.42, 1.67),
}

#: Sec. V-C: best stable trot of the prototype (also Fig. 9).
PAPER_BEST_TROT = {
    "stride_radius_m": 0.06, "duty_cycle": 0.2, "x_d_m": 0.10,
    "frequency_hz": 0.80, "delta_t_s": 0.42,
}

#: Display names / units for reports.
LABELS = {
    "stride_radius_m": ("rho", "m"),
    "duty_cycle": ("D", "-"),
    "x_d_m": ("x_d", "m"),
    "frequency_hz": ("f", "Hz"),
    "delta_t_s": ("delta_t", "s"),
    "k": ("k", "-"),
    "turn_radius_m": ("lambda", "m"),
    "omega_d_rad": ("omega_d", "rad"),
}

#: Default k - D of eq. (20) that reproduces Table IV's delta_t column:
#: delta_t = tau / 3 gives 0.95, 0.67, 0.51, 0.42 s for f = 0.35, 0.50, 0.65,
#: 0.80 Hz (and Fig. 5's 1.34 s at tau = 4 s).  Table IV's 1.67 s is 5/3 s,
#: i.e. tau/3 at f = 0.2 Hz, a frequency outside the grid: not reproduced.
DEFAULT_K_MINUS_D = 1.0 / 3.0
