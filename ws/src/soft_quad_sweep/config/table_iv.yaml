# The paper's Table IV gait parameter grid (Sec. IV-C), SI units.
# 7 x 5 x 5 x 7 x 5 = 6125 straight trot gaits.
#   soft_quad_sweep run --grid config/table_iv.yaml -o table_iv.parquet
# Names are soft_quad_gait.gaits.GaitParams fields.
description: Table IV (rho 4-10 cm, D 0.1-0.5, x_d 7-11 cm, f 0.25-1.25 Hz, delta_t 5 values)
axes:
  stride_radius_m: [0.04, 0.05, 0.06, 0.07, 0.08, 0.09, 0.10]
  duty_cycle: [0.1, 0.2, 0.3, 0.4, 0.5]
  x_d_m: [0.07, 0.08, 0.09, 0.10, 0.11]
  frequency_hz: [0.25, 0.35, 0.50, 0.65, 0.80, 0.95, 1.25]
  delta_t_s: [1.67, 0.95, 0.67, 0.51, 0.42]
fixed:
  gait: trot
  turn_radius_m: 0.0
delta_t:
  mode: grid
