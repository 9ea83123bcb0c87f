"""soft_quad_pneumatics: Curve parameters to PMA pressures and regulator voltages (eqs. 2, 7-9), simulated supply or NI DAQ backend, and the energy monitor (eqs. 26-27)."""
