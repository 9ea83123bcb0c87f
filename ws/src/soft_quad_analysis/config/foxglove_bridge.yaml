# Parameters of the Foxglove live bridge:
#   ros2 run soft_quad_analysis foxglove_bridge --ros-args --params-file \
#     $(ros2 pkg prefix soft_quad_analysis)/share/soft_quad_analysis/config/foxglove_bridge.yaml
foxglove_bridge:
  ros__parameters:
    host: 127.0.0.1          # this machine only; 0.0.0.0 = every interface
    port: 8765               # ws://127.0.0.1:8765 in Foxglove
    topics: [""]             # "" = every topic of the graph but /parameter_events and /rosout
    discovery_period_s: 0.5
    queue_depth: 100
