"""soft_quad_sweep: gait parameter sweeps (the paper's Table IV), Table V-style
reports and gait optimisation on top of the trial API (soft_quad_sim.trial).

ROS-free: the modules use numpy/pandas/dask/optuna only; see README.md.
"""
__all__ = ["grid", "storage", "evaluate", "executor", "report", "optimise", "paper"]
