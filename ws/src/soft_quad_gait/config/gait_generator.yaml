# Parameters of gait_generator (soft_quad_gait). Load with
#   ros2 run soft_quad_gait gait_generator --ros-args --params-file config/gait_generator.yaml
# Write every float with a decimal point (rclpy refuses 1 for a double).
# Defaults: the paper's best trot (Sec. V-C): rho = 6 cm, D = 0.2, x_d = 10 cm,
# f = 0.8 Hz, delta_t = 0.42 s. Ranges (enforced by the parameter descriptors)
# are Table IV's; every change is validated against the whole gait
# (reachability, eq. 20, turn limits) and rejected with the reason if invalid.
gait_generator:
  ros__parameters:
    # --- gait (GaitParams fields) ---
    gait: trot               # trot | crawl | stand
    frequency_hz: 0.8        # f = 1/tau [Hz], [0.25, 1.25]
    stride_radius_m: 0.06    # rho [m], [0.04, 0.10]; inner-limb rho_I of an eqs. 21-25 turn (eq. 24)
    duty_cycle: 0.2          # D, [0.1, 0.5]; fixes the stance angle varphi = pi D
    x_d_m: 0.10              # x_d [m], [0.07, 0.11], along +X_j (down)
    delta_t_s: 0.42          # Delta t [s], [0.42, 1.67]; trot stance lasts t_s + Delta t (eq. 20)
    turn_radius_m: 0.0       # eqs. 21-25 design radius lambda [m] of the start-up gait; 0 straight, > 0 left (REP-103)
                             # (cmd_vel and gait_command turn at an ACHIEVED radius, through the gait map)
    omega_d_rad: 1.5707963267948966   # crawl phase shift between diagonal pairs, [0, pi]
    direction: 1             # +1 forward, -1 backward
    heel_offset_m: 0.0       # d_O = d_I in eq. (24) [m]; 0 = from the kinematics (0.08 reproduces the paper's example)
    differential_stride: 0.0 # [-2, 2]: inner stride (1 - |delta|) rho, > 0 left; the gait map's turn lever
    body_bend_rad: 0.0       # [-pi, pi]: body bend phi_B, + = curved for a left turn; the gait map's bend lever
    # --- node ---
    rate_hz: 100.0           # limb_curves rate on the node clock (use_sim_time works) [Hz], [1, 2000]
    horizon_s: 0.0           # send samples this long before their stamps (applied at their stamps) [s], [0, 0.5]
    start_standing: false    # true: hold the stance pose until a command arrives
    frame_id: base_link
    # --- switching ---
    blend_time_s: 0.5                 # cross-fade old -> new gait [s] (phase-continuous)
    max_change_per_sample_rad: 0.25   # hard bound on |d kappa_j| per sample, kappa = phi (cos theta, sin theta)
    # --- teleop: cmd_vel = net forward speed [m/s], mean yaw rate [rad/s] (REP-103), through the gait map ---
    teleop_timeout_s: 2.0             # back to stand after this long without cmd_vel / gait_command; 0 = never
                                      # (0 for teleop_twist_keyboard, which sends once per key press)
    cmd_vel_deadband_mps: 0.005       # |linear.x| below this = 0
    cmd_vel_yaw_deadband_rad_s: 0.005 # |angular.z| below this = straight
    gait_map_file: ""                 # "" = the package's map of the default PyBullet model
    # --- closed loop on odometry (nav_msgs/Odometry on odom_topic) ---
    odom_topic: odom
    closed_loop: true                 # correct the map once per gait cycle when odometry arrives
    closed_loop_gain_speed: 0.5       # [0, 1] fraction of a cycle's speed error corrected per cycle
    closed_loop_gain_yaw: 0.5         # [0, 1] the same for the yaw rate
    closed_loop_max_speed_correction_mps: 0.05   # [0, 1] |map target - command| bound [m/s]
    closed_loop_max_yaw_correction_rad_s: 0.15   # [0, 2] [rad/s]
    closed_loop_settle_s: 0.5         # [0, 10] wait after a gait change (blend end) before measuring [s]
    odom_timeout_s: 1.0               # [0.05, 60] older odometry counts as lost: feedforward only [s]
    # --- start ---
    wait_for_subscribers: 0           # publish no limb_curves until it has this many subscribers (scripts/run.sh: 3)
    wait_timeout_s: 30.0              # ... and publish anyway after this long [wall s]
