# Table IV with delta_t derived from eq. (20), delta_t = tau (k - D), instead
# of gridded: k = D + 1/3, i.e. delta_t = tau/3, which reproduces Table IV's
# 0.95, 0.67, 0.51, 0.42 s at f = 0.35, 0.50, 0.65, 0.80 Hz.  1225 gaits.
# Use `k: [..]` instead of k_minus_d for a constant k (points with k <= D are
# recorded as outcome "invalid").
description: Table IV, delta_t from eq. (20) with k - D = 1/3
axes:
  stride_radius_m: [0.04, 0.05, 0.06, 0.07, 0.08, 0.09, 0.10]
  duty_cycle: [0.1, 0.2, 0.3, 0.4, 0.5]
  x_d_m: [0.07, 0.08, 0.09, 0.10, 0.11]
  frequency_hz: [0.25, 0.35, 0.50, 0.65, 0.80, 0.95, 1.25]
fixed:
  gait: trot
  turn_radius_m: 0.0
delta_t:
  mode: eq20
  k_minus_d: [0.3333333333333333]
