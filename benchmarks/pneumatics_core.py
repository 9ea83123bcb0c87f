#!/usr/bin/env python3
"""Benchmark: the ROS-free command path and the supply model, per call.

    source scripts/env.sh && python benchmarks/pneumatics_core.py
"""
import time

import numpy as np

from soft_quad_pneumatics.command import command_from_curves
from soft_quad_pneumatics.kinetostatics import DEFAULT_CALIBRATION, curves_to_pressures
from soft_quad_pneumatics.supply import SupplyModel


def per_call_us(fn, n):
    fn()
    t = time.perf_counter()
    for _ in range(n):
        fn()
    return (time.perf_counter() - t) / n * 1e6


def main():
    th = np.array([0.3, -0.3, 2.8, -2.8, 0.0])
    ph = np.array([1.2, 0.9, 2.5, 0.4, 0.0])
    print(f"command_from_curves (validate, eqs. 2/9, safety): "
          f"{per_call_us(lambda: command_from_curves(th, ph, DEFAULT_CALIBRATION, 350e3), 20000):.1f} us/call")
    big_t = np.random.default_rng(0).uniform(-3, 3, (100000, 5))
    big_p = np.random.default_rng(1).uniform(0, 3, (100000, 5))
    t = time.perf_counter()
    curves_to_pressures(big_t, big_p)
    print(f"curves_to_pressures vectorised: {(time.perf_counter() - t) / 1e5 * 1e9:.0f} ns/sample")
    m = SupplyModel()
    tgt = np.full(15, 2e5)
    print(f"SupplyModel.step: {per_call_us(lambda: m.step(tgt, 0.01), 20000):.1f} us/step")


if __name__ == "__main__":
    main()
