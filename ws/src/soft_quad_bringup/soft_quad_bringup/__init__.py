"""soft_quad_bringup: start the soft_quad graph without ROS launch (graph runner,
main job, paper reproduction), and parameter files for the whole robot."""
