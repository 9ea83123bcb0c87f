# Parameters of the recorder node:
#   ros2 run soft_quad_analysis recorder --ros-args --params-file \
#     $(ros2 pkg prefix soft_quad_analysis)/share/soft_quad_analysis/config/recorder.yaml
recorder:
  ros__parameters:
    output: ""                 # "" = ./rosbag2_YYYY_MM_DD-HH_MM_SS
    topics: [limb_curves, pma_pressures, regulator_voltages, supply/pressure, supply/flow,
             diagnostics, energy, odom, joint_states, foot_contacts, /clock, cmd_vel, gait_command,
             /tf, /tf_static, robot_description]
    all_topics: false
    chunk_size_bytes: 262144   # crash loss <= one chunk ...
    flush_interval_s: 0.5      # ... and <= this much time of messages
    fsync: true
    discovery_period_s: 0.5
    queue_depth: 1000
    status_period_s: 5.0
    metadata: [""]             # e.g. ["label=trot_opt", "gait=trot", "terrain=flat"]
