"""One trial -> one result row.  Runs in worker processes (local or Dask).

:func:`evaluate_point` never raises: every failure becomes a row with an
outcome, so one bad point cannot stop a 6125-trial sweep.

Outcomes (``outcome`` column): those of :class:`soft_quad_sim.trial.TrialResult`
-- ``ok``, ``fell``, ``ik_failed`` (the gait library's ``UnreachableError``, as
the paper's inverse-kinematics failures at rho > 10 cm / x_d > 11 cm),
``unstable`` (NaN / explosion), ``invalid`` (parameters the gait library
rejects) -- plus ``invalid`` for eq. (20) points with ``k <= D`` (never
simulated) and ``error`` for an unexpected exception in the simulator (its
message is kept).

Early stop: trials run with ``run_trial(..., stop_on_fall=True)``; the
simulator ends a trial at the first instant its documented fall criterion
holds (see soft_quad_sim.trial), so fallen gaits cost little.
"""
from __future__ import annotations

import gc
import importlib
import math
import os
import socket
import time
import traceback
from collections.abc import Callable
from typing import Any

from .storage import METRIC_COLUMNS, settings_hash, trial_key

#: Defaults of the trial settings (documented in the CLI help).
DEFAULT_SETTINGS = {
    "duration_s": 10.0,      # the paper ran 10 s trials on the prototype (Sec. V-C)
    "stop_on_fall": True,
    "settle_s": None,        # None = run_trial's default
    "sim_config": None,      # dict for SimConfig.from_dict, None = defaults
    # energy and CoT of every ok trial from the supply model (about 40 ms a trial, a few % of
    # the trial); post-processing of the gait, so not part of a trial's key
    "objective_energy": True,
}
#: settings that do not change a trial's motion (left out of its key)
_NOT_IN_KEY = ("objective_energy",)

_TRIAL_FN_CACHE: dict[str, Callable] = {}
#: trial functions that take ``settle_cache`` (soft_quad_sim.trial.run_trial does)
_TAKES_CACHE: dict[Callable, bool] = {}
_SETTLE_CACHE = None


def settle_cache():
    """This process's :class:`soft_quad_sim.trial.SettleCache`: a worker reuses settled starts and
    engines between its trials (the same results; MuJoCo: about a tenth of a trial's steps saved)."""
    global _SETTLE_CACHE
    if _SETTLE_CACHE is None:
        from soft_quad_sim.trial import SettleCache
        _SETTLE_CACHE = SettleCache()
        # the modules and caches loaded by now live as long as the worker: out of the collector's
        # scans (about 1 ms a trial of garbage collection otherwise)
        gc.freeze()
    return _SETTLE_CACHE


def _takes_settle_cache(fn: Callable) -> bool:
    took = _TAKES_CACHE.get(fn)
    if took is None:
        import inspect
        try:
            took = "settle_cache" in inspect.signature(fn).parameters
        except (TypeError, ValueError):
            took = False
        _TAKES_CACHE[fn] = took
    return took


def resolve_trial_fn(path: str | None) -> Callable:
    """``"pkg.module:function"`` -> the callable (default: the real run_trial)."""
    path = path or "soft_quad_sim.trial:run_trial"
    fn = _TRIAL_FN_CACHE.get(path)
    if fn is None:
        mod, _, attr = path.partition(":")
        fn = getattr(importlib.import_module(mod), attr or "run_trial")
        _TRIAL_FN_CACHE[path] = fn
    return fn


def settings_for_key(settings: dict) -> dict:
    """The part of the settings that changes a trial's result (goes into keys)."""
    s = {k: settings.get(k, v) for k, v in DEFAULT_SETTINGS.items() if k not in _NOT_IN_KEY}
    if s["sim_config"] is None:
        s["sim_config"] = default_sim_config_dict()
    s["trial_fn"] = settings.get("trial_fn") or "soft_quad_sim.trial:run_trial"
    return s


def default_sim_config_dict() -> dict:
    from soft_quad_sim.config import SimConfig
    return SimConfig().to_dict()


_DEFAULTS: dict | None = None


def gait_defaults() -> dict:
    """GaitParams() defaults of the gait library."""
    global _DEFAULTS
    if _DEFAULTS is None:
        from soft_quad_gait.gaits import GaitParams
        _DEFAULTS = dict(GaitParams().to_dict())
    return _DEFAULTS


def gait_params_fields(point: dict) -> dict:
    """The full GaitParams of a grid point: its values over the defaults, so a
    point that leaves a field out and one that gives the default value share
    one key."""
    from .grid import known_fields
    fields = known_fields()
    out = {k: v for k, v in gait_defaults().items() if k in fields}
    out.update({k: v for k, v in point.items() if k in fields})
    return out


def evaluate_point(point: dict, settings: dict, index: int | None = None,
                   key: str | None = None) -> dict:
    """Run one trial for ``point`` (GaitParams fields + optional ``k``)."""
    t0 = time.perf_counter()
    c0 = time.process_time()
    settings = dict(DEFAULT_SETTINGS, **(settings or {}))
    gp = gait_params_fields(point)
    ks = settings_for_key(settings)
    row: dict[str, Any] = dict(point)
    row.update(gp)
    row["index"] = index
    row["key"] = key or trial_key(gp, ks)
    row["settings_hash"] = settings_hash(ks)
    row["host"] = socket.gethostname()
    row["pid"] = os.getpid()
    try:
        row.update(_run(point, settings))
    except Exception as e:  # never raise out of a worker
        row.update(outcome="error", message=f"{type(e).__name__}: {e} | "
                   + traceback.format_exc(limit=3).strip().splitlines()[-1])
    row["eval_wall_s"] = time.perf_counter() - t0
    row["eval_cpu_s"] = time.process_time() - c0  # this process's CPU: load-independent cost
    row["finished_unix"] = time.time()
    return row


def _run(point: dict, settings: dict) -> dict:
    gp = gait_params_fields(point)
    dt = gp.get("delta_t_s")
    if dt is not None and not (isinstance(dt, (int, float)) and math.isfinite(dt)):
        return {"outcome": "invalid",
                "message": f"eq. (20) gives no delta_t: k={point.get('k')} must exceed D={point.get('duty_cycle')}"}
    from soft_quad_gait.gaits import GaitParams

    try:
        params = GaitParams.from_dict(gp) if hasattr(GaitParams, "from_dict") else GaitParams(**gp)
    except (TypeError, ValueError) as e:
        return {"outcome": "invalid", "message": f"GaitParams rejected {gp}: {e}"}
    config = None
    if isinstance(settings.get("sim_config"), dict):
        from soft_quad_sim.config import SimConfig
        config = SimConfig.from_dict(settings["sim_config"])
    kwargs = {"duration_s": float(settings["duration_s"]), "config": config,
              "stop_on_fall": bool(settings["stop_on_fall"])}
    if settings.get("settle_s") is not None:
        kwargs["settle_s"] = float(settings["settle_s"])
    fn = resolve_trial_fn(settings.get("trial_fn"))
    if _takes_settle_cache(fn):
        kwargs["settle_cache"] = settle_cache()
    # a trial makes no reference cycles worth collecting while it runs (its lists are freed by
    # reference counting); the collector runs again after it
    enabled = gc.isenabled()
    gc.disable()
    try:
        res = fn(params, **kwargs)
    finally:
        if enabled:
            gc.enable()
    out = trial_result_scalars(res)
    if settings.get("objective_energy") and out.get("outcome") == "ok":
        out.update(energy_metrics(params, out, float(settings["duration_s"])))
    return out


def trial_result_scalars(res) -> dict:
    """Scalar fields of a TrialResult (``to_dict()``), arrays and params dropped."""
    d = res.to_dict(include_arrays=False) if hasattr(res, "to_dict") else dict(res)
    out = {}
    for k, v in d.items():
        if k == "params":
            continue
        if hasattr(v, "item") and getattr(v, "ndim", 1) == 0:
            v = v.item()
        if isinstance(v, (bool, int, float, str)) or v is None:
            out[k] = v
    if "outcome" not in out:
        out["outcome"] = str(getattr(res, "outcome", "error"))
    return out


def energy_metrics(params, trial: dict, duration_s: float) -> dict:
    """Open-loop pneumatic energy of the gait (eq. 26) and its cost of transport.

    Energy: ``soft_quad_pneumatics.energy.gait_energy`` drives the supply model
    with the gait's commanded curves for the trial's gait duration (gauge
    pressure x ANR flow, as the paper's sensors give).  CoT = E / (m g d) with
    m the robot mass (Table II, 0.85 kg) and d the forward progress
    ``mean_speed_mps * duration_s`` (Sec. V-G: the paper's robot covered a
    fixed 3 m; the sim's ``distance_m`` is the path length, which also counts
    sideways wobble, so it is not used).  The distance is stored as
    ``cot_distance_m`` (in ``extra_json``).
    """
    from soft_quad_core.constants import ROBOT_MASS_KG
    from soft_quad_gait.gaits import Gait
    from soft_quad_pneumatics.energy import cost_of_transport, gait_energy

    # the gait's own running time (the trial's duration_s; sim_time_s also
    # counts the settle phase, during which the robot is only held in stance)
    t = float(trial.get("duration_s") or duration_s)
    e = gait_energy(Gait(params), t)
    energy = float(e["energy_j"])
    v = trial.get("mean_speed_mps")
    dist = max(0.0, float(v) * t) if v is not None and math.isfinite(float(v)) else 0.0
    cot = cost_of_transport(energy, ROBOT_MASS_KG, dist) if dist > 0 else float("inf")
    return {"energy_j": energy, "cost_of_transport": float(cot), "cot_distance_m": dist}


__all__ = ["evaluate_point", "DEFAULT_SETTINGS", "METRIC_COLUMNS", "settings_for_key"]
