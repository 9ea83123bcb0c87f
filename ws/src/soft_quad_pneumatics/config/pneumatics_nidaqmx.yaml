# The real robot: NI PCI-6703 (AO, regulators) + PCI-6255 (AI, supply sensors).
pneumatics:
  ros__parameters:
    backend: nidaqmx
    rate_hz: 100.0
    watchdog_timeout_s: 0.25
    ceiling_pa: 325000.0
    hard_max_pa: 350000.0
    ao_channels: "Dev1/ao0:14"       # order FR1 FR2 FR3 FL1 ... B3 (PmaPressures index)
    ai_pressure_channel: "Dev2/ai0"  # SMC PSE530, 1-5 V
    ai_flow_channel: "Dev2/ai1"      # SMC PFM711, 1-5 V
    ai_sample_rate_hz: 1000.0
    ai_terminal_config: DEFAULT
