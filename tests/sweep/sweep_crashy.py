"""Trial function for the worker-crash test: the real run_trial, except that
the worker process dies (as on a segfault inside Bullet) for rho = 5 cm."""
import os

from soft_quad_sim.trial import run_trial as _real


def run_trial(params, **kw):
    if abs(params.stride_radius_m - 0.05) < 1e-9:
        os._exit(3)
    return _real(params, **kw)
