# SimConfig (Table II + model/solver settings), SI units; load with SimConfig.from_yaml
sim:
  module_length_m: 0.24
  module_radius_m: 0.02
  module_mass_kg: 0.15
  discs_per_module: 8
  bending_stiffness_nm_per_rad: 1.18
  damping_n_per_m: 730.0
  bending_damping_nms_per_rad: 0.005
  phi_max_rad: 3.141592653589793
  body_length_m: 0.32
  body_width_m: 0.54
  body_height_m: 0.04
  robot_mass_kg: 0.85
  friction: 0.6
  terrain:                       # the ground (soft_quad_sim/terrain.py), seeded: flat | slope | clutter | rough
    kind: flat                   # e.g. kind: slope, slope_rad: 0.17; kind: rough, amplitude_m: 0.01, seed: 0
  friction_boost: 1.08
  restitution: 0.0
  gravity_mps2: 9.81
  actuator_lag_s: 0.0
  engine: pybullet               # pybullet (the paper's engine, default) | mujoco
  time_step_s: 0.004166666666666667
  solver_iterations: 10
  disc_inertia_scale: 50.0
  coupler_inertia_scale: 50.0
  control_mode: position        # position (paper Sec. IV-B, default) | spring
  position_gain: 1.0
  velocity_gain: 1.0
  position_max_torque_nm: 0.0    # 0 -> K_b * phi_max = 3.71 N*m (eq. 9)
  mujoco_servo_impedance: 0.99   # MuJoCo only: share of a position servo's velocity error removed per step
  mujoco_contact_timeconst_s: 0.02  # MuJoCo only: contact solref time constant (damping ratio 1)
  fall_tilt_rad: 1.0471975511965976
  fall_height_m: 0.0
