# ROS parameters of the sim node (ros2 run soft_quad_sim sim --ros-args --params-file config/sim.yaml)
sim:
  ros__parameters:
    real_time_factor: 1.0
    gui: false
    config_file: ""          # a SimConfig YAML such as config/soft_quad.yaml; "" = defaults
    time_step_s: 0.004166666666666667
    state_every_n_steps: 4
    actuator_lag_s: 0.0
    control_mode: ""         # "" = the config file's (default position); position | spring
    wait_for_subscribers: 0  # hold at t = 0 until odom has this many subscribers (scripts/run.sh: 2)
    wait_timeout_s: 30.0
    record_path: ""
    record_fps: 15.0
