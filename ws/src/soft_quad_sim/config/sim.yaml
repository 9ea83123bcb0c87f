# ROS parameters of the sim node (ros2 run soft_quad_sim sim --ros-args --params-file config/sim.yaml)
sim:
  ros__parameters:
    real_time_factor: 1.0
    engine: ""               # "" = the config file's (default pybullet); pybullet | mujoco
    gui: false
    config_file: ""          # a SimConfig YAML such as config/soft_quad.yaml; "" = defaults
    terrain: ""              # "" = the config file's (default flat); e.g. slope:0.17 | clutter:0.02 | rough:0.01,seed=3
    time_step_s: 0.004166666666666667
    state_every_n_steps: 4
    actuator_lag_s: 0.0
    control_mode: ""         # "" = the config file's (default position); position | spring
    wait_for_subscribers: 0  # hold at t = 0 until odom has this many subscribers (scripts/run.sh: 2)
    wait_for_state_subscribers: 0  # ... and joint_states, foot_contacts, /tf have N each (scripts/run.sh: 1, the recorder)
    wait_timeout_s: 30.0     # ... and, with lockstep, for the first limb_curves
    lockstep: false          # apply limb_curves at their stamps, wait for the controller (scripts/run.sh: true)
    lockstep_period_s: 0.01  # the controller's sample period: 1 / gait_generator rate_hz
    lockstep_timeout_s: 1.0  # step on with the last command after waiting this long (wall) [s]
    clock_period_s: 0.01     # publish /clock every this much sim time (and while waiting); 0 = every step [s]
    end_time_s: 0.0          # hold the simulation at this sim time (scripts/run.sh: --duration-s); 0 = run on [s]
    state_with_clock: false  # odom, joint_states, foot_contacts, /tf held for the next /clock, one burst (scripts/run.sh: true)
    tf_period_s: 0.03333333333333333  # /tf (odom -> base_link, every link) every this much sim time; 0 = none [s]
    record_path: ""
    record_fps: 15.0
