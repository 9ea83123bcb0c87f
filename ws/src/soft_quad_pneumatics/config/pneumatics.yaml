# Parameters of the `pneumatics` node (ros2 run soft_quad_pneumatics pneumatics
#   --ros-args --params-file <this file>). SI units. See kinetostatics.py for
# the calibration (effective_area_m2 is 8x the 95 mm^2 bore area, documented).
pneumatics:
  ros__parameters:
    backend: sim                     # sim | nidaqmx
    rate_hz: 100.0                   # watchdog / supply-sensor loop
    watchdog_timeout_s: 0.25
    ceiling_pa: 325000.0             # Sec. V-C
    hard_max_pa: 350000.0            # read-only; raise explicitly
    effective_area_m2: 0.0007604265294842987
    baseline_pressure_pa: 162500.0
    bending_stiffness_nm_per_rad: 1.18
    radius_m: 0.02
    wait_for_subscribers: 0          # sim backend: hold the supply samples until supply/flow and supply/pressure each have this many (scripts/run.sh: 2)
    wait_timeout_s: 30.0             # ... and go on anyway after this long [wall s]
    # backend: sim
    tau_fill_s: 0.15
    tau_exhaust_s: 0.25
    dead_time_s: 0.02
    supply_pressure_pa: 800000.0
    droop_pa_per_m3s: 0.0
