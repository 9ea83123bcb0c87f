energy_monitor:
  ros__parameters:
    mass_kg: 0.85                    # Table II
    convention: gauge                # gauge (paper, eq. 26) | absolute | exergy
    gap_threshold_s: 0.5
    atmospheric_pressure_pa: 101325.0
    publish_rate_hz: 10.0
    wait_for_subscribers: 0          # hold the EnergyState messages until energy has this many subscribers (scripts/run.sh: 1)
    wait_timeout_s: 30.0             # ... and publish anyway after this long [wall s]
